"""The run-up verification cases: the FMU in rotation mode (mesh phase from the pinion's
angle) through FMI under a torque schedule fixed in advance, as a co-simulation drives it,
against the reference's 6-DOF solver (docs/model.md §8): one run-up that stays in contact,
checked point by point (case_runup), and one into separation, chaotic, checked as spreads
(case_runup_separating).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from harness import fmi
from harness import reference as ref
from harness.protocol import N_MESH, omega_n
from harness.analysis.six_dof import HALVES
from harness.verification.fmu_runs import PULSE, SCHEDULE_OUTPUTS, fmu_schedule
from harness.verification.problem import Problem
from harness.verification.tolerances import Check, check

RPM = 2.0 * math.pi / 60.0


@dataclass(frozen=True)
class RunUp:
    """A run-up in rotation mode (mesh_phase_source = 1), driven like a co-simulation.

    The train accelerates at a constant rate from w_start to w_end over `duration`: the loads
    follow the square of the nominal speed w(t) = w_start + alpha t (at each interval's
    midpoint), tau_load1 = tau_load2 = load_ref (w / w_ref)^2, and tau_in balances them plus a
    constant accelerating torque tau_acc = alpha r_b^2 sum(J_x / r_x^2) (docs/model.md §2.6:
    the rigid-body mode then accelerates at alpha). The schedule is fixed in advance from this
    nominal ramp, not fed back from either solver, so both see the same inputs. The default
    passes the mesh frequency from 275 to 825 Hz, through the first mode (750.3 Hz) at the
    end, and stays in contact: the reference's smallest delta_i - b_i is 1.3e-7 m.
    """
    w_start_rpm: float = 300.0
    w_end_rpm: float = 900.0
    duration: float = 0.2          # s
    step: float = 1e-4             # s, communication step
    window: int = 50               # communication steps per statistics window (5 ms)
    load_ref: float = 50.0         # N.m on each output shaft at w_ref
    w_ref_rpm: float = 600.0
    start_state: int = 1           # quasi-static (when the FMU declares start_state)


RUNUP = RunUp()


# A run-up that passes into separation: 1600 -> 2400 rpm (1467 -> 2200 Hz) in 0.2 s. The teeth
# lose contact at 71 ms (1770 rpm) and impact from then on; the motion turns chaotic at ~88 ms
# (two FMU runs 1e-6 apart part from 1e-12 m there to 1e-5 m by 105 ms). Its statistics over
# 50 ms windows are compared as spreads of both solvers (case_runup_separating).
RUNUP_SEPARATING = RunUp(w_start_rpm=1600.0, w_end_rpm=2400.0, window=500)
N_SEPARATING_FMU_RUNS = 8
N_SEPARATING_REF_RUNS = 3


def runup_schedule(params: Mapping[str, float], ru: RunUp = RUNUP):
    """(t, tau_in, tau_load1, tau_load2): communication times and the torques of each
    interval (RunUp's docstring)."""
    n = int(round(ru.duration / ru.step))
    t = np.arange(n + 1) * ru.step
    w0, w1 = ru.w_start_rpm * RPM, ru.w_end_rpm * RPM
    alpha = (w1 - w0) / ru.duration
    r_b = params["r_b"]
    inertia = sum(params[f"J_{h}"] / params[f"r_{h[0]}"] ** 2 for h in HALVES) * r_b ** 2
    w = w0 + alpha * (t[:-1] + 0.5 * ru.step)
    load = ru.load_ref * (w / (ru.w_ref_rpm * RPM)) ** 2
    tau_in = r_b * (load / params["r_a"] + load / params["r_c"]) + alpha * inertia
    return t, tau_in, load, load.copy()


def mesh_damping(params: Mapping[str, float]) -> np.ndarray:
    """c_1..4 [N.s/m] of docs/model.md §2.7 from the FMU's declared parameters."""
    m = {h: params[f"J_{h}"] / params[f"r_{h[0]}"] ** 2 for h in HALVES}
    pairs = (("a1", "b1"), ("a2", "b2"), ("b1", "c1"), ("b2", "c2"))
    return np.array([2.0 * params["zeta_mesh"] * math.sqrt(
        params[f"k_mean[{i + 1}]"] * m[x] * m[y] / (m[x] + m[y])) for i, (x, y) in
        enumerate(pairs)])


def runup_force_tolerance(pb: Problem, delta: np.ndarray, delta_rate: np.ndarray) -> float:
    """TOLERANCES['runup_force'] in N for a run whose deltas and rates [m, m/s] (the
    reference's, rows of 7) are given: the deflection, damping and mesh-phase terms."""
    p, rtol, atol = pb.params, pb.rtol, pb.atol
    k_mean = np.array([p[f"k_mean[{i}]"] for i in range(1, N_MESH + 1)])
    kappa = np.array([p[f"kappa[{j}]"] for j in range(1, 6)])
    b = np.array([p[f"b[{i}]"] for i in range(1, N_MESH + 1)])
    delta_max = float(np.abs(delta).max())
    rate_max = float(np.abs(delta_rate).max())
    stretch = float(np.maximum(np.abs(delta[:, :N_MESH]) - b, 0.0).max())
    pitch = 2.0 * math.pi * p["r_b"] / p["z_b"]
    return pb.tol["runup_force"].value * (
        k_mean.max() * (1.0 + kappa.sum()) * (atol + rtol * delta_max)
        + mesh_damping(p).max() * (atol * omega_n(p) + rtol * rate_max)
        + k_mean.max() * (np.arange(1, 6) @ kappa) * stretch * (p["z_b"] / p["r_b"])
        * (2.0 * atol + rtol * (pitch + delta_max)))


def case_runup(pb: Problem, ru: RunUp = RUNUP) -> tuple[list[Check], dict]:
    """The FMU in rotation mode through FMI under RunUp's torque schedule against the
    reference's 6-DOF solver: the speeds and phi_in at every communication point, F_mesh
    there, F_max, sep_frac and impacts of every window (TOLERANCES['runup_*'])."""
    r = _runup_runs(pb, ru)
    checks = (_speed_checks(pb, r) + _angle_checks(pb, r) + _force_checks(pb, r)
              + _contact_checks(pb, r))
    return checks, _runup_info(r)


@dataclass
class _RunUpRuns:
    """Both solvers' runs of one RunUp and what the checks say about them."""
    case: str
    where: str
    t: np.ndarray
    got: dict                  # the FMU's outputs by name, at every communication point
    stats: list                # the FMU's statistics of each window
    run: object                # the reference's ScheduleResult
    phases: list               # the FMU's mesh_phase[1..4] names, if it declares them
    start_state: int
    declared: bool


def _runup_runs(pb: Problem, ru: RunUp) -> _RunUpRuns:
    p = pb.params
    variables = fmi.variables_by_name(pb.md)
    declared = "start_state" in variables
    phases = [f"mesh_phase[{i}]" for i in range(1, N_MESH + 1)]
    phases = phases if all(name in variables for name in phases) else []
    start_state = ru.start_state if declared else 0      # without it the FMU starts as 0
    setting = {"mesh_phase_source": 1, "w_in_start": ru.w_start_rpm * RPM}
    if declared:
        setting["start_state"] = start_state
    t, tau_in, tau_load1, tau_load2 = runup_schedule(p, ru)
    outputs, stats = fmu_schedule(pb, t, tau_in, tau_load1, tau_load2, ru.window, setting,
                                  SCHEDULE_OUTPUTS + tuple(phases))
    run = ref.simulate_schedule({**p, **setting, "start_state": start_state},
                                ref.schedule(t, tau_in, tau_load1, tau_load2),
                                windows=t[::ru.window])
    got = {name: np.array([o[name] for o in outputs]) for name in outputs[0]}
    case = f"runup {ru.w_start_rpm:g}-{ru.w_end_rpm:g} rpm"
    where = (f"start_state {start_state}, {len(t) - 1} steps of {ru.step:g} s, "
             f"{len(run.windows)} windows of {ru.window * ru.step * 1e3:g} ms")
    return _RunUpRuns(case, where, t, got, stats, run, phases, start_state, declared)


def _speed_checks(pb: Problem, r: _RunUpRuns) -> list[Check]:
    """The speeds against the FMU's error scale of v_b2, and of v_a1 = delta1'/cos(beta) -
    v_b2 - delta6'."""
    p, run = pb.params, r.run
    atol_v = pb.atol * omega_n(p)
    beta, r_b = p["beta"], p["r_b"]
    rate_max = float(np.abs(run.delta_rate).max())
    s_b2 = atol_v + pb.rtol * np.abs(run.w_in) * r_b
    s_rel = atol_v + pb.rtol * rate_max
    scale = {"w_in": s_b2 / r_b,
             "w_out1": ((1.0 / math.cos(beta) + 1.0) * s_rel + s_b2) / p["r_a"],
             "w_out2": ((1.0 / math.cos(beta) + 1.0) * s_rel + s_b2) / p["r_c"]}
    growth = pb.tol["runup_speed"].value
    checks = []
    for name, sc in scale.items():
        want = getattr(run, name)
        diff, tol = np.abs(r.got[name] - want), growth * sc
        k = int(np.argmax(diff / tol))
        checks.append(check(r.case, f"{name} |diff| at worst ratio", diff[k], tol[k], "rad/s",
                            f"at t = {r.t[k] * 1e3:.1f} ms ({want[k] / RPM:.1f} rpm); largest "
                            f"relative difference {(diff / np.abs(want)).max():.2g}; "
                            f"{r.where}"))
    return checks


def _angle_checks(pb: Problem, r: _RunUpRuns) -> list[Check]:
    """phi_in, and the rotation-mode mesh phase itself (phi_1,3 add (z_b/r_b) delta6)."""
    p, run, rtol, atol = pb.params, r.run, pb.rtol, pb.atol
    r_b = p["r_b"]
    pitch = 2.0 * math.pi * r_b / p["z_b"]
    tol = pb.tol["runup_angle"].value * (atol + rtol * pitch) / r_b
    diff = np.abs(r.got["phi_in"] - run.phi_in)
    checks = [check(r.case, "phi_in max |diff|", diff.max(), tol, "rad",
                    f"{run.phi_in[-1]:.4g} rad turned")]
    if r.phases:
        delta_max = float(np.abs(run.delta).max())
        tol = pb.tol["runup_angle"].value * (p["z_b"] / r_b) * (
            2.0 * atol + rtol * (pitch + delta_max))
        fmu_phase = np.column_stack([r.got[name] for name in r.phases])
        diff = np.abs(np.angle(np.exp(1j * (fmu_phase - run.mesh_phase))))
        checks.append(check(r.case, "mesh_phase[1..4] max |diff|", diff.max(), tol, "rad",
                            "wrapped to (-pi, pi]"))
    return checks


def _fmu_forces(r: _RunUpRuns) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F_mesh at each point, the FMU's F_max, the reference's F_max of each window)."""
    fmu_f = np.column_stack([r.got[f"F_mesh[{i}]"] for i in range(1, N_MESH + 1)])
    fmu_fmax = np.array([[s[f"F_max[{i}]"] for i in range(1, N_MESH + 1)] for s in r.stats])
    ref_fmax = np.array([w.stats.F_max for w in r.run.windows])
    return fmu_f, fmu_fmax, ref_fmax


def _force_checks(pb: Problem, r: _RunUpRuns) -> list[Check]:
    """Forces: the deflection, damping and mesh-phase terms of the FMU's error scale."""
    run = r.run
    tol_f = runup_force_tolerance(pb, run.delta, run.delta_rate)
    fmu_f, fmu_fmax, ref_fmax = _fmu_forces(r)
    checks = []
    for i in range(N_MESH):
        diff = np.abs(fmu_f[:, i] - run.F_mesh[:, i])
        k = int(np.argmax(diff))
        checks.append(check(r.case, f"F_mesh[{i + 1}] max |diff|", diff[k], tol_f, "N",
                            f"at t = {r.t[k] * 1e3:.1f} ms, F = {run.F_mesh[k, i]:.1f} N "
                            f"(relative {diff[k] / abs(run.F_mesh[k, i]):.2g})"))
    for i in range(N_MESH):
        diff = np.abs(fmu_fmax[:, i] - ref_fmax[:, i])
        k = int(np.argmax(diff))
        checks.append(check(r.case, f"F_max[{i + 1}] max |diff| over the windows", diff[k],
                            tol_f, "N", f"window {k + 1} of {len(diff)}, F_max = "
                            f"{ref_fmax[k, i]:.1f} N (relative "
                            f"{diff[k] / abs(ref_fmax[k, i]):.2g})"))
    return checks


