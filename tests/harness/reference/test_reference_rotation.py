"""Tests of the reference solver's 6-DOF run (harness/reference/rotation.py, absolute.py,
start.py): the rotation mode, torque schedules and both start states.

The 6-DOF equations are held against the reduced solver (simulate.py, written in other
coordinates with the rigid-body mode eliminated) where the two must agree, and against closed
forms where they are known: the energy balance of docs/model.md §5.1, the static equilibrium
and the quasi-static rates of docs/model.md §4.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from harness.reference import (B_C, State, StartError, reduce, resolve_inputs,
                               resolve_params, schedule, simulate, simulate_schedule)
from harness.reference.absolute import B1, B2, build, rotation_phases, stiffness_variation
from harness.reference.parameters import Torques
from harness.reference.reduced import RIGID_MODE
from harness.reference.rotation import resolve
from harness.reference.start import start
from harness.reference.statics import static_state
# nothing equal, unbalanced torques (the train accelerates): test_reference.py's train
from tests.harness.reference.test_reference import UNEQUAL, UNEQUAL_TORQUES

RPM = 2.0 * math.pi / 60.0
H = 1e-4                                   # s, communication step of the schedules here


def times(n: int) -> np.ndarray:
    return np.arange(n + 1) * H


def constant(n: int, torques: dict, f_mesh=None):
    return schedule(times(n), torques["tau_in"], torques["tau_load1"], torques["tau_load2"],
                    f_mesh)


# ---------------------------------------------------------------- against the reduced solver

@pytest.mark.parametrize("params, torques, f", [
    ({}, {"tau_in": 100.0, "tau_load1": 50.0, "tau_load2": 50.0}, 550.0),
    (UNEQUAL, UNEQUAL_TORQUES, 1650.0),
])
def test_prescribed_phase_6dof_equals_the_reduced_solver(params, torques, f):
    """mesh_phase_source 0, start_state 0: the same motion as simulate.py's reduced form
    (whose start and equations are written in other coordinates), the unequal train
    accelerating and separating (d'Alembert start, contact events)."""
    n = 150
    t = times(n)
    run = simulate_schedule({**params, "mesh_phase_source": 0, "start_state": 0},
                            constant(n, torques, f), windows=[0.0, t[50], t[-1]])
    red = simulate(params, torques, f, t[-1], t_eval=t, record_from=t[50])
    scale = np.abs(red.delta).max()
    # both at rtol 1e-10: measured 4e-16 m (baseline) and ~1e-15 m (unequal, with events)
    assert np.abs(run.delta - red.delta).max() < 1e-10 * scale
    assert np.abs(run.F_mesh - red.force).max() < 1e-8 * np.abs(red.force).max()
    stats = run.windows[1].stats
    assert stats.F_max == pytest.approx(red.stats.F_max, rel=1e-8)
    assert stats.rms_u == pytest.approx(red.stats.rms_u, rel=1e-10)
    assert stats.sep_frac == pytest.approx(red.stats.sep_frac, abs=1e-9)
    assert list(stats.impacts) == list(red.stats.impacts)
    if params:
        assert len(run.events) > 0 and len(run.events) == len(red.events)


def _prescribed_twin(run, w: float, z_b: int = 55, extra=None):
    """The reduced solver at f_mesh = z_b w / 2 pi with phi0 set to the rotation run's start
    phases, from the rotation run's start state."""
    phases = run.start.phases
    params = {**(extra or {}), **{f"phi0[{i + 1}]": phases[i] for i in range(4)}}
    state0 = State(0.0, 0.0, run.delta[0], run.delta_rate[0], tuple(run.start.contact))
    return simulate(params, None, z_b * w / (2.0 * math.pi), run.t[-1], t_eval=run.t,
                    state0=state0)


def test_rotation_with_a_rigidly_turning_pinion_equals_the_prescribed_phase():
    """Balanced torques, constant speed: with the pinion's halves 1e5 times heavier than the
    gears, b turns rigidly (the mesh forces move it 1e5 times less), so the phase from the
    rotation is z_b w t + its start phase and the run is the prescribed one at
    f_mesh = z_b w / 2 pi: measured 1.5e-8 relative on the forces, against 1.7e-5 with the
    baseline's pinion (next test)."""
    heavy = {"J_b1": 1e4, "J_b2": 1e4}
    w = 600 * RPM
    run = simulate_schedule({**heavy, "mesh_phase_source": 1, "start_state": 0,
                             "w_in_start": w}, constant(200, {"tau_in": 100.0,
                                                              "tau_load1": 50.0,
                                                              "tau_load2": 50.0}))
    red = _prescribed_twin(run, w, extra=heavy)
    assert np.abs(run.F_mesh - red.force).max() < 1e-7 * np.abs(red.force).max()
    assert np.abs(run.delta - red.delta).max() < 1e-8 * np.abs(red.delta).max()
    assert run.w_in == pytest.approx(w, rel=1e-8)         # measured 4e-9


def test_rotation_at_the_baseline_differs_from_the_prescribed_phase_by_its_elastic_wobble():
    """At the baseline the pinion's own vibration moves its angle by ~1e-7 m on the base
    circle: phi_rot - phi_prescribed = (z_b/r_b) * (u_b - rigid) ~ 1e-4 rad, which moves a
    stiffness by kappa * that and the forces by at most a small multiple of it (the mesh
    frequency lies below the first mode, so the response is not amplified much)."""
    w = 600 * RPM
    run = simulate_schedule({"mesh_phase_source": 1, "start_state": 1, "w_in_start": w},
                            constant(300, {"tau_in": 100.0, "tau_load1": 50.0,
                                           "tau_load2": 50.0}))
    red = _prescribed_twin(run, w)
    prescribed = run.start.phases[None, :] + 55 * w * run.t[:, None]
    wobble = np.abs(np.angle(np.exp(1j * (run.mesh_phase - prescribed)))).max()
    assert 1e-6 < wobble < 1e-3                      # measured 1.1e-4 rad
    rel = (np.abs(run.F_mesh - red.force) / np.abs(red.force)).max()
    assert 1e-8 < rel < 3.0 * 0.2 * wobble           # kappa_1 = 0.2; measured 0.69 x


# ---------------------------------------------------------------- start states

@pytest.mark.parametrize("params, torques", [
    ({}, Torques(100.0, 50.0, 50.0)),
    (UNEQUAL, Torques(*UNEQUAL_TORQUES.values())),
])
@pytest.mark.parametrize("phase_source", [0, 1])
def test_quasi_static_start_is_the_equilibrium_at_its_phases(params, torques, phase_source):
    """start_state 1: D^T F = Q - M n a with F = k(phi(0)) f(delta) (d'Alembert), u_b2 = 0;
    rotation mode's phases are those of its own deflections (the fixed point); the rates
    solve K u' = -D^T k' f(delta) with u'_b2 = 0, plus the rigid-body speed."""
    train, _ = resolve(params)
    model = build(train)
    w = 450 * RPM
    st = start(model, torques, 1, phase_source, w, f_mesh=700.0)
    assert st.u[B2] == 0.0
    assert st.contact == ((1, 1, 1, 1) if not params else (1, 0, 0, 1))  # unequal: 2, 3 open
    active = np.array(st.contact) != 0
    if phase_source == 1:
        assert np.abs(st.phases - rotation_phases(model, st.u[B1], st.u[B2])).max() < 1e-15
        phase_rate = model.z_b * w
    else:
        assert np.array_equal(st.phases, train.phi0)
        phase_rate = 2.0 * math.pi * 700.0
    k = train.k_mean * (1.0 + stiffness_variation(train, st.phases)) * active
    delta = model.D @ st.u
    f = (delta[:4] - train.backlash) * active
    assert np.all(f >= 0.0) and np.all(np.abs(delta[:4][~active]) <= train.backlash[~active])
    force = np.concatenate([k * f, train.k_twist * delta[4:]])
    q = model.forces(torques)
    inertial = model.m * RIGID_MODE * model.rigid_acceleration(torques)
    assert model.D.T @ force == pytest.approx(q - inertial, abs=1e-9 * np.abs(q).max())
    v_rel = st.v + w * model.r_b * RIGID_MODE
    assert v_rel[B2] == 0.0
    slope = -train.kappa[0] * np.sin(st.phases + train.psi[0])
    k_rate = train.k_mean * slope * phase_rate
    stiff = model.D.T @ (np.concatenate([k, train.k_twist])[:, None] * model.D)
    # v_rel is st.v less the rigid-body speed (~4.7 m/s), whose rounding (eps * 4.7 m/s)
    # times K (~1e9 N/m) is ~1e-6 N here: measured 1.2e-9 of the largest term
    lhs = stiff @ v_rel
    rhs = -model.D.T[:, :4] @ (k_rate * f)
    assert lhs == pytest.approx(rhs, abs=1e-7 * np.abs(rhs).max())


def test_mean_stiffness_start_equals_the_reduced_static_state():
    """start_state 0 is docs/model.md §4 as statics.py solves it in the reduced coordinates
    (its own active set), the unequal train accelerating (d'Alembert)."""
    run = simulate_schedule({**UNEQUAL, "mesh_phase_source": 1, "start_state": 0,
                             "w_in_start": 0.0}, constant(1, UNEQUAL_TORQUES))
    model = reduce(resolve_params(UNEQUAL), resolve_inputs(UNEQUAL_TORQUES))
    x, contact = static_state(model)
    assert run.delta[0] == pytest.approx(B_C * (model.E @ x), rel=1e-12, abs=1e-20)
    assert run.start.contact == tuple(contact)
    assert np.all(run.delta_rate[0] == 0.0)


def test_zero_torque_start_keeps_the_teeth_touching():
    run = simulate_schedule({"mesh_phase_source": 1, "start_state": 1},
                            constant(2, {"tau_in": 0.0, "tau_load1": 0.0, "tau_load2": 0.0}))
    assert run.start.contact == (1, 1, 1, 1)
    assert run.delta[0, :4] == pytest.approx([5e-5] * 4, rel=1e-12)


def test_rotation_phase_fixed_point_that_does_not_converge_raises():
    """A contrived train whose phase moves by 10^4 rad per equilibrium pass: no fixed point
    in 50 iterations is an error naming it, never a silent start."""
    params = {"z_a": 500, "z_b": 500, "z_c": 500, "r_a": 1e-3, "r_b": 1e-3, "r_c": 1e-3,
              "k_twist[2]": 1e4, "kappa[1]": 0.9}
    with pytest.raises(StartError, match="fixed point in 50 iterations"):
        simulate_schedule({**params, "mesh_phase_source": 1, "start_state": 1},
                          constant(1, {"tau_in": 1e4, "tau_load1": 5e3, "tau_load2": 5e3}))


def test_quasi_static_start_has_no_start_up_transient():
    """Holding 300 rpm, balanced: the first 5 ms window's peak forces are within 1 % of those
    of the window from 40 to 45 ms (a start transient decays as exp(-t/11 ms): to 3 % by
    then), while the mean-stiffness start rings (18 % on mesh 1, docs/model.md §4)."""
    t = np.arange(91) * 5e-4           # constant torques: a coarser communication grid
    windows = [0.0, t[10], t[80], t[90]]
    peaks = {}
    for start_state in (1, 0):
        run = simulate_schedule({"mesh_phase_source": 1, "start_state": start_state,
                                 "w_in_start": 300 * RPM}, schedule(t, 100.0, 50.0, 50.0),
                                windows=windows)
        first, later = run.windows[0].stats.F_max, run.windows[2].stats.F_max
        peaks[start_state] = np.abs(first / later - 1.0).max()
        assert run.windows[0].stats.sep_frac.max() == 0.0
    assert peaks[1] < 0.01          # measured 0.26 % (mesh 2), the dynamic part of the response
    assert peaks[0] > 0.1


# ---------------------------------------------------------------- energy and bookkeeping

def test_energy_balance_of_a_separating_6dof_run():
    """docs/model.md §5.1 integrated over a run at 2000 rpm (separating, ~180 contact events)
    under varying torques: work in - work out = dissipation + change of kinetic and strain
    energy - the work of the time-varying stiffness, to 1e-7 of the dissipation (measured
    2e-9; the kinetic energy, 1.2e4 J, is 10^6 times the dissipation)."""
    n = 200
    t = times(n)[:-1]
    sched = schedule(times(n), 100.0 + 30.0 * np.sin(2 * np.pi * t / 0.01), 40.0,
                     60.0 + 10.0 * np.cos(2 * np.pi * t / 0.007))
    run = simulate_schedule({"mesh_phase_source": 1, "start_state": 1,
                             "w_in_start": 2000 * RPM}, sched, energy=True)
    e = run.energy
    assert len(run.events) > 50
    assert e.stiffness_work != 0.0 and e.dissipated > 0.0
    assert abs(e.residual) < 1e-7 * e.dissipated


def test_speeds_angles_and_the_rigid_body_acceleration():
    """Unbalanced torques, no stiffness variation, mean-stiffness start: the d'Alembert
    equilibrium holds for ever, so every half turns with the rigid-body mode, accelerating at
    n^T Q / n^T M n (docs/model.md §2.6), and phi_in counts psi's whole pitches back."""
    params = {"kappa[1]": 0.0, "mesh_phase_source": 1, "start_state": 0,
              "w_in_start": 900 * RPM}
    run = simulate_schedule(params, constant(300, {"tau_in": 150.0, "tau_load1": 50.0,
                                                   "tau_load2": 50.0}))
    alpha = 50.0 / (0.01 * 54.0)                     # tau_acc / (r_b^2 sum m), rad/s^2
    t = run.t
    rigid = 900 * RPM + alpha * t
    for w in (run.w_in, run.w_out1, run.w_out2):
        assert w == pytest.approx(rigid, rel=1e-10)
    assert run.phi_in == pytest.approx(900 * RPM * t + 0.5 * alpha * t * t, rel=1e-10,
                                       abs=1e-13)
    assert run.phi_in[-1] > 2 * math.pi / 55 * 20                  # many pitches turned
    assert np.abs(run.delta - run.delta[0]).max() < 1e-18


def test_windows_must_be_communication_times():
    sched = constant(10, {"tau_in": 100.0, "tau_load1": 50.0, "tau_load2": 50.0})
    with pytest.raises(ValueError, match="not a communication time"):
        simulate_schedule({}, sched, windows=[0.0, 0.00055])
    with pytest.raises(ValueError, match="f_mesh"):
        simulate_schedule({"mesh_phase_source": 0}, sched)
    with pytest.raises(ValueError, match="start_state must be 0 or 1"):
        simulate_schedule({"start_state": 2}, sched)
    with pytest.raises(ValueError, match="one value per"):
        schedule(times(3), [1.0, 2.0], 0.0, 0.0)


# ---------------------------------------------------------------- the verification case

def _case(verify_json, prefix: str):
    """(checks, data) of the case whose name starts with `prefix` in a verify.json."""
    data = json.loads(verify_json.read_text())
    name = next(n for n in data["cases"] if n.startswith(prefix))
    return [c for c in data["checks"] if c["case"].startswith(prefix)], data["cases"][name]["data"]


@pytest.mark.xdist_group("quick_reproduction")
@pytest.mark.slow
def test_runup_verification_case_passes(quick_reproduction):
    """`crossgear verify --quick`'s run-up case, as the session's `reproduce --quick` ran it (the
    study protocol; conftest): the FMU in rotation mode through FMI against the 6-DOF
    reference; every check within its written tolerance, and well inside it."""
    _, out = quick_reproduction
    checks, info = _case(out / "verify" / "verify.json", "runup ")
    assert checks and all(c["passed"] for c in checks), [c for c in checks if not c["passed"]]
    assert info["start_state"] == (1 if info["start_state_declared"] else 0)
    strict = [c for c in checks if c["tolerance"] > 0]
    assert max(c["measured"] / c["tolerance"] for c in strict) < 0.5


@pytest.mark.xdist_group("short_full_verification")
@pytest.mark.slow
def test_separating_runup_case_passes(short_full_verification):
    """`verify --full`'s run-up into separation, as the session's shortened full verification
    ran it (conftest; the case itself is not shortened): chaotic from ~88 ms, so compared as
    spreads of both solvers (8 FMU and 3 reference runs 1e-6 apart); the first, deterministic
    window strictly."""
    _, _, out = short_full_verification
    checks, info = _case(out / "verify" / "verify.json", "runup separating ")
    assert checks and all(c["passed"] for c in checks), [c for c in checks if not c["passed"]]
    assert info["events"] > 100 and 60.0 < info["first_separation_ms"] < 90.0
