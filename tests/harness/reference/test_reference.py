"""Tests of the independent reference solver (harness.reference, docs/model.md §8).

The checks build their own 6-DOF model straight from docs/model.md §2 (absolute coordinates, no
reduction) so that a slip in the reduced equations shows up as a disagreement, and use closed
forms where the motion is known. Tolerances follow from the solver's rtol = 1e-10: local errors
~1e-10 of |y| per step, global errors a few orders larger over the runs used here.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from harness.reference import (B_C, BASELINE, IntegrationError, State, modal_frequencies,
                               reduce, resolve_inputs, resolve_params, simulate,
                               static_mesh_forces)
from harness.reference.segment import power_flow_mode
from harness.reference.sweep import sweep

HALVES = ("a1", "a2", "b1", "b2", "c1", "c2")
RIGID = np.array([1.0, 1.0, -1.0, -1.0, 1.0, 1.0])

# A train with nothing equal: unequal radii, inertias, stiffnesses, backlash, unbalanced loads.
UNEQUAL = {
    "r_a": 0.12, "r_b": 0.07, "r_c": 0.15, "beta": math.radians(22.0),
    "J_a1": 0.11, "J_a2": 0.08, "J_b1": 0.03, "J_b2": 0.045, "J_c1": 0.2, "J_c2": 0.17,
    "k_mean[1]": 4e8, "k_mean[2]": 6e8, "k_mean[3]": 5.5e8, "k_mean[4]": 3.5e8,
    "k_twist[1]": 8e7, "k_twist[2]": 1.3e8, "k_twist[3]": 6e7,
    "b[1]": 4e-5, "b[2]": 6e-5, "b[3]": 5e-5, "b[4]": 3e-5,
}
UNEQUAL_TORQUES = {"tau_in": 120.0, "tau_load1": 70.0, "tau_load2": 95.0}


# ---------------------------------------------------------------- the 6-DOF model of docs/model.md §2

def six_dof(params: dict):
    """(M, D, k) of the absolute model: M u'' + D^T diag(k) D u = Q, written from docs/model.md §2."""
    p = {**BASELINE, **params}
    radius = [p[f"r_{h[0]}"] for h in HALVES]
    m = np.array([p[f"J_{h}"] / r ** 2 for h, r in zip(HALVES, radius)])
    c = math.cos(p["beta"])
    d = np.zeros((7, 6))
    for row, (x, y) in enumerate([(0, 2), (1, 3), (2, 4), (3, 5)]):
        d[row, x] = d[row, y] = c
    for row, (x, y) in enumerate([(0, 1), (2, 3), (4, 5)], start=4):
        d[row, x], d[row, y] = 1.0, -1.0
    k = np.array([p[f"k_mean[{i}]"] for i in range(1, 5)]
                 + [p[f"k_twist[{j}]"] for j in range(1, 4)])
    return np.diag(m), d, k


def load_vector(params: dict, torques: dict) -> np.ndarray:
    p = {**BASELINE, **params}
    q = np.zeros(6)
    q[0], q[3], q[4] = (torques["tau_load1"] / p["r_a"], torques["tau_in"] / p["r_b"],
                        torques["tau_load2"] / p["r_c"])
    return q


def relative_to_absolute(m, d, delta):
    """u with D u = delta and n^T M u = 0 (no rigid-body part): least squares on 8 equations."""
    a = np.vstack([d, RIGID @ m])
    return np.linalg.lstsq(a, np.append(delta, 0.0), rcond=None)[0]


# ---------------------------------------------------------------- statics and modes

def test_baseline_static_forces_match_spec():
    forces = static_mesh_forces(BASELINE, 100.0, 50.0, 50.0)
    # docs/model.md §3 prints 183.3 / 334.3 N to 0.1 N
    assert forces == pytest.approx([183.3, 334.3, 183.3, 334.3], abs=0.1)


@pytest.mark.parametrize("params, torques", [
    ({}, {"tau_in": 100.0, "tau_load1": 50.0, "tau_load2": 50.0}),
    (UNEQUAL, UNEQUAL_TORQUES),
])
def test_static_forces_match_constrained_six_dof_solve(params, torques):
    """K u = Q - M n a (rigid acceleration a relieves the load) with n^T M u = 0, bordered."""
    m, d, k = six_dof(params)
    q = load_vector(params, torques)
    n = RIGID
    relieved = q - m @ n * (n @ q) / (n @ m @ n)
    bordered = np.zeros((7, 7))
    bordered[:6, :6] = d.T @ np.diag(k) @ d
    bordered[:6, 6] = bordered[6, :6] = m @ n
    u = np.linalg.solve(bordered, np.append(relieved, 0.0))[:6]
    expected = (k * (d @ u))[:4]
    got = static_mesh_forces({**BASELINE, **params}, **torques)
    # two direct solves of well-conditioned systems: agreement to rounding (~1e-12 relative)
    assert got == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("params", [{}, UNEQUAL])
def test_modal_frequencies_match_six_dof_eigenproblem(params):
    m, d, k = six_dof(params)
    omega2 = np.sort(np.linalg.eigvals(np.linalg.solve(m, d.T @ np.diag(k) @ d)).real)
    assert abs(omega2[0]) < 1e-6 * omega2[-1]          # the rigid-body mode
    expected = np.sqrt(omega2[1:]) / (2 * np.pi)
    assert modal_frequencies(params) == pytest.approx(expected, rel=1e-9)


def test_reduced_map_is_the_relative_map_of_the_transform():
    """delta = E q must equal D u for u = T (q, s), for any rigid coordinate s."""
    from harness.reference.reduced import absolute_transform, coordinate_map, relative_map
    train = resolve_params(UNEQUAL)
    t = absolute_transform(train)
    d = relative_map(train.beta)
    assert d @ t[:, :5] == pytest.approx(coordinate_map(train.beta), abs=1e-12)
    assert np.abs(d @ t[:, 5]).max() < 1e-12


# ---------------------------------------------------------------- dynamics with closed forms

LINEAR_FREE = {"b[1]": 0.0, "b[2]": 0.0, "b[3]": 0.0, "b[4]": 0.0, "kappa[1]": 0.0,
               "zeta_mesh": 0.0, "zeta_twist": 0.0}
NO_TORQUE = {"tau_in": 0.0, "tau_load1": 0.0, "tau_load2": 0.0}


@pytest.mark.parametrize("mode", [0, 4])
def test_free_vibration_stays_on_its_mode(mode):
    """b = 0, kappa = 0, zeta = 0: delta(t) = A D phi cos(omega t), phi a 6-DOF mode shape."""
    params = {**UNEQUAL, **LINEAR_FREE}
    m, d, k = six_dof(params)
    omega2, shapes = np.linalg.eig(np.linalg.solve(m, d.T @ np.diag(k) @ d))
    order = np.argsort(omega2.real)[1:]                  # drop the rigid-body mode
    omega = math.sqrt(omega2[order[mode]].real)
    shape = d @ shapes[:, order[mode]].real
    shape *= 2e-6 / np.abs(shape).max()                  # 2 um peak relative displacement
    periods = 6
    t_end = periods * 2 * math.pi / omega
    t = np.linspace(0.0, t_end, 301)
    run = simulate(params, NO_TORQUE, f_mesh=500.0, t_end=t_end, t_eval=t,
                   record_from=2 * 2 * math.pi / omega, state0=State(0.0, 0.0, shape, np.zeros(7)))
    expected = np.outer(np.cos(omega * t), shape)
    # global error after 6 periods at rtol 1e-10, atol 1e-12 b_c: ~1e-9 of the amplitude
    assert np.abs(run.delta - expected).max() < 1e-7 * 2e-6
    rate = -omega * np.outer(np.sin(omega * t), shape)
    assert np.abs(run.delta_rate - rate).max() < 1e-7 * 2e-6 * omega
    # exact statistics over whole periods (window from the 3rd): mean 0, RMS = |A|/sqrt(2),
    # peak force k A
    s = run.stats
    assert s.stat_time == pytest.approx(t_end * 4 / 6, rel=1e-12)
    assert np.abs(s.mean_u).max() < 1e-8 * 2e-6
    assert s.rms_u == pytest.approx(np.abs(shape) / math.sqrt(2), rel=1e-8)
    assert s.F_max == pytest.approx(k[:4] * np.abs(shape[:4]), rel=1e-8)
    # b = 0: every zero crossing changes flank; two a period per mesh
    assert list(s.impacts) == [2 * 4] * 4
    assert s.back_frac == pytest.approx([0.5] * 4, abs=1e-8)
    assert s.sep_frac == pytest.approx([0.0] * 4, abs=1e-15)


def test_contact_event_times_of_one_mesh_in_free_flight():
    """No twist springs, no damping, no torque: half a1 flies into mesh 1 and bounces.

    Separated, every half moves uniformly; in contact delta1 - b is a harmonic oscillator of
    omega = cos(beta) sqrt(k (1/m_a1 + 1/m_b1)) (nothing else acts on a1 and b1), so
    t1 = b/(c w) (drive flank touched), t2 = t1 + pi/omega (left), t3 = t2 + 2b/(c w)
    (back flank touched), t4 = t3 + pi/omega (left). Mesh 3 has a wide backlash so b1's
    recoil does not reach it.
    """
    b, w = 5e-5, 0.05                                     # m, m/s of u_a1
    params = {"k_twist[1]": 0.0, "k_twist[2]": 0.0, "k_twist[3]": 0.0, "zeta_mesh": 0.0,
              "zeta_twist": 0.0, "kappa[1]": 0.0, "b[3]": 5e-3}
    c = math.cos(BASELINE["beta"])
    m = BASELINE["J_a1"] / BASELINE["r_a"] ** 2
    omega = c * math.sqrt(BASELINE["k_mean[1]"] * 2 / m)
    rate = np.array([c * w, 0, 0, 0, w, 0, 0])            # only u_a1 moves
    t1 = b / (c * w)
    t2 = t1 + math.pi / omega
    t3 = t2 + 2 * b / (c * w)
    t4 = t3 + math.pi / omega
    t_end = t4 + 0.5 * b / (c * w)
    run = simulate(params, NO_TORQUE, f_mesh=550.0, t_end=t_end,
                   state0=State(0.0, 0.0, np.zeros(7), rate))
    events = [(e.t, e.mesh, e.before, e.after) for e in run.events]
    assert [e[1:] for e in events] == [(1, 0, 1), (1, 1, 0), (1, 0, -1), (1, -1, 0)]
    # rtol 1e-10 on a uniform / harmonic motion: event times to ~1e-12 s; 1e-10 relative is safe
    assert [e[0] for e in events] == pytest.approx([t1, t2, t3, t4], rel=1e-10)
    s = run.stats
    assert list(s.impacts) == [2, 0, 0, 0]
    in_contact = 2 * math.pi / omega
    assert s.sep_frac[0] == pytest.approx(1 - in_contact / t_end, rel=1e-10)
    assert s.back_frac[0] == pytest.approx(0.5 * in_contact / t_end, rel=1e-10)
    assert s.mode_frac[1] == pytest.approx(in_contact / t_end, rel=1e-10)
    assert s.mode_frac[0] == pytest.approx(1 - in_contact / t_end, rel=1e-10)
    # separated after the rebound: delta1 returns at -c w (elastic impact)
    assert run.final.delta_rate[0] == pytest.approx(c * w, rel=1e-9)
    # peak force of the impact: k * (c w / omega) (undamped harmonic half-wave)
    assert s.F_max[0] == pytest.approx(BASELINE["k_mean[1]"] * c * w / omega, rel=1e-9)


def test_grazing_touch_inside_one_step_is_found():
    """Halves a1, a2 swing on their twist spring (meshes open); delta1 = c u_a1 peaks 1e-6 b
    beyond the backlash. The overshoot lasts ~3e-3/omega, far shorter than a step, and has
    no sign change at step ends: only the check for an extremum inside the step finds it.
    """
    b, k_u = 5e-5, 1e8
    m = BASELINE["J_a1"] / BASELINE["r_a"] ** 2
    c = math.cos(BASELINE["beta"])
    omega = math.sqrt(2 * k_u / m)
    w = (1 + 1e-6) * b * omega / c                     # u_a1' = w, u_a2' = -w: peak delta1
    rate = np.array([c * w, -c * w, 0, 0, 2 * w, 0, 0])
    params = {"zeta_mesh": 0.0, "zeta_twist": 0.0, "kappa[1]": 0.0}
    run = simulate(params, NO_TORQUE, 550.0, 2.0 / omega,
                   state0=State(0.0, 0.0, np.zeros(7), rate))
    first = run.events[:2]
    assert sorted((e.mesh, e.before, e.after) for e in first) == [(1, 0, 1), (2, 0, -1)]
    t_touch = math.asin(1 / (1 + 1e-6)) / omega
    # the touch time is ill-conditioned (tangential): dt ~ sqrt(rtol) / omega
    assert [e.t for e in first] == pytest.approx([t_touch] * 2, abs=1e-4 / omega)


def test_mesh_force_output_follows_the_stiffness_formula():
    """F_i = k_i(t) f(delta_i) + c_i delta_i', k_i = k(1 + sum kappa_j cos(j phi_i + psi_j)),
    phi_i = 2 pi f_mesh t + phi0_i (docs/model.md §2), evaluated at the returned trajectory."""
    params = {**UNEQUAL, "kappa[1]": 0.15, "kappa[2]": -0.05, "kappa[4]": 0.03,
              "psi[1]": 0.4, "psi[2]": -1.1, "psi[4]": 2.0,
              "phi0[1]": 0.0, "phi0[2]": 0.7, "phi0[3]": 1.9, "phi0[4]": -0.3}
    f = 900.0
    t = np.linspace(0.0, 12 / f, 97)
    run = simulate(params, UNEQUAL_TORQUES, f, t[-1], t_eval=t)
    p = {**BASELINE, **params}
    m, _, _ = six_dof(params)
    masses = np.diag(m)
    for i, (x, y) in enumerate([(0, 2), (1, 3), (2, 4), (3, 5)]):
        phi = 2 * math.pi * f * t + p[f"phi0[{i + 1}]"]
        k = p[f"k_mean[{i + 1}]"] * (1 + sum(p[f"kappa[{j}]"] * np.cos(j * phi + p[f"psi[{j}]"])
                                             for j in range(1, 6)))
        b = p[f"b[{i + 1}]"]
        d = run.delta[:, i]
        stretch = np.where(d > b, d - b, np.where(d < -b, d + b, 0.0))
        me = masses[x] * masses[y] / (masses[x] + masses[y])
        c = 2 * p["zeta_mesh"] * math.sqrt(p[f"k_mean[{i + 1}]"] * me)
        expected = k * stretch + c * run.delta_rate[:, i]
        assert run.force[:, i] == pytest.approx(expected, rel=1e-9, abs=1e-6)


def test_quasi_static_response_follows_the_varying_stiffness():
    """At a mesh frequency far below the modes the deflections are the static solution of the
    6-DOF model with the instantaneous stiffness k_i(t): checks kappa, psi, phi0 in the RHS.
    Equal backlash: then pressing every flank needs no twist and delta = b + deflection."""
    params = {**UNEQUAL, **{f"b[{i}]": 5e-5 for i in range(1, 5)},
              "kappa[1]": 0.2, "kappa[3]": 0.05, "psi[1]": 0.5, "psi[3]": -0.8,
              "phi0[2]": 1.0, "phi0[3]": 2.5, "zeta_mesh": 0.3, "zeta_twist": 0.3}
    f = 5.0                                        # Hz, modes at ~1e3 Hz
    t = np.linspace(0.08, 0.15, 5)                 # after the start transient has died
    run = simulate(params, UNEQUAL_TORQUES, f, t[-1], t_eval=t)
    p = {**BASELINE, **params}
    m, d, k_mean = six_dof(params)
    q = load_vector(params, UNEQUAL_TORQUES)
    n = RIGID
    relieved = q - m @ n * (n @ q) / (n @ m @ n)
    b = np.array([p[f"b[{i}]"] for i in range(1, 5)])
    for row, tk in enumerate(t):
        k = k_mean.copy()
        for i in range(4):
            phi = 2 * math.pi * f * tk + p[f"phi0[{i + 1}]"]
            k[i] *= 1 + sum(p[f"kappa[{j}]"] * math.cos(j * phi + p[f"psi[{j}]"])
                            for j in range(1, 6))
        bordered = np.zeros((7, 7))
        bordered[:6, :6] = d.T @ np.diag(k) @ d
        bordered[:6, 6] = bordered[6, :6] = m @ n
        u = np.linalg.solve(bordered, np.append(relieved, 0.0))[:6]
        deflection = (d @ u)[:4]
        got = run.delta[row, :4] - b               # all meshes stay on the drive flank
        # quasi-static lag ~ 2 zeta f / f_n ~ 4e-3 of the varying part (measured < 1e-3 of the
        # deflection); 1 % still catches a wrong phase or harmonic (kappa moves it by 20 %)
        assert got == pytest.approx(deflection, rel=1e-2)
        assert np.all(run.delta[row, :4] > b)


def energy(params, torques, delta, rate):
    """Kinetic (relative motion) + strain - load potential, from the 6-DOF model, SI."""
    m, d, k = six_dof(params)
    b = np.array([{**BASELINE, **params}[f"b[{i}]"] for i in range(1, 5)] + [0.0] * 3)
    stretch = np.where(delta > b, delta - b, np.where(delta < -b, delta + b, 0.0))
    stretch[4:] = delta[4:]
    v = relative_to_absolute(m, d, rate)
    u = relative_to_absolute(m, d, delta)
    return 0.5 * v @ m @ v + 0.5 * k @ stretch ** 2 - u @ load_vector(params, torques)


def test_energy_is_conserved_through_separations():
    """zeta = 0, kappa = 0, balanced torques: E = T + V - u.Q is constant across impacts."""
    params = {**UNEQUAL, "kappa[1]": 0.0, "zeta_mesh": 0.0, "zeta_twist": 0.0,
              "r_a": 0.1, "r_c": 0.1}
    torques = {"tau_in": 70.0, "tau_load1": 40.0, "tau_load2": 60.0}   # 40/r_a + 60/r_c = 70/r_b
    start = simulate(params, torques, f_mesh=100.0, t_end=1e-6).final   # static state
    m, d, _ = six_dof(params)
    kick = d @ np.array([0.03, -0.02, 0.0, 0.01, 0.0, -0.015])          # m/s
    state0 = State(0.0, 0.0, start.delta, start.delta_rate + kick)
    t = np.linspace(0.0, 0.02, 401)
    run = simulate(params, torques, f_mesh=100.0, t_end=0.02, t_eval=t, state0=state0)
    assert len(run.events) > 20                          # the motion does separate and impact
    e = np.array([energy(params, torques, x, v) for x, v in zip(run.delta, run.delta_rate)])
    scale = 0.5 * kick @ kick * 10.0                     # kinetic energy order of the kick
    # 20 ms of ~1e4 steps at rtol 1e-10: the energy drifts by ~1e-9 of its scale; allow 1e-7
    assert np.abs(e - e[0]).max() < 1e-7 * scale


def test_damping_dissipates_sum_c_rate_squared():
    """With damping, E(t_end) - E(0) = -int sum c_i delta_i'^2 dt; c from docs/model.md §2."""
    params = {"kappa[1]": 0.0, "zeta_mesh": 0.03, "zeta_twist": 0.05}
    torques = {"tau_in": 100.0, "tau_load1": 50.0, "tau_load2": 50.0}
    start = simulate(params, torques, f_mesh=100.0, t_end=1e-6).final
    m, d, k = six_dof(params)
    kick = d @ np.array([0.02, 0.0, -0.01, 0.0, 0.0, 0.0])
    t = np.linspace(0.0, 0.004, 40001)
    run = simulate(params, torques, f_mesh=100.0, t_end=t[-1], t_eval=t,
                   state0=State(0.0, 0.0, start.delta, start.delta_rate + kick))
    assert len(run.events) > 0
    me = 4.5                                              # 9 kg halves, pairs of equal mass
    c = np.array([2 * 0.03 * math.sqrt(5e8 * me)] * 4 + [2 * 0.05 * math.sqrt(1e8 * me)] * 3)
    power = (run.delta_rate ** 2) @ c
    dt = t[1] - t[0]
    lost = dt * (power.sum() - 0.5 * (power[0] + power[-1]))           # trapezoid
    e0 = energy(params, torques, run.delta[0], run.delta_rate[0])
    e1 = energy(params, torques, run.delta[-1], run.delta_rate[-1])
    # trapezoid over 4e4 intervals of a power with kinks at the events: measured 7e-10
    # relative; a 10 % error in one damping coefficient would show as ~5e-2
    assert e0 - e1 == pytest.approx(lost, rel=1e-7)


