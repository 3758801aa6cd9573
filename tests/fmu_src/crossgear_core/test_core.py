"""Physics and integrator of the compiled core, driven directly (no FMI in between).

Tolerances come from the integrator's: rtol = 1e-8 by default, so a quantity integrated over
N vibration periods carries a global error of order N * rtol relative; each test says which
bound it uses.
"""
import math

import numpy as np
import pytest

from tests.core_helpers import core_module, new_model

L = core_module("layout")
V = core_module("variables")
equilibrium = core_module("equilibrium")

B_C = 5e-5


def out(model, name):
    return model.outputs()[V.slot(name)]


def run(model, duration, dt=None):
    """Advance by duration in one communication step (or in steps of dt)."""
    t = model.S[L.S_T]
    t_end = t + duration
    if dt is None:
        ok, msg = model.do_step(t, t_end - t)
        assert ok, msg
        return
    while t < t_end - 1e-15:
        h = min(dt, t_end - t)
        ok, msg = model.do_step(t, h)
        assert ok, msg
        t += h


def test_static_mesh_forces_of_the_baseline():
    # kappa = 0: the stiffness is its mean, so the start state is exactly the static one
    model = new_model(**{"kappa[1]": 0.0})
    model.initialize()
    forces = [out(model, f"F_mesh[{i}]") for i in (1, 2, 3, 4)]
    # docs/model.md §3 quotes 183.3 and 334.3 N (4 digits)
    assert forces[0] == pytest.approx(183.3, abs=0.05)
    assert forces[1] == pytest.approx(334.3, abs=0.05)
    assert forces[2] == pytest.approx(forces[0], rel=1e-12)
    assert forces[3] == pytest.approx(forces[1], rel=1e-12)
    # equilibrium of each gear in its own right (torque balance of output gear 1):
    # (F1 + F2) cos(beta) r_a = tau_load1
    cb = math.cos(model.P[L.P_BETA])
    assert (forces[0] + forces[1]) * cb * 0.1 == pytest.approx(50.0, rel=1e-12)


def test_static_state_stays_static_without_excitation():
    # no stiffness variation: the equilibrium start must not move (docs/model.md §4)
    model = new_model(**{"kappa[1]": 0.0})
    model.initialize()
    before = [out(model, f"u[{i}]") for i in range(1, 8)]
    run(model, 0.02)
    after = [out(model, f"u[{i}]") for i in range(1, 8)]
    # the rigid-body speed is constant (no torque imbalance), to the integrator's rtol
    # on the speeds (1e-8, controlled on v_b2)
    assert out(model, "w_in") == pytest.approx(600 * V.RPM, rel=1e-7)
    np.testing.assert_allclose(after, before, rtol=0, atol=1e-6 * B_C)


@pytest.mark.parametrize("mode", range(5))
def test_free_vibration_follows_each_linear_mode(mode):
    """b = 0, kappa = 0, zeta = 0: started on an eigenvector of M^-1 K, the train vibrates on
    it at the eigenfrequency (checks the equations of motion against the matrices)."""
    params = {"kappa[1]": 0.0, "zeta_mesh": 0.0, "zeta_twist": 0.0}
    params.update({f"b[{i}]": 0.0 for i in (1, 2, 3, 4)})
    model = new_model(**params)
    model.set_input("tau_in", 0.0)
    model.set_input("tau_load1", 0.0)
    model.set_input("tau_load2", 0.0)
    model.initialize()
    C = model.C
    M, K = equilibrium.mass_matrix(C), equilibrium.stiffness_matrix(C)
    w2, shapes = np.linalg.eig(np.linalg.solve(M, K))
    order = np.argsort(w2.real)[1:]                     # drop the rigid-body mode
    omega = math.sqrt(w2.real[order[mode]])
    shape = shapes[:, order[mode]].real
    # 100 um peak: the event hysteresis at the zero-backlash boundary (10*atol = 1e-11 m)
    # is then 1e-7 of the motion
    amplitude = 1e-4 / np.max(np.abs(shape))
    y0 = model.S[L.S_Y:L.S_Y + 12].copy()
    model.S[L.S_Y:L.S_Y + 6] = y0[:6] + amplitude * shape
    model.reset_statistics()
    periods = 20
    t_end = periods * 2 * math.pi / omega
    n = 40
    worst = 0.0
    for k in range(1, n + 1):
        t = t_end * k / n
        run(model, t - model.S[L.S_T])
        u_expected = y0[:6] + y0[6:] * t + amplitude * shape * math.cos(omega * t)
        u_now = model.S[L.S_Y:L.S_Y + 6] - model.S[L.S_PITCHES] * C[L.C_PITCH] * \
            equilibrium.RIGID_MODE
        worst = max(worst, np.max(np.abs(u_now - u_expected)) / amplitude)
    # global error after 20 periods at rtol 1e-8: phase error ~ 20 * 2pi * 1e-8 ~ 1e-6
    assert worst < 1e-5