def _contact_checks(pb: Problem, r: _RunUpRuns) -> list[Check]:
    """Contact: the schedule stays in contact in both, exactly."""
    p, run = pb.params, r.run
    b = np.array([p[f"b[{i}]"] for i in range(1, N_MESH + 1)])
    ref_sep = np.array([w.stats.sep_frac for w in run.windows])
    fmu_sep = np.array([[s[f"sep_frac[{i}]"] for i in range(1, N_MESH + 1)] for s in r.stats])
    ref_imp = np.array([w.stats.impacts for w in run.windows])
    fmu_imp = np.array([[s[f"impacts[{i}]"] for i in range(1, N_MESH + 1)] for s in r.stats])
    margin = float((np.abs(run.delta[:, :N_MESH]) - b).min())
    contact_note = (f"reference: smallest delta_i - b_i {margin:.3g} m, {len(run.events)} "
                    "contact events" + ("" if not run.events else
                                        "; the schedule separates: the strict checks presume "
                                        "contact"))
    tol = pb.tol["runup_contact"].value
    checks = [check(r.case, "sep_frac[1..4] max |diff| over the windows",
                    np.abs(fmu_sep - ref_sep).max(), tol, "share",
                    f"{contact_note}; FMU largest {fmu_sep.max():.3g}, reference "
                    f"{ref_sep.max():.3g}"),
              check(r.case, "impacts[1..4] |diff| summed over the windows",
                    np.abs(fmu_imp - ref_imp).sum(), tol, "impacts",
                    f"FMU {int(fmu_imp.sum())}, reference {int(ref_imp.sum())}")]
    if run.events:        # the in-contact presumption itself
        checks.append(check(r.case, "reference contact events", len(run.events), tol,
                            "events", contact_note))
    return checks