def test_static_window_has_known_statistics():
    """kappa = 0: the static state is an equilibrium; stats are the static values exactly."""
    params = {"kappa[1]": 0.0}
    run = simulate(params, None, f_mesh=50.0, t_end=0.2, record_from=0.05)
    s = run.stats
    forces = static_mesh_forces(params)
    static = forces / 5e8 + 5e-5
    assert s.stat_time == pytest.approx(0.15, rel=1e-12)
    assert s.mean_u[:4] == pytest.approx(static, rel=1e-12)
    assert s.rms_u == pytest.approx(np.abs(s.mean_u), rel=1e-12)
    assert np.abs(s.std_u).max() < 1e-15
    # x = delta/b_c ~ 1 carries the backlash, so rtol 1e-10 resolves delta to 1e-10 b_c and a
    # force to k b_c 1e-10 = 2.5e-6 N (the steps grow huge on a state at rest); allow 4x that
    force_tol = 4 * 1e-10 * 5e8 * B_C
    assert s.F_max == pytest.approx(forces, abs=force_tol)
    f_nom = 100.0 / (4 * 0.1 * math.cos(BASELINE["beta"]))
    assert s.Kd == pytest.approx(forces / f_nom, abs=force_tol / f_nom)
    assert list(s.sep_frac) == [0.0] * 4 and list(s.impacts) == [0] * 4
    assert s.mode_frac == pytest.approx([0, 0, 0, 0, 0, 1], abs=0)
    assert run.events == ()