def test_energy_balance_over_a_parametric_run():
    """Input work = output work + damping loss + change of kinetic and strain energy
    - work of the time-varying stiffness (docs/model.md §5), with impacts (1800 Hz separates)."""
    model = new_model(energy_bookkeeping=True, mesh_phase_source=0)
    model.set_input("f_mesh", 1800.0)
    model.initialize()
    run(model, 0.05)                      # into the separating motion
    assert out(model, "sep_frac[1]") > 0.1 or model.S[L.S_ST_SEP] > 0.0

    def energy():
        y = model.S[L.S_Y:L.S_Y + 12]
        modes = model.S[L.S_MODE:L.S_MODE + 4]
        k_now = np.array([out(model, f"k_mesh[{i}]") for i in (1, 2, 3, 4)])
        return equilibrium.energy(model.C, y, modes, k_now)

    model.reset_statistics()
    e0 = energy()
    run(model, 0.1)
    S = model.S
    balance = (S[L.S_ST_W_IN] - S[L.S_ST_W_OUT1] - S[L.S_ST_W_OUT2] - S[L.S_ST_DAMP]
               + S[L.S_ST_PARAM] - (energy() - e0))
    assert S[L.S_N_EVENTS] > 0
    # the terms are ~ P*T = 6283 W * 0.05 s = 314 J; each is integrated to the solver's
    # relative tolerance, so the residual is bounded by ~ 1e-6 of the input work
    assert abs(balance) < 1e-6 * S[L.S_ST_W_IN]


def test_energy_balance_with_a_transmission_error():
    """docs/model.md §2.9: the error is a prescribed displacement between the teeth, so the
    balance gains its work, d(T + V)/dt = P_in - P_out - D + 1/2 sum k' phi' f^2 - sum F_i
    de_i/dt, with V of d = delta - e (1 um at 1000 Hz: single-sided impacts). The same bound
    as without it: every term is integrated to the solver's relative tolerance."""
    model = new_model(energy_bookkeeping=True, mesh_phase_source=0, **{"ste[1]": 1e-6})
    model.set_input("f_mesh", 1000.0)
    model.initialize()
    run(model, 0.05)

    def energy():
        y = model.S[L.S_Y:L.S_Y + 12]
        modes = model.S[L.S_MODE:L.S_MODE + 4]
        k_now = np.array([out(model, f"k_mesh[{i}]") for i in (1, 2, 3, 4)])
        e_now = np.array([out(model, f"ste_mesh[{i}]") for i in (1, 2, 3, 4)])
        return equilibrium.energy(model.C, y, modes, k_now, e_now)

    model.reset_statistics()
    e0 = energy()
    run(model, 0.1)
    S = model.S
    # the error's work is 1e-5 of the input work here, ten times the bound: it must be in it
    assert out(model, "sep_frac[1]") > 0.0 and abs(S[L.S_ST_ERROR_WORK]) > 5e-6 * S[L.S_ST_W_IN]
    balance = (S[L.S_ST_W_IN] - S[L.S_ST_W_OUT1] - S[L.S_ST_W_OUT2] - S[L.S_ST_DAMP]
               + S[L.S_ST_PARAM] - S[L.S_ST_ERROR_WORK] - (energy() - e0))
    assert abs(balance) < 1e-6 * S[L.S_ST_W_IN]


def test_one_long_step_equals_many_short_steps():
    """100 mesh periods in one doStep or in 10 000 equal steps (docs/model.md §5: the result must not
    depend on how time is cut into communication steps beyond the tolerance)."""
    displacements, rates = [], []
    for dt in (None, 100 / 550.0 / 10_000):
        model = new_model(mesh_phase_source=0)
        model.initialize()
        run(model, 100 / 550.0, dt)
        displacements.append([out(model, n) for n in ("u[1]", "u[2]", "u[6]", "rms_u[1]")])
        rates.append([out(model, n) for n in ("v[1]", "v[2]", "v[6]")])
        f_max = out(model, "F_max[2]")
    atol = model.P[L.P_ATOL]
    # global error after 100 periods: ~100 local errors, each within atol + rtol*|x|
    # (rates: atol * omega_n)
    np.testing.assert_allclose(displacements[1], displacements[0], rtol=1e-6, atol=100 * atol)
    np.testing.assert_allclose(rates[1], rates[0], rtol=1e-6,
                               atol=100 * atol * model.C[L.C_W_N])
    assert f_max > 0


