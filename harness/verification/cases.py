"""The verification cases: the FMU against the reference solver on the same problem.

Every case runs both solvers and compares one quantity against a tolerance of
verification/tolerances.py. Quick cases: the static state, the linear modes, transients from
the static start, steady periodic points and a short sweep both ways; the run-ups in rotation
mode are verification/runup.py, the whole default sweep with its chaotic points and exit
frequency verification/full.py.
"""
from __future__ import annotations

import math
from typing import Mapping, Optional, Sequence

import numpy as np

from harness import fmi
from harness import reference as ref
from harness.analysis import poincare as pc
from harness.analysis.six_dof import six_dof
from harness.protocol import B_C, F_NAMES, N_MESH, N_U, U_NAMES
from harness.verification.fmu_runs import fmu_sweep, fmu_trajectory, period
from harness.verification.problem import Problem
from harness.verification.tolerances import Check, check, fmu_scale, rel


# Two periodic motions are the same orbit when their Poincaré points coincide to SAME_ORBIT
# (x = delta / b_c): 1e-6 is 10x the solvers' measured disagreement on a shared orbit
# (~1e-7), moves a peak force by ~6e-5 of F_max (see SETTLED), and is far below the distance
# between coexisting attractors (1e-2 and more).
SAME_ORBIT = 1e-6
# A periodic point is compared point by point only if both solvers' Poincaré returns repeat to
# SETTLED (x): a motion periodic to poincare.X_TOL = 1e-5 (5e-10 m) may still carry a slow
# transient, and k * 5e-10 m moves a peak force by ~6e-4 of F_max, more than the peak_force
# tolerance (~2e-4). 1e-6 (5e-11 m) moves it by ~6e-5; settled orbits repeat to ~1e-8.
SETTLED = 1e-6


def orbit_distance(a, b, p: int) -> float:
    """Distance between two period-p Poincaré sequences (m arrays K x 7) in x, over the p
    cyclic shifts (the same orbit may be caught at another point of its cycle)."""
    a, b = np.asarray(a) / B_C, np.asarray(b) / B_C
    n = min(len(a), len(b)) - p
    if n < 1:
        return math.inf
    return min(float(np.abs(a[k:k + n] - b[:n]).max()) for k in range(max(p, 1)))


def ref_stats(stats) -> dict:
    return stats.as_fmu_names()



# ---- cases ----------------------------------------------------------------------------------

PERTURBATION = 1e-12        # relative size of the state perturbation that measures growth


def amplification(pb: Problem, f: float, t: np.ndarray, run) -> np.ndarray:
    """How much the dynamics amplify a small error of the state by each time in t: a second
    reference run from the static start with delta_1 moved by PERTURBATION * b_c, the
    separation of the two relative to that move (>= 1). In contact near a stable orbit it stays
    ~1; on an impacting, chaotic transient it grows exponentially, and a solver's local
    errors grow with it, whatever the tolerance."""
    eps = PERTURBATION * ref.B_C
    delta0 = run.delta[0].copy()
    delta0[0] += eps
    start = ref.State(float(t[0]), 0.0, delta0, run.delta_rate[0].copy(), None)
    moved = ref.simulate(pb.params, pb.inputs, f, float(t[-1]), t_eval=t, state0=start)
    return np.maximum(1.0, np.abs(moved.delta - run.delta).max(axis=1) / eps)


def case_transient(pb: Problem, f: float, periods: int = 20, per_period: int = 20,
                   tight: bool = False) -> list[Check]:
    """All seven deltas point by point over `periods` mesh periods from the static start;
    the tolerance at each time is the rule of TOLERANCES['transient'] times the dynamics'
    own amplification of errors up to that time (amplification())."""
    name = "transient_tight" if tight else "transient"
    extra = {"rtol": 1e-10, "atol": 1e-16} if tight else None
    rtol, atol = (1e-10, 1e-16) if tight else (pb.rtol, pb.atol)
    t = np.arange(periods * per_period + 1) / (per_period * f)
    _, got = fmu_trajectory(pb, f, periods, per_period, extra)
    run = ref.simulate(pb.params, pb.inputs, f, float(t[-1]), t_eval=t)
    growth = amplification(pb, f, t, run)
    diff = np.abs(got - run.delta)
    tol = pb.tol[name].value * fmu_scale(rtol, atol, np.abs(run.delta).max()) * growth
    amp = np.abs(run.delta - run.delta[0]).max()
    checks = []
    for i in range(N_U):
        k = int(np.argmax(diff[:, i] / tol))
        checks.append(check(f"{name} {f:g} Hz", f"u[{i + 1}] |diff| at worst ratio",
                             diff[k, i], tol[k], "m",
                             f"at t = {t[k] * 1e3:.3f} ms, amplification there {growth[k]:.3g}"
                             f" (largest {growth.max():.3g}); dynamic amplitude {amp:.3g} m"))
    return checks