def test_continuation_two_halves_equal_one_run():
    """Restarting from the final state (with its mesh phase) continues the same motion."""
    params = {"zeta_mesh": 0.01}
    torques = {"tau_in": 20.0, "tau_load1": 10.0, "tau_load2": 10.0}   # light load: impacts
    f, t_end = 1650.0, 16 / 1650.0
    whole = simulate(params, torques, f, t_end)
    first = simulate(params, torques, f, 0.5 * t_end)
    second = simulate(params, torques, f, t_end, state0=first.final)
    assert len(first.events) > 4 and len(second.events) > 4
    assert [e.mesh for e in first.events + second.events] == [e.mesh for e in whole.events]
    # The restart changes the step sequence, so the runs differ by a share of the global error.
    # That error, measured against rtol 1e-12, is 3e-11 b_c in delta and 3e-8 of the largest
    # rate here: bounds of 1e-9 b_c and 1e-6 lie well above it.
    assert np.abs(second.final.delta - whole.final.delta).max() < 1e-9 * B_C
    scale = np.abs(whole.final.delta_rate).max()
    assert np.abs(second.final.delta_rate - whole.final.delta_rate).max() < 1e-6 * scale
    assert second.final.mesh_phase == pytest.approx(whole.final.mesh_phase, abs=1e-9)
    assert second.final.contact == whole.final.contact
    assert [e.t for e in first.events + second.events] == pytest.approx(
        [e.t for e in whole.events], abs=1e-12)