def test_rotation_mode_matches_prescribed_mode_at_constant_speed():
    """At 600 rpm the pinion's own rotation gives f_mesh = 550 Hz. The two modes differ by
    the phase the pinion halves' own deflection adds: the static twist of b1 against b2
    (z_b * delta_6 / r_b = 55 * 3.5e-6 / 0.1 ~ 2e-3 rad, shifting meshes 1 and 3 against 2 and
    4) and the vibration (~1e-4 rad). The dynamic part of the response may differ by that
    relative amount; the totals, dominated by the mean, far less."""
    stats, dynamic = [], []
    for source in (0, 1):
        model = new_model(mesh_phase_source=source)
        model.set_input("f_mesh", 550.0)
        model.initialize()
        run(model, 200 / 550.0)
        model.reset_statistics()
        run(model, 300 / 550.0)
        stats.append([out(model, n) for n in ("rms_u[1]", "rms_u[2]", "rms_u[6]")])
        forces = equilibrium.static_mesh_forces(model.C, model.U)
        dynamic.append([out(model, f"F_max[{i}]") - forces[i - 1] for i in (1, 2)])
    np.testing.assert_allclose(stats[1], stats[0], rtol=1e-5)
    # dynamic force amplitude (F_max - F_static ~ 8 N) within 5 * 2e-3
    np.testing.assert_allclose(dynamic[1], dynamic[0], rtol=1e-2)


def test_state_copy_continues_bit_for_bit():
    model = new_model(mesh_phase_source=0)
    model.set_input("f_mesh", 1650.0)
    model.initialize()
    run(model, 0.02)
    saved = model.get_state()
    run(model, 0.03)
    first = model.outputs().copy()
    clone = core_module("model").GearTrain()
    clone.set_state(saved)
    run(clone, 0.03)
    assert np.array_equal(clone.outputs(), first)


def test_statistics_of_a_periodic_window():
    model = new_model(mesh_phase_source=0)
    model.initialize()
    run(model, 200 / 550.0)
    model.reset_statistics()
    run(model, 100 / 550.0)
    assert out(model, "stat_time") == pytest.approx(100 / 550.0, rel=1e-12)
    assert out(model, "sep_frac[1]") == 0.0
    assert out(model, "mode_frac[5]") == pytest.approx(1.0, rel=1e-12)
    assert out(model, "impacts[1]") == 0
    # RMS includes the mean: rms >= |mean|, and the mean is b + static deflection
    for i in range(1, 8):
        assert out(model, f"rms_u[{i}]") >= abs(out(model, f"mean_u[{i}]"))
    static = 183.33 / 5e8
    assert out(model, "mean_u[1]") == pytest.approx(5e-5 + static, rel=1e-3)
    # balanced power: input = outputs + losses (periodic, so no net storage)
    p_in, p1, p2 = (out(model, n) for n in ("P_mean_in", "P_mean_out1", "P_mean_out2"))
    assert p1 == pytest.approx(p2, rel=1e-9)
    # periodic and nearly undamped (the vibration is ~1e-7 m): input = outputs to 1e-6
    assert p_in == pytest.approx(p1 + p2, rel=1e-6)


def test_kd_from_the_window_mean_input_torque():
    model = new_model(mesh_phase_source=0)
    model.initialize()
    run(model, 100 / 550.0)
    kd = out(model, "Kd[2]")
    f_nom = 100.0 / (4 * 0.1 * math.cos(15 * V.DEG))
    assert kd == pytest.approx(out(model, "F_max[2]") / f_nom, rel=1e-12)
    # docs/model.md §7 / paper §3.1: the input half carries more (Kd2 > Kd1, Kd1 = Kd3)
    assert out(model, "Kd[2]") > out(model, "Kd[1]")
    assert out(model, "Kd[1]") == pytest.approx(out(model, "Kd[3]"), rel=1e-9)


def test_refusals_name_the_parameter_and_range():
    model_cls = core_module("model")
    model = model_cls.GearTrain()
    with pytest.raises(model_cls.ModelError, match=r"b\[2\].*allowed \[0, 0.001\]"):
        model.set_parameter("b[2]", 0.5)
    with pytest.raises(model_cls.ModelError, match="no FMU variable named 'k_mesh_mean'"):
        model.set_parameter("k_mesh_mean", 1.0)
    model.set_parameter("kappa[1]", 0.6)
    model.set_parameter("kappa[2]", 0.5)
    with pytest.raises(model_cls.ModelError, match="kappa"):
        model.initialize()