def peak_force_tol(pb: Problem, f_ref: float, base: float, delta_scale: float) -> float:
    """Relative tolerance on a peak force f_ref [N]: see TOLERANCES['peak_force']."""
    k_max = max(pb.params[f"k_mean[{i}]"] for i in range(1, N_MESH + 1)) * (
        1.0 + sum(abs(pb.params[f"kappa[{j}]"]) for j in range(1, 6)))
    error = pb.tol["peak_force"].value * fmu_scale(pb.rtol, pb.atol, delta_scale)
    return max(base, k_max * error / abs(f_ref)) if f_ref else base


def _tol_for(pb: Problem, q: str, want: dict, base: float) -> float:
    if q.startswith(("F_max", "Kd")):
        i = q[q.index("["):]
        scale = max(want[f"rms_u[{j}]"] for j in range(1, N_MESH + 1))
        return peak_force_tol(pb, want[f"F_max{i}"], base, scale)
    return base


TIGHT = {"rtol": 1e-10, "atol": 1e-14}       # the FMU's tolerances in periodic_tight


def case_periodic(pb: Problem, f: float, settle=200, record=100,
                  label: str = "periodic") -> list[Check]:
    """A steady periodic point, the FMU at its default tolerances (RMS to 1e-5, peaks by the
    peak_force rule) and at TIGHT ones (everything to the required 1e-5), one reference run;
    `label` names the checks' case ("periodic 550 Hz", "periodic_tight 550 Hz")."""
    run = ref.simulate(pb.params, pb.inputs, f, (settle + record) / f, record_from=settle / f)
    want = ref_stats(run.stats)
    sep = max(want[f"sep_frac[{i}]"] for i in range(1, N_MESH + 1))
    note = "in contact" if sep == 0.0 else f"separates (sep_frac up to {sep:.3g})"
    quantities = ([f"rms_u[{i}]" for i in range(1, N_U + 1)]
                  + [f"F_max[{i}]" for i in range(1, N_MESH + 1)]
                  + [f"Kd[{i}]" for i in range(1, N_MESH + 1)])
    checks = []
    (got,) = fmu_sweep(pb, [f], settle, record)
    base = pb.tol["periodic"].value
    for q in quantities:
        checks.append(check(f"{label} {f:g} Hz", q, rel(got[q], want[q]),
                             _tol_for(pb, q, want, base), "rel", note))
    (tight,) = fmu_sweep(pb, [f], settle, record, extra=TIGHT)
    note_tight = f"{note}; FMU at rtol {TIGHT['rtol']:g}, atol {TIGHT['atol']:g} m"
    for q in quantities:
        checks.append(check(f"{label}_tight {f:g} Hz", q, rel(tight[q], want[q]),
                             pb.tol["periodic_tight"].value, "rel", note_tight))
    return checks


def loss_of_periodicity(freqs: Sequence[float], periods: Sequence[int]) -> Optional[float]:
    """Where the sweep's starting period-1 branch loses stability: the first point, in sweep
    order, that is not period 1 after at least one that is (None if it never is lost).
    Chosen over a jump of the RMS curve, which inside a chaotic band is noise."""
    seen = False
    for f, p in zip(freqs, periods):
        if p == 1:
            seen = True
        elif seen:
            return float(f)
    return None


def case_sweep(pb: Problem, freqs, settle, record, label: str = "sweep"):
    """Both directions, FMU and reference in this process: see compare_sweep; `label` names
    the checks' case ("sweep forward")."""
    checks, info = [], {}
    for direction in ("forward", "backward"):
        fs = sorted(freqs, reverse=(direction == "backward"))
        rows = fmu_sweep(pb, fs, settle, record)
        pts = ref.sweep(pb.params, pb.inputs, fs, settle, record,
                        poincare=record)
        c, info[direction] = compare_sweep(pb, direction, fs, rows, pts, label=label)
        checks += c
    return checks, info