def test_sweep_continues_each_point_from_the_previous():
    freqs = [500.0, 520.0]
    points = sweep(BASELINE, None, freqs, settle_periods=4, record_periods=2)
    assert [p.f_mesh for p in points] == freqs
    first = simulate(BASELINE, None, 500.0, 6 / 500.0, record_from=4 / 500.0)
    t0 = first.final.t
    second = simulate(BASELINE, None, 520.0, t0 + 6 / 520.0, record_from=t0 + 4 / 520.0,
                      state0=first.final)
    assert points[1].stats.rms_u == pytest.approx(second.stats.rms_u, rel=1e-12)
    assert points[1].final.delta == pytest.approx(second.final.delta, rel=1e-12)


def test_unequal_backlash_static_state_is_an_equilibrium():
    """With unequal backlash the flanks cannot all be pressed without twisting the halves; the
    start state must still be at rest (kappa = 0, so nothing drives it)."""
    params = {**UNEQUAL, "kappa[1]": 0.0}
    run = simulate(params, UNEQUAL_TORQUES, 500.0, 2e-3, t_eval=[0.0, 2e-3])
    assert np.abs(run.delta[1] - run.delta[0]).max() < 1e-9 * B_C
    assert np.abs(run.delta_rate).max() < 1e-8
    b = np.array([UNEQUAL[f"b[{i}]"] for i in range(1, 5)])
    contact = np.array(run.final.contact)
    assert np.all((contact == 0) == (np.abs(run.delta[0, :4]) <= b))
    assert run.events == ()