def _runup_info(r: _RunUpRuns) -> dict:
    run = r.run
    fmu_f, fmu_fmax, ref_fmax = _fmu_forces(r)
    return {"start_state": r.start_state, "start_state_declared": r.declared,
            "steps": len(r.t) - 1, "windows": len(run.windows),
            "reference_steps": run.n_steps, "w_end_rpm": float(run.w_in[-1] / RPM),
            "max_relative": {
                "w_in": float((np.abs(r.got["w_in"] - run.w_in) / np.abs(run.w_in)).max()),
                "F_mesh": float((np.abs(fmu_f - run.F_mesh) / np.abs(run.F_mesh)).max()),
                "F_max": float((np.abs(fmu_fmax - ref_fmax) / np.abs(ref_fmax)).max())}}


def case_runup_separating(pb: Problem, ru: RunUp = RUNUP_SEPARATING,
                          fmu_runs: int = N_SEPARATING_FMU_RUNS,
                          ref_runs: int = N_SEPARATING_REF_RUNS) -> tuple[list[Check], dict]:
    """RUNUP_SEPARATING, which goes into separation and turns chaotic: single trajectories
    part, and a window's F_max and sep_frac are samples of a wide distribution (over 8 FMU
    runs 1e-6 apart, sep_frac[1] of 100-150 ms spreads 0.44..0.51; the unperturbed reference
    run lay below that range and its own perturbed runs inside it). So both solvers run
    perturbed (run k: the first interval's tau_load1 raised by PULSE x k, 1e-6 x k relative,
    for 0.1 ms; run 0 gets the schedule exactly), `fmu_runs` and `ref_runs` times, and each
    window's statistic is checked by the gap between the two ranges (0 where they overlap),
    against TOLERANCES['chaotic_kd'] (F_max, relative) and ['chaotic_mode'] (sep_frac, a
    share). The first window (0-50 ms, in contact, not yet sensitive) is also compared run 0
    against run 0 by the strict run-up rule (runup_force)."""
    p = pb.params
    declared = "start_state" in fmi.variables_by_name(pb.md)
    start_state = ru.start_state if declared else 0
    setting = {"mesh_phase_source": 1, "w_in_start": ru.w_start_rpm * RPM}
    if declared:
        setting["start_state"] = start_state
    t, tau_in, tau_load1, tau_load2 = runup_schedule(p, ru)

    def perturbed(k):
        load1 = tau_load1.copy()
        load1[0] *= 1.0 + PULSE * k
        return load1
    fmu = []
    for k in range(fmu_runs):
        pb.say(f"runup separating: FMU run {k + 1}/{fmu_runs}")
        fmu.append(fmu_schedule(pb, t, tau_in, perturbed(k), tau_load2, ru.window, setting)[1])
    refs = []
    for k in range(ref_runs):
        pb.say(f"runup separating: reference run {k + 1}/{ref_runs}")
        refs.append(ref.simulate_schedule({**p, **setting, "start_state": start_state},
                                          ref.schedule(t, tau_in, perturbed(k), tau_load2),
                                          windows=t[::ru.window]))
    run = refs[0]
    case = f"runup separating {ru.w_start_rpm:g}-{ru.w_end_rpm:g} rpm"
    first = next((e.t for e in run.events), None)
    where = (f"{len(run.windows)} windows of {ru.window * ru.step * 1e3:g} ms; {fmu_runs} FMU "
             f"and {ref_runs} reference runs 1e-6 apart; the reference separates first at "
             + (f"{first * 1e3:.1f} ms" if first is not None else "never")
             + f", {len(run.events)} contact events")
    checks = []
    for name, key in (("F_max", "chaotic_kd"), ("sep_frac", "chaotic_mode")):
        tol = pb.tol[key]
        for i in range(1, N_MESH + 1):
            worst = None
            for j in range(len(run.windows)):
                f_vals = [r[j][f"{name}[{i}]"] for r in fmu]
                r_vals = [float(getattr(r.windows[j].stats, name)[i - 1]) for r in refs]
                gap = max(min(r_vals) - max(f_vals), min(f_vals) - max(r_vals), 0.0)
                scale = max(abs(x) for x in r_vals)
                measured = gap / scale if tol.kind == "rel" and scale else gap
                if worst is None or measured > worst[0] or (
                        measured == worst[0] == 0.0 and j > 0):    # report the latest tie
                    worst = (measured, j, min(r_vals), max(r_vals), min(f_vals), max(f_vals))
            measured, j, r_lo, r_hi, f_lo, f_hi = worst
            checks.append(check(case, f"{name}[{i}] gap between the spreads, worst window",
                                measured, tol.value, f"{tol.kind}, between the spreads",
                                f"window {j + 1}: reference {r_lo:.4g}..{r_hi:.4g}, FMU "
                                f"{f_lo:.4g}..{f_hi:.4g}; {where}"))
    separated = sum(w.stats.sep_frac.max() > 0.0 for w in run.windows)
    checks.append(check(case, "windows without separation in the reference (the premise)",
                        len(run.windows) - separated, len(run.windows) - 2, "windows", where))
    # the first window, in contact and not yet sensitive: the strict run-up rule
    first_window = run.windows[0].stats
    span = slice(0, ru.window + 1)
    tol_f = runup_force_tolerance(pb, run.delta[span], run.delta_rate[span])
    for i in range(1, N_MESH + 1):
        diff = abs(fmu[0][0][f"F_max[{i}]"] - float(first_window.F_max[i - 1]))
        checks.append(check(case, f"F_max[{i}] first window, run 0 against run 0", diff, tol_f,
                            "N", f"in contact, F_max = {first_window.F_max[i - 1]:.1f} N "
                            f"(relative {diff / abs(first_window.F_max[i - 1]):.2g})"))
    info = {"start_state": start_state, "events": len(run.events),
            "first_separation_ms": None if first is None else first * 1e3,
            "reference_steps": run.n_steps}
    return checks, info