def compare_sweep(pb: Problem, direction: str, fs, rows, pts,
                  quantities=("rms_u[1]", "rms_u[2]", "Kd[1]", "Kd[2]"),
                  label: str = "sweep"):
    """One direction: point by point where both solvers find the same settled periodic
    motion on the Poincaré section (harness/analysis/poincare.py), with or without separation; the
    same classification of the points; the jump-up frequencies within a grid step."""
    checks = []
    tol = pb.tol["sweep"].value
    df = abs(fs[1] - fs[0]) if len(fs) > 1 else 1.0
    wants = [ref_stats(p.stats) for p in pts]
    ref_periods = [period(p.poincare) for p in pts]
    compared, worst = 0, {q: (0.0, None, tol) for q in quantities}
    # classification: strict while the sweeps share their history (up to the first point
    # where either has no period); after it they may sit on different coexisting attractors
    # (branch choice by a chaotic transient), so disagreements there are only counted
    disagree, later, shared = [], [], True
    for f, got, p in zip(fs, rows, ref_periods):
        if got["period"] != p:
            (disagree if shared else later).append(f)
        if got["period"] == 0 or p == 0:
            shared = False
    # Until the first point without a period the two sweeps share their history and must
    # follow the same branch. After a chaotic stretch each lands on an attractor its own
    # trajectory picks; where several periodic motions coexist they may pick different ones:
    # such points are compared only when they are the same orbit, and counted otherwise.
    shared_history, other_orbit = True, []
    unsettled = []
    for f, got, want, p, pt in zip(fs, rows, wants, ref_periods, pts):
        if not (p >= 1 and got["period"] == p):
            shared_history = False
            continue
        if max(pc.return_error(got["poincare"] / B_C, p),
               pc.return_error(pt.poincare / B_C, p)) > SETTLED:
            unsettled.append(f)
            continue
        if not shared_history and orbit_distance(got["poincare"], pt.poincare, p) > SAME_ORBIT:
            other_orbit.append(f)
            continue
        compared += 1
        for q in quantities:
            d, t = rel(got[q], want[q]), _tol_for(pb, q, want, tol)
            if d / t >= worst[q][0] / worst[q][2]:
                worst[q] = (d, f, t)
    for q in quantities:
        d, f, t = worst[q]
        checks.append(check(f"{label} {direction}", f"{q} worst point", d, t, "rel",
                             f"{compared}/{len(fs)} periodic points compared"
                             + (f"; worst at {f:g} Hz" if f is not None else "")
                             + (f"; {len(other_orbit)} after a chaotic stretch on different "
                                f"coexisting orbits ({_span(other_orbit)})"
                                if other_orbit else "")
                             + (f"; {len(unsettled)} periodic but not settled to {SETTLED:g} "
                                f"({_span(unsettled)})" if unsettled else "")))
    checks.append(check(f"{label} {direction}", "points classified differently",
                         len(disagree),
                         pb.tol["classification"].value, "points",
                         "period 1..8 or none on the Poincaré section, before the first "
                         "point without a period; at "
                         + (", ".join(f"{f:g}" for f in disagree[:8]) or "none")
                         + (" ..." if len(disagree) > 8 else "") + " Hz"
                         + (f"; after it {len(later)} points differ ({_span(later)}): "
                            "different coexisting attractors" if later else "")))
    jf, jr = loss_of_periodicity(fs, [r["period"] for r in rows]), \
        loss_of_periodicity(fs, ref_periods)
    if jf is None and jr is None:
        measured, note = 0.0, "the periodic branch holds in both"
    elif jf is None or jr is None:
        measured, note = math.inf, f"lost only in one: FMU {jf}, reference {jr}"
    else:
        measured, note = abs(jf - jr) / df, f"FMU {jf:g} Hz, reference {jr:g} Hz"
    checks.append(check(f"{label} {direction}", "jump frequency (periodic branch lost)",
                         measured, pb.tol["jump"].value, f"grid steps ({df:g} Hz)", note))
    info = {"freqs": list(fs), "fmu_rms_u1": [r["rms_u[1]"] for r in rows],
            "ref_rms_u1": [w["rms_u[1]"] for w in wants],
            "fmu_sep1": [r["sep_frac[1]"] for r in rows],
            "ref_sep1": [w["sep_frac[1]"] for w in wants],
            "fmu_period": [r["period"] for r in rows], "ref_period": ref_periods,
            "other_orbit": other_orbit, "unsettled": unsettled,
            "fmu_jump": jf, "ref_jump": jr}
    return checks, info


def _span(freqs) -> str:
    return f"{min(freqs):g}..{max(freqs):g} Hz" if freqs else "none"