def test_power_flow_modes():
    assert power_flow_mode((0, 0, 0, 0)) == 0
    assert power_flow_mode((0, -1, 0, 0)) == 1
    assert power_flow_mode((1, 1, 0, 0)) == 2 and power_flow_mode((0, 0, 1, -1)) == 2
    assert power_flow_mode((1, 0, 0, 1)) == 3 and power_flow_mode((0, 1, -1, 0)) == 3
    assert power_flow_mode((1, 1, -1, 0)) == 4
    assert power_flow_mode((1, 1, 1, 1)) == 5


# ---------------------------------------------------------------- errors

@pytest.mark.parametrize("params, words", [
    ({"k_mean[5]": 1e8}, "k_mean[5]"),
    ({"b[2]": -1e-5}, "b[2]"),
    ({"beta": 2.0}, "beta"),
    ({"kappa[1]": 0.7, "kappa[2]": 0.4}, "kappa"),
    ({"J_b1": 0.0}, "J_b1"),
    ({"mesh_phase_source": 1}, "mesh_phase_source"),
    ({"z_b": 5.5}, "z_b"),
])
def test_bad_parameters_raise_naming_them(params, words):
    with pytest.raises(ValueError, match=words.replace("[", r"\[").replace("]", r"\]")):
        simulate(params, None, 550.0, 1e-3)


