"""The static transmission error in the reference solver (docs/model.md §2.9): the
event-driven solver against its own exact linear response, the periodic orbit against the
same, the start with the error, the load that now moves separation, and bad values refused.

Tolerances:
- linear response against the time run: the run settles 0.25 s (the slowest mode's transient,
  exp(-zeta w t), is below 1e-9 by then) and locates F_max on the dense output to ~1e-12; the
  integration at rtol 1e-10 leaves ~1e-9 of the force: 1e-6 relative holds that with room
  (measured 1e-8 to 4e-8) and fails any wrong term of e or e' (a factor, a sign, the phase);
- the orbit by shooting against the linear response: the Newton tolerance (tol 1e-10 of the
  state's scale) bounds the difference; 1e-8 of the largest component (measured 1e-9).
"""
from __future__ import annotations

import numpy as np
import pytest

from harness.reference import B_C, periodic_orbit, simulate, simulate_schedule, schedule
from harness.reference.linear import LinearResponseError, linear_response
from harness.reference.parameters import resolve_inputs, resolve_params
from harness.reference.reduced import reduce
from harness.reference.statics import static_state

LINEAR = {"kappa[1]": 0.0, "ste[1]": 5e-8}       # the linear case


@pytest.mark.parametrize("f_mesh", [550.0, 1000.0, 1500.0])
def test_the_time_run_settles_on_the_exact_linear_response(f_mesh):
    exact = linear_response(LINEAR, None, f_mesh)
    run = simulate(LINEAR, None, f_mesh, t_end=0.3, record_from=0.25)
    dynamic = run.stats.F_max - exact.static_force
    assert np.all(exact.dynamic_force_max > 1.0)            # a response, not noise
    assert np.allclose(dynamic, exact.dynamic_force_max, rtol=1e-6, atol=0.0)
    assert np.all(run.stats.sep_frac == 0.0)                 # in contact, as it assumed


def test_the_periodic_orbit_is_the_linear_response_with_two_harmonics():
    params = {"kappa[1]": 0.0, "ste[1]": 3e-8, "ste[2]": 1e-8, "ste_phase[2]": 1.0}
    f_mesh = 700.0
    exact = linear_response(params, None, f_mesh)
    model = reduce(resolve_params(params), resolve_inputs())
    x_static, _ = static_state(model)
    w = 2.0 * np.pi * f_mesh
    q = x_static * B_C + np.real(exact.harmonics.sum(axis=0))
    rates = np.real((1j * w * np.arange(1, 6)[:, None] * exact.harmonics).sum(axis=0))
    expected = np.concatenate([q, rates])
    orbit = periodic_orbit(params, None, f_mesh)
    assert orbit.stable
    assert np.abs(orbit.x - expected).max() <= 1e-8 * np.abs(expected).max()


def test_the_start_holds_the_static_deflection_past_the_error():
    # the static start with e at t = 0, at rest: d = delta - e is the deflection without an
    # error, and the dampers see d' = -e' (the teeth at rest, the error moving)
    params = {"kappa[1]": 0.0, "ste[1]": 2e-7, "ste_phase[1]": 0.3}
    plain = simulate({"kappa[1]": 0.0}, None, 550.0, t_end=1e-4, t_eval=[0.0])
    with_error = simulate(params, None, 550.0, t_end=1e-4, t_eval=[0.0])
    e0 = 2e-7 * np.cos(0.3)
    assert np.allclose(with_error.ste[0], e0, rtol=1e-15)
    assert np.allclose(with_error.deflection[0], plain.deflection[0], rtol=1e-12, atol=0.0)
    assert np.allclose(with_error.delta[0, :4], plain.delta[0, :4] + e0, rtol=1e-12)
    assert np.all(with_error.delta_rate[0] == 0.0)
    damping = reduce(resolve_params(params), resolve_inputs()).damping[:4]
    assert np.allclose(with_error.force[0], plain.force[0] - damping * with_error.ste_rate[0],
                       rtol=1e-12)


def test_with_zero_error_every_number_is_the_same():
    keys = {**{f"ste[{j}]": 0.0 for j in range(1, 6)},
            **{f"ste_phase[{j}]": 0.5 for j in range(1, 6)}}
    a = simulate({}, None, 1650.0, t_end=0.01, t_eval=np.linspace(0.0, 0.01, 11))
    b = simulate(keys, None, 1650.0, t_end=0.01, t_eval=np.linspace(0.0, 0.01, 11))
    assert a.ste is None and b.ste is None
    for name in ("delta", "delta_rate", "force"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for field, value in a.stats.__dict__.items():
        assert np.array_equal(value, getattr(b.stats, field), equal_nan=True), field


def test_the_load_decides_whether_an_error_separates_the_teeth():
    # docs/model.md §2.9: with e the equations are no longer homogeneous in the torques.
    # 1 um of first-harmonic error at 900 Hz: at 50 N.m meshes 1 and 3 (the lighter loaded,
    # 92 N static) separate every period, at 400 N.m (8 times the static deflection) every
    # mesh stays in contact (a reference sweep over 300-2500 Hz: separation from 800 Hz at
    # 50 N.m, from 1700 Hz at 400 N.m)
    def separated(tau):
        run = simulate({"ste[1]": 1e-6}, {"tau_in": tau, "tau_load1": tau / 2,
                                          "tau_load2": tau / 2}, 900.0, t_end=0.06,
                       record_from=0.05)
        return run.stats.sep_frac
    light = separated(50.0)
    assert light[0] > 0.1 and light[2] > 0.1
    assert np.all(separated(400.0) == 0.0)
    # without the error both stay in contact at 900 Hz
    assert np.all(simulate({}, {"tau_in": 50.0, "tau_load1": 25.0, "tau_load2": 25.0}, 900.0,
                           t_end=0.06, record_from=0.05).stats.sep_frac == 0.0)


@pytest.mark.parametrize("key, value, message", [
    ("ste[1]", -1e-6, "ste[1] = -1e-06 m is out of range: allowed [0, 0.0001] m"),
    ("ste[3]", 2e-4, "ste[3] = 0.0002 m is out of range: allowed [0, 0.0001] m"),
    ("ste[2]", float("nan"), "ste[2] must be finite"),
    ("ste_phase[1]", 7.0, "ste_phase[1] = 7.0 rad is out of range: allowed [-6.28319, 6.28319]"),
    ("ste_phase[5]", float("inf"), "ste_phase[5] must be finite"),
])
def test_bad_error_values_are_refused_naming_value_and_range(key, value, message):
    with pytest.raises(ValueError) as caught:
        simulate({key: value}, None, 550.0, t_end=1e-3)
    assert message in str(caught.value)


def test_the_linear_response_refuses_what_it_does_not_describe():
    with pytest.raises(LinearResponseError, match="kappa"):
        linear_response({"ste[1]": 5e-8}, None, 550.0)              # varying stiffness
    with pytest.raises(LinearResponseError, match="the teeth separate"):
        linear_response({"kappa[1]": 0.0, "ste[1]": 1e-6}, None, 1500.0)


def test_the_6dof_run_says_it_has_no_error_yet():
    sched = schedule([0.0, 1e-3], 100.0, 50.0, 50.0)
    with pytest.raises(ValueError, match="not yet in its 6-DOF run"):
        simulate_schedule({"ste[1]": 1e-7}, sched)