def case_static(pb: Problem) -> list[Check]:
    """F_mesh at t = 0 with kappa[1] = 0 (the static state, nothing moves yet)."""
    with fmi.instance(pb.folder, pb.start({"kappa[1]": 0.0}), model_description_=pb.md,
                      echo=None) as inst:
        got = list(fmi.get_values(inst, F_NAMES).values())
    want = ref.static_mesh_forces(pb.params, **pb.inputs)
    tol = pb.tol["static_forces"].value
    return [check("static forces", f"F_mesh[{i + 1}]", rel(got[i], want[i]), tol, "rel",
                   f"FMU {got[i]:.4f} N, reference {want[i]:.4f} N") for i in range(N_MESH)]


def six_dof_modes(params: Mapping[str, float]) -> np.ndarray:
    """The 5 elastic frequencies [Hz] of the absolute 6-DOF model of docs/model.md §2 (mean
    stiffness) from the FMU's declared parameters (analysis/six_dof.py), independent of the
    reference's reduction."""
    model = six_dof(params)
    m, d, k = model.m, model.D, model.k
    s = 1.0 / np.sqrt(m)
    w2 = np.linalg.eigvalsh((s[:, None] * (d.T @ (k[:, None] * d))) * s[None, :])
    return np.sqrt(np.clip(np.sort(w2)[1:], 0.0, None)) / (2.0 * math.pi)


def case_modes(pb: Problem, duration: float = 0.5, fs: float = 40000.0,
               pulse: float = 1e-4) -> list[Check]:
    """Reference modes vs (a) a 6-DOF eigen-solve of the FMU's declared parameters and (b) the
    spectrum of the FMU's own free vibration (b = 0, kappa = 0, zeta = 0, no torque, excited
    by a short unbalanced torque pulse so every mode is struck)."""
    want = ref.modal_frequencies(pb.params)
    checks = []
    eig = six_dof_modes(pb.params)
    for j, (a, b) in enumerate(zip(eig, want), 1):
        checks.append(check("modes: 6-DOF eigen-solve", f"mode {j}", rel(a, b),
                             pb.tol["modes_eigen"].value, "rel",
                             f"{a:.4f} Hz vs reference {b:.4f} Hz"))
    # The pulse's torques are the inputs at initialization and the start is given (start_state
    # 2: at rest, undeflected), so no input changes between exitInitializationMode and the
    # first doStep and the FMU has no cause to warn of a start out of equilibrium. With b = 0
    # the undeflected teeth touch, and the given start puts them on the drive flank
    # (docs/model.md §4.1), as the zero-torque equilibrium start does.
    free = {"kappa[1]": 0.0, "zeta_mesh": 0.0, "zeta_twist": 0.0, "w_in_start": 0.0,
            "start_state": 2, **{f"start_mesh[{i}]": 0.0 for i in range(1, N_MESH + 1)},
            "tau_in": 100.0, "tau_load1": 30.0, "tau_load2": 0.0,
            **{f"b[{i}]": 0.0 for i in range(1, N_MESH + 1)}}
    h, n = 1.0 / fs, int(round(duration * fs))
    ys = np.empty((n, N_U))
    with fmi.instance(pb.folder, pb.start(free), model_description_=pb.md, echo=None) as inst:
        fmi.do_step(inst, pulse)
        fmi.set_values(inst, {"tau_in": 0.0, "tau_load1": 0.0})
        for k in range(n):
            inst.time = pulse + k * h
            fmi.do_step(inst, h)
            ys[k] = list(fmi.get_values(inst, U_NAMES).values())
    ys -= ys.mean(axis=0)
    ys /= np.maximum(np.abs(ys).max(axis=0), 1e-300)
    spec = np.abs(np.fft.rfft(ys * np.hanning(n)[:, None], axis=0)).sum(axis=1)
    freq = np.fft.rfftfreq(n, h)
    bin_ = freq[1] - freq[0]
    for j, f in enumerate(want, 1):
        c = int(round(f / bin_))
        lo, hi = max(c - 5, 1), min(c + 6, len(spec) - 1)
        k = lo + int(np.argmax(spec[lo:hi]))
        a, b, cc = np.log(spec[k - 1:k + 2])
        peak = freq[k] + 0.5 * (a - cc) / (a - 2 * b + cc) * bin_
        checks.append(check("modes: FMU free-vibration spectrum", f"mode {j}",
                             abs(peak - f) / bin_, pb.tol["modes_spectrum"].value,
                             f"bins ({bin_:g} Hz)", f"peak {peak:.3f} Hz vs {f:.3f} Hz"))
    return checks