def test_bad_inputs_and_times_raise():
    with pytest.raises(ValueError, match="tau_out"):
        simulate(None, {"tau_out": 1.0}, 550.0, 1e-3)
    with pytest.raises(ValueError, match="t_end"):
        simulate(None, None, 550.0, 0.0)
    with pytest.raises(ValueError, match="record_from"):
        simulate(None, None, 550.0, 1e-3, record_from=2e-3)
    with pytest.raises(ValueError, match="f_mesh"):
        simulate(None, None, -1.0, 1e-3)
    bad = State(0.0, 0.0, np.array([1e-4, 0, 0, 0, 0, 0, 0]), np.zeros(7))
    with pytest.raises(ValueError, match="delta5"):
        simulate(None, None, 550.0, 1e-3, state0=bad)


def test_failure_says_when():
    rate = np.array([math.cos(BASELINE["beta"]) * 0.05, 0, 0, 0, 0.05, 0, 0])
    with pytest.raises(IntegrationError, match=r"t = [0-9.e-]+ s"):
        simulate({"zeta_mesh": 0.0}, NO_TORQUE, 550.0, 0.01, max_events=1,
                 state0=State(0.0, 0.0, np.zeros(7), rate))


def test_fmu_parameter_dict_is_accepted():
    """The FMU's own extra parameters pass (prescribed phase); its tolerances do not matter."""
    params = {**BASELINE, "mesh_phase_source": 0, "w_in_start": 62.8, "rtol": 1e-8,
              "atol": 1e-12}
    assert static_mesh_forces(params) == pytest.approx(static_mesh_forces(BASELINE))
    assert reduce(resolve_params(params), resolve_inputs()).omega_n == pytest.approx(
        math.sqrt(5e8 / 4.5))


def test_sweep_reports_progress():
    seen = []
    sweep(BASELINE, None, [600.0, 610.0], settle_periods=1, record_periods=1,
          progress=lambda i, n, point: seen.append((i, n, point.f_mesh)))
    assert seen == [(0, 2, 600.0), (1, 2, 610.0)]
    with pytest.raises(ValueError, match="freqs"):
        sweep(BASELINE, None, [0.0])


# ---------------------------------------------------------------- slow: the operating points

@pytest.mark.slow
def test_baseline_550_hz_statistics_converge_with_tolerance():
    """300 mesh periods at 550 Hz, window the last 100: rtol 1e-10 against rtol 1e-12.

    The motion is periodic and damped, so global errors stay near the local ones. Measured:
    RMS 1e-14, std 7e-11, F_max 2e-10 relative (k b_c rtol / F ~ 1e-8 is the a-priori bound
    for F); asserted with bounds 1e-9, 1e-6, 1e-6.
    """
    f = 550.0
    run = simulate(BASELINE, None, f, 300 / f, record_from=200 / f)
    tight = simulate(BASELINE, None, f, 300 / f, record_from=200 / f, rtol=1e-12, atol=1e-14)
    assert run.stats.rms_u == pytest.approx(tight.stats.rms_u, rel=1e-9)
    assert run.stats.std_u == pytest.approx(tight.stats.std_u, rel=1e-6)
    assert run.stats.F_max == pytest.approx(tight.stats.F_max, rel=1e-6)


@pytest.mark.slow
def test_baseline_550_hz_is_periodic_with_the_papers_load_sharing():
    """Paper §3.1: at 550 Hz all four meshes stay in contact (mode V), K_d1 = K_d3,
    K_d2 = K_d4 and K_d2 > K_d1; the motion is periodic (two windows agree)."""
    f = 550.0
    points = sweep(BASELINE, None, [f, f], settle_periods=200, record_periods=100)
    a, b = points[0].stats, points[1].stats
    assert a.rms_u == pytest.approx(b.rms_u, rel=1e-9)
    assert a.mode_frac[5] == 1.0 and list(a.sep_frac) == [0.0] * 4
    assert a.Kd[0] == pytest.approx(a.Kd[2], rel=1e-9)
    assert a.Kd[1] == pytest.approx(a.Kd[3], rel=1e-9)
    assert a.Kd[1] > a.Kd[0]
