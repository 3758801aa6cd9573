"""`crossgear verify`: the FMU (through fmpy, harness/fmu.py) against the reference solver.

Every case runs the FMU and harness.reference on the same problem and compares one quantity
against a tolerance written down in TOLERANCES with its justification. The FMU is known only
through its modelDescription: the reference receives the FMU's declared parameter start values
(so any build of CrossGearTrain is checked against the same model), and `fmu_start_values`
are applied to the FMU alone (fault injection: a perturbed FMU parameter must fail).

Solver tolerances the justifications rest on:
  FMU        Dormand-Prince 5(4), default rtol 1e-8, atol 1e-12 m on the seven deltas and
             atol*omega_n ~ 1.05e-8 m/s on their rates (error norm on relative coordinates).
  reference  DOP853, rtol 1e-10, atol 1e-12 in normalised units (5e-17 m): its error is
             ~1e-15 m on these runs (checked against an independent 6-DOF solve at rtol 1e-12),
             so every difference below is the FMU's.
At the baseline the atol terms dominate the FMU's error control (rtol*|delta| = 5e-13 m <
atol = 1e-12 m): measured, the 20-period transient difference is 1.3e-11 m at rtol 1e-6, 1e-8
and 1e-10 alike, and falls to 1.7e-13 m at atol 1e-14 and 3e-15 m at atol 1e-16. The case
`transient_tight` runs the FMU at rtol 1e-10, atol 1e-16 to show that the FMU converges onto
the reference, not merely lands near it.

    report = run_verify(fmu_path, level="quick")
    print(format_table(report.checks)); write_reports(report, "out/verify")
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence

import numpy as np

from harness import fmu
from harness.jsondata import jsonable
from harness import poincare as pc
from harness import reference as ref
from harness import sweep as sw

N_U, N_MESH = 7, 4
U_NAMES = [f"u[{i}]" for i in range(1, N_U + 1)]
V_NAMES = [f"v[{i}]" for i in range(1, N_U + 1)]
F_NAMES = [f"F_mesh[{i}]" for i in range(1, N_MESH + 1)]
PROTOCOL = {"mesh_phase_source": 0}          # SPEC §6: mesh phase prescribed by f_mesh
# Every recorded mesh period is sampled on the Poincaré section (the sweeps of the studies
# sample the last 20): a point counts as periodic only if its whole statistics window is, so a
# window that still holds the decay of a chaotic transient (the first points after a chaotic
# stretch) is not compared point by point.
# Mesh periods of a chaotic point's statistics: over 8 FMU runs 1e-6 apart the mean of the
# 100-period Kd spreads by up to 4.4 % over 2000 periods and 2.2 % over 10000 (baseline 1650 Hz
# backward and 1750 Hz forward, k_twist 5e7 1770 Hz forward), against issue 4's 5 %
# (harness/verify_full.py, CHAOTIC_BLOCK, N_CHAOTIC_RUNS).
CHAOTIC_WINDOW = 10000
HALVES = ("a1", "a2", "b1", "b2", "c1", "c2")

# ---- tolerances, each with its justification --------------------------------------------------

@dataclass(frozen=True)
class Tolerance:
    value: float
    kind: str            # "abs" (in the quantity's unit) or "rel" (relative to the reference)
    why: str


def _fmu_scale(rtol: float, atol: float, delta: float) -> float:
    """The FMU's local error scale on a delta of size `delta` [m]: atol + rtol*|delta|."""
    return atol + rtol * abs(delta)


TOLERANCES: dict[str, Tolerance] = {
    # transient: tolerance = GROWTH * (atol + rtol*max|delta|) of the FMU's run
    "transient": Tolerance(
        100.0, "abs",
        "100 x the FMU's local error scale atol + rtol*max|delta| (1.5e-12 m at rtol 1e-8, "
        "atol 1e-12 m): an error-per-step controller's global error over the ~10^3 steps of "
        "20 mesh periods is 10-100x its local tolerance (measured 13x at 550 Hz, 28x at "
        "1650 Hz where contact is lost and regained); the reference adds ~1e-15 m. Times the "
        "dynamics' own amplification of a state error up to each time, measured by a second "
        "reference run from a perturbed start: ~1 at the baseline, but an impacting, chaotic "
        "transient (kappa 0.3 at 1650 Hz: x1e6 in 12 ms) amplifies every local error alike"),
    "transient_tight": Tolerance(
        100.0, "abs",
        "the same 100 x (atol + rtol*max|delta|) rule at the FMU's rtol 1e-10, atol 1e-16 "
        "(5e-13 m): the difference must shrink with the FMU's tolerances"),
    "periodic": Tolerance(
        1e-5, "rel",
        "issue 4: 1e-5 relative. After 200 settle periods the start transient has decayed "
        "(zeta 0.02: time constant 1/(zeta*omega_1) = 11 ms, 200 periods >= 0.2 s), both solve "
        "the same periodic orbit; the FMU's error ~1e-11 m is 2e-7 of rms_u (~5e-5 m) and "
        "k*1e-11 m = 5e-3 N is 2e-5 of F_max only at the impact peaks, where F_max is located "
        "on 4th-order dense output; measured <= 2e-6 at 550 and 1000 Hz"),
    "periodic_tight": Tolerance(
        1e-5, "rel",
        "issue 4's 1e-5 on every statistic, peaks included, with the FMU at rtol 1e-10, atol "
        "1e-14 m: its position error ~1e-13 m moves a peak force by k*1e-13 m ~ 1e-4 N, 3e-7 "
        "of F_max (measured 5e-7 at 1000 Hz)"),
    "peak_force": Tolerance(
        100.0, "rel",
        "F_max and Kd: max(1e-5, k_max * 100 (atol + rtol*max|delta|) / F_max), k_max = "
        "k_mean (1 + sum kappa): a peak force moves by k times the FMU's position error, the "
        "same 100 x local error scale as `transient`. At the default atol 1e-12 m this is "
        "~3e-4 (measured 2.1e-5 at 1000 Hz); it falls below 1e-5 only when the FMU runs "
        "tighter (measured 5e-7 at atol 1e-14, 6e-9 at rtol 1e-10/atol 1e-16), so the issue's "
        "1e-5 is held for rms_u only"),
    "sweep": Tolerance(
        1e-5, "rel",
        "as `periodic`: continuation is deterministic and both follow the same trajectory "
        "from point to point in the periodic region"),
    "classification": Tolerance(
        2.0, "abs",
        "points, counted while both sweeps share their history (up to the first point without "
        "a period): next to the loss of stability a transient decays arbitrarily slowly, so the "
        "point on either side of it may be settled in one solver and not yet in the other after "
        "the same 200 + 100 periods; everywhere else both must find the same period. After it "
        "the solvers may sit on different coexisting attractors: counted, not checked"),
    "jump": Tolerance(
        1.0, "abs",
        "issue 4: the jump-up frequency within one grid step (the unit is the grid step)"),
    "chaotic_rms": Tolerance(
        0.02, "rel",
        "issue 4: on a separating (chaotic) branch trajectories diverge after a few periods, "
        "only statistics over a long window compare: RMS within 2%. A window statistic of a "
        "chaotic motion is itself a random variable of the trajectory, so, as for the exit "
        "frequency, the FMU runs 8 times 1e-6 apart and the reference's value must lie within "
        "the FMU's range extended by the tolerance (the FMU's measured spread is printed in "
        "each note). Two comparisons: the "
        "reference started from the FMU's own state (its deltas and rates at the end of the "
        "FMU's sweep point; the mesh phase is 0 there after whole periods) against the FMU "
        "over the same window, always checked; and each solver continuing its own sweep, "
        "which may sit on a different coexisting attractor after a chaotic stretch: a failure "
        "there is reported as COEXIST when the first comparison holds (the FMU's motion is "
        "then a motion of the reference's equations), and fails otherwise"),
    "exit": Tolerance(
        1.0, "abs",
        "issue 4: where a sweep falls off a chaotic branch the exit frequency depends on the "
        "trajectory and on round-off, so it is a spread: the reference's exits (its sweep's own "
        "and a perturbed run) must lie within the FMU's exits over 6 runs with tiny "
        "perturbations, one grid step either side (the unit is the grid step). The reference "
        "is also continued from the FMU's own state where the FMU's runs start: its exit must "
        "lie within the FMU's spread, always checked. If only the reference's own exits lie "
        "outside, its sweep reached another coexisting attractor: COEXIST (see chaotic_rms)"),
    "chaotic_mode": Tolerance(0.02, "abs", "issue 4: power-flow mode shares within 0.02"),
    "chaotic_kd": Tolerance(
        0.05, "rel",
        "issue 4: Kd within 5% (outside the FMU's spread, see chaotic_rms), twice: the "
        "window's own maximum, an extreme value that does not settle (it spreads by up to "
        "15 % between FMU runs 1e-6 apart, even over 10000 periods), and the mean of the "
        "100-period values, which spreads by 0.4-2.5 % at most points, so that check is the "
        "sensitive one"),
    "static_forces": Tolerance(
        1e-9, "rel",
        "the FMU's t = 0 state is its static equilibrium (a linear solve, ~1e-15 relative); "
        "with kappa[1] = 0 its F_mesh outputs are k*(delta - b) there; 1e-9 leaves room for "
        "the subtraction delta - b (b = 5e-5 m vs a 3.7e-7 m deflection: 1e-13 relative)"),
    "modes_eigen": Tolerance(
        1e-9, "rel",
        "two direct eigen-solves of well-conditioned 5x5 / 6x6 problems agree to rounding"),
    "modes_spectrum": Tolerance(
        0.1, "abs",
        "spectral peak of a free vibration sampled over T seconds, Hann window, parabola on "
        "the log spectrum: the bias stays below 0.1 bin (1/T Hz) for peaks >= 130 Hz apart; "
        "the unit is the bin"),
}


# ---- results ------------------------------------------------------------------------------------

@dataclass
class Check:
    case: str
    quantity: str
    measured: float          # |FMU - reference| (abs) or |FMU - reference| / |reference| (rel)
    tolerance: float         # in the same unit as measured
    unit: str
    passed: bool             # False only for a failure: a COEXIST check does not fail
    note: str = ""
    coexisting: bool = False  # outside its tolerance because the two solvers' own runs sit
                              # on coexisting attractors, shown by a shadow check (see
                              # verify_full): reported, not failed

    @property
    def verdict(self) -> str:
        if self.coexisting:
            return "COEXIST"
        return "PASS" if self.passed else "FAIL"


@dataclass
class Report:
    level: str
    fmu: str
    checks: list = field(default_factory=list)
    cases: dict = field(default_factory=dict)     # case -> {"why": ..., "seconds": ..., extra}
    seconds: float = 0.0

    @property
    def passed(self) -> bool:
        return bool(self.checks) and all(c.passed for c in self.checks)


def _check(case, quantity, measured, tolerance, unit, note="") -> Check:
    measured = float(measured)
    ok = bool(math.isfinite(measured) and measured <= tolerance)
    return Check(case, quantity, measured, float(tolerance), unit, ok, note)


def coexisting(check: Check, why: str) -> Check:
    """A failed check explained by coexisting attractors (verdict COEXIST, not a failure)."""
    if check.passed:
        return check
    return Check(check.case, check.quantity, check.measured, check.tolerance, check.unit,
                 True, f"{check.note}; {why}" if check.note else why, coexisting=True)


def _rel(a, b) -> float:
    a, b = float(a), float(b)
    if b == 0.0:
        return abs(a)
    return abs(a - b) / abs(b)


# ---- the problem as the FMU declares it ---------------------------------------------------------

@dataclass
class Problem:
    folder: Path                      # extracted FMU
    md: Any
    params: dict                      # reference parameters: the FMU's declared start values
                                      # with `model_values` applied
    inputs: dict                      # reference inputs (torques)
    model_values: dict                # protocol and case values, applied to FMU and reference
    fmu_values: dict                  # start values applied to the FMU only
    rtol: float                       # the FMU's tolerances for this run (after overrides)
    atol: float
    tol: dict                         # case -> Tolerance
    say: Callable[[str], None] = lambda text: None     # progress inside a long case
    bars: bool = False                                 # progress bars in long sweeps

    def start(self, extra: Optional[Mapping[str, Any]] = None) -> dict:
        return {**PROTOCOL, **self.model_values, **self.fmu_values, **(extra or {})}


def declared_problem(md) -> tuple[dict, dict, float, float]:
    """(params, inputs, rtol, atol) from the start values in the model description."""
    starts = {v.name: v.start for v in md.modelVariables if v.start is not None}
    params = {}
    for name in ref.BASELINE:
        if name not in starts:
            raise fmu.FMUError(f"the FMU declares no parameter {name!r}")
        params[name] = float(starts[name])
    inputs = {name: float(starts[name]) for name in ref.BASELINE_INPUTS}
    return params, inputs, float(starts["rtol"]), float(starts["atol"])


# ---- FMU runs -------------------------------------------------------------------------------

def fmu_trajectory(pb: Problem, f: float, t: np.ndarray, extra=None) -> np.ndarray:
    """u[1..7] at the times t (t[0] = 0, uniform steps), f_mesh = f, from the static start."""
    h = float(t[1] - t[0])
    out = np.empty((len(t), N_U))
    with fmu.instance(pb.folder, pb.start({"f_mesh": f, **(extra or {})}),
                      model_description_=pb.md, echo=None) as inst:
        out[0] = list(fmu.get_values(inst, U_NAMES).values())
        for k in range(1, len(t)):
            inst.time = (k - 1) * h
            fmu.do_step(inst, h)
            out[k] = list(fmu.get_values(inst, U_NAMES).values())
    return out


STAT_NAMES = ([f"rms_u[{i}]" for i in range(1, N_U + 1)]
              + [f"F_max[{i}]" for i in range(1, N_MESH + 1)]
              + [f"Kd[{i}]" for i in range(1, N_MESH + 1)]
              + [f"sep_frac[{i}]" for i in range(1, N_MESH + 1)]
              + [f"mode_frac[{m}]" for m in range(6)])


def _fmu_point(inst, f, settle, record) -> dict:
    """The window statistics, the Poincaré period (key "period") and samples ("poincare",
    K x 7 deltas in m) of one sweep point."""
    fmu.set_values(inst, {"f_mesh": f, "stats_reset": False})
    if settle:
        fmu.do_step(inst, settle / f)
    samples = sw.record_window(inst, f, record, record)
    return {**fmu.get_values(inst, STAT_NAMES), "period": _period(samples),
            "poincare": np.asarray(samples)}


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
    a, b = np.asarray(a) / sw.B_C, np.asarray(b) / sw.B_C
    n = min(len(a), len(b)) - p
    if n < 1:
        return math.inf
    return min(float(np.abs(a[k:k + n] - b[:n]).max()) for k in range(max(p, 1)))


def _period(samples) -> int:
    """Poincaré period of samples of u[1..7] in m (0: not a settled periodic motion)."""
    return pc.period(np.asarray(samples) / sw.B_C) if len(samples) else 0


def fmu_sweep(pb: Problem, freqs, settle, record, extra=None) -> list[dict]:
    """Statistics per point, continuing in one instance (SPEC §6)."""
    rows = []
    with fmu.instance(pb.folder, pb.start({"f_mesh": freqs[0], **(extra or {})}),
                      model_description_=pb.md, echo=None) as inst:
        for f in freqs:
            rows.append(_fmu_point(inst, f, settle, record))
    return rows


def _ref_stats(stats) -> dict:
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
    t = np.arange(periods * per_period + 1) / (per_period * f)
    extra = {"rtol": 1e-10, "atol": 1e-16} if tight else None
    rtol, atol = (1e-10, 1e-16) if tight else (pb.rtol, pb.atol)
    got = fmu_trajectory(pb, f, t, extra)
    run = ref.simulate(pb.params, pb.inputs, f, float(t[-1]), t_eval=t)
    growth = amplification(pb, f, t, run)
    diff = np.abs(got - run.delta)
    tol = pb.tol[name].value * _fmu_scale(rtol, atol, np.abs(run.delta).max()) * growth
    amp = np.abs(run.delta - run.delta[0]).max()
    checks = []
    for i in range(N_U):
        k = int(np.argmax(diff[:, i] / tol))
        checks.append(_check(f"{name} {f:g} Hz", f"u[{i + 1}] |diff| at worst ratio",
                             diff[k, i], tol[k], "m",
                             f"at t = {t[k] * 1e3:.3f} ms, amplification there {growth[k]:.3g}"
                             f" (largest {growth.max():.3g}); dynamic amplitude {amp:.3g} m"))
    return checks


def peak_force_tol(pb: Problem, f_ref: float, base: float, delta_scale: float) -> float:
    """Relative tolerance on a peak force f_ref [N]: see TOLERANCES['peak_force']."""
    k_max = max(pb.params[f"k_mean[{i}]"] for i in range(1, N_MESH + 1)) * (
        1.0 + sum(abs(pb.params[f"kappa[{j}]"]) for j in range(1, 6)))
    error = pb.tol["peak_force"].value * _fmu_scale(pb.rtol, pb.atol, delta_scale)
    return max(base, k_max * error / abs(f_ref)) if f_ref else base


def _tol_for(pb: Problem, q: str, want: dict, base: float) -> float:
    if q.startswith(("F_max", "Kd")):
        i = q[q.index("["):]
        scale = max(want[f"rms_u[{j}]"] for j in range(1, N_MESH + 1))
        return peak_force_tol(pb, want[f"F_max{i}"], base, scale)
    return base


TIGHT = {"rtol": 1e-10, "atol": 1e-14}       # the FMU's tolerances in periodic_tight


def case_periodic(pb: Problem, f: float, settle=200, record=100) -> list[Check]:
    """A steady periodic point, the FMU at its default tolerances (RMS to 1e-5, peaks by the
    peak_force rule) and at TIGHT ones (everything to 1e-5, issue 4), one reference run."""
    run = ref.simulate(pb.params, pb.inputs, f, (settle + record) / f, record_from=settle / f)
    want = _ref_stats(run.stats)
    sep = max(want[f"sep_frac[{i}]"] for i in range(1, N_MESH + 1))
    note = "in contact" if sep == 0.0 else f"separates (sep_frac up to {sep:.3g})"
    quantities = ([f"rms_u[{i}]" for i in range(1, N_U + 1)]
                  + [f"F_max[{i}]" for i in range(1, N_MESH + 1)]
                  + [f"Kd[{i}]" for i in range(1, N_MESH + 1)])
    checks = []
    (got,) = fmu_sweep(pb, [f], settle, record)
    base = pb.tol["periodic"].value
    for q in quantities:
        checks.append(_check(f"periodic {f:g} Hz", q, _rel(got[q], want[q]),
                             _tol_for(pb, q, want, base), "rel", note))
    (tight,) = fmu_sweep(pb, [f], settle, record, extra=TIGHT)
    note_tight = f"{note}; FMU at rtol {TIGHT['rtol']:g}, atol {TIGHT['atol']:g} m"
    for q in quantities:
        checks.append(_check(f"periodic_tight {f:g} Hz", q, _rel(tight[q], want[q]),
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


def case_sweep(pb: Problem, freqs, settle, record):
    """Both directions, FMU and reference in this process: see compare_sweep."""
    checks, info = [], {}
    for direction in ("forward", "backward"):
        fs = sorted(freqs, reverse=(direction == "backward"))
        rows = fmu_sweep(pb, fs, settle, record)
        pts = ref.sweep(pb.params, pb.inputs, fs, settle, record,
                        poincare=record)
        c, info[direction] = compare_sweep(pb, direction, fs, rows, pts)
        checks += c
    return checks, info


def compare_sweep(pb: Problem, direction: str, fs, rows, pts,
                  quantities=("rms_u[1]", "rms_u[2]", "Kd[1]", "Kd[2]")):
    """One direction: point by point where both solvers find the same settled periodic
    motion on the Poincaré section (harness/poincare.py), with or without separation; the
    same classification of the points; the jump-up frequencies within a grid step."""
    checks = []
    tol = pb.tol["sweep"].value
    df = abs(fs[1] - fs[0]) if len(fs) > 1 else 1.0
    wants = [_ref_stats(p.stats) for p in pts]
    ref_periods = [_period(p.poincare) for p in pts]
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
        if max(pc.return_error(got["poincare"] / sw.B_C, p),
               pc.return_error(pt.poincare / sw.B_C, p)) > SETTLED:
            unsettled.append(f)
            continue
        if not shared_history and orbit_distance(got["poincare"], pt.poincare, p) > SAME_ORBIT:
            other_orbit.append(f)
            continue
        compared += 1
        for q in quantities:
            d, t = _rel(got[q], want[q]), _tol_for(pb, q, want, tol)
            if d / t >= worst[q][0] / worst[q][2]:
                worst[q] = (d, f, t)
    for q in quantities:
        d, f, t = worst[q]
        checks.append(_check(f"sweep {direction}", f"{q} worst point", d, t, "rel",
                             f"{compared}/{len(fs)} periodic points compared"
                             + (f"; worst at {f:g} Hz" if f is not None else "")
                             + (f"; {len(other_orbit)} after a chaotic stretch on different "
                                f"coexisting orbits ({_span(other_orbit)})"
                                if other_orbit else "")
                             + (f"; {len(unsettled)} periodic but not settled to {SETTLED:g} "
                                f"({_span(unsettled)})" if unsettled else "")))
    checks.append(_check(f"sweep {direction}", "points classified differently",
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
    checks.append(_check(f"sweep {direction}", "jump frequency (periodic branch lost)",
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
    with fmu.instance(pb.folder, pb.start({"kappa[1]": 0.0}), model_description_=pb.md,
                      echo=None) as inst:
        got = list(fmu.get_values(inst, F_NAMES).values())
    want = ref.static_mesh_forces(pb.params, **pb.inputs)
    tol = pb.tol["static_forces"].value
    return [_check("static forces", f"F_mesh[{i + 1}]", _rel(got[i], want[i]), tol, "rel",
                   f"FMU {got[i]:.4f} N, reference {want[i]:.4f} N") for i in range(N_MESH)]


def six_dof_modes(params: Mapping[str, float]) -> np.ndarray:
    """The 5 elastic frequencies [Hz] of the absolute 6-DOF model of SPEC §2 (mean stiffness),
    built here from the FMU's declared parameters, independent of the reference's reduction."""
    radius = [params[f"r_{h[0]}"] for h in HALVES]
    m = np.array([params[f"J_{h}"] / r ** 2 for h, r in zip(HALVES, radius)])
    c = math.cos(params["beta"])
    d = np.zeros((7, 6))
    for row, (x, y) in enumerate([(0, 2), (1, 3), (2, 4), (3, 5)]):
        d[row, x] = d[row, y] = c
    for row, (x, y) in enumerate([(0, 1), (2, 3), (4, 5)], start=4):
        d[row, x], d[row, y] = 1.0, -1.0
    k = np.array([params[f"k_mean[{i}]"] for i in range(1, 5)]
                 + [params[f"k_twist[{j}]"] for j in range(1, 4)])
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
        checks.append(_check("modes: 6-DOF eigen-solve", f"mode {j}", _rel(a, b),
                             pb.tol["modes_eigen"].value, "rel",
                             f"{a:.4f} Hz vs reference {b:.4f} Hz"))
    free = {"kappa[1]": 0.0, "zeta_mesh": 0.0, "zeta_twist": 0.0, "w_in_start": 0.0,
            "tau_in": 0.0, "tau_load1": 0.0, "tau_load2": 0.0,
            **{f"b[{i}]": 0.0 for i in range(1, N_MESH + 1)}}
    h, n = 1.0 / fs, int(round(duration * fs))
    ys = np.empty((n, N_U))
    with fmu.instance(pb.folder, pb.start(free), model_description_=pb.md, echo=None) as inst:
        fmu.set_values(inst, {"tau_in": 100.0, "tau_load1": 30.0})
        fmu.do_step(inst, pulse)
        fmu.set_values(inst, {"tau_in": 0.0, "tau_load1": 0.0})
        for k in range(n):
            inst.time = pulse + k * h
            fmu.do_step(inst, h)
            ys[k] = list(fmu.get_values(inst, U_NAMES).values())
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
        checks.append(_check("modes: FMU free-vibration spectrum", f"mode {j}",
                             abs(peak - f) / bin_, pb.tol["modes_spectrum"].value,
                             f"bins ({bin_:g} Hz)", f"peak {peak:.3f} Hz vs {f:.3f} Hz"))
    return checks


# ---- levels -------------------------------------------------------------------------------------

def plan(level: str) -> list[tuple[str, Callable[[Problem], Any]]]:
    """The (name, function) cases of a level."""
    quick = [
        ("static forces", case_static),
        ("modes", case_modes),
        ("transient 550 Hz", lambda pb: case_transient(pb, 550.0)),
        ("transient 1650 Hz", lambda pb: case_transient(pb, 1650.0)),
        ("transient_tight 550 Hz", lambda pb: case_transient(pb, 550.0, tight=True)),
        ("transient_tight 1650 Hz", lambda pb: case_transient(pb, 1650.0, tight=True)),
        ("periodic 550 Hz", lambda pb: case_periodic(pb, 550.0)),
        ("periodic 1000 Hz", lambda pb: case_periodic(pb, 1000.0)),
        ("sweep 600-1200 Hz", lambda pb: case_sweep(pb, [600.0, 800.0, 1000.0, 1200.0],
                                                    50, 30)),
    ]
    if level == "quick":
        return quick
    if level != "full":
        raise ValueError(f"level {level!r}: expected quick or full")
    from harness import verify_full as vf
    return quick[:6] + [
        ("periodic 300 Hz", lambda pb: case_periodic(pb, 300.0)),
        ("periodic 550 Hz", lambda pb: case_periodic(pb, 550.0)),
        ("periodic 1000 Hz", lambda pb: case_periodic(pb, 1000.0)),
        ("sweep default, chaotic points, exit spread",
         lambda pb: vf.case_full_sweep(pb, sw.frequencies(), sw.SETTLE, sw.RECORD, 1650.0,
                                       CHAOTIC_WINDOW, workers=2, say=pb.say,
                                       bars=pb.bars)),
    ]


def run_verify(fmu_path: str | Path, level: str = "quick",
               fmu_start_values: Optional[Mapping[str, Any]] = None,
               tolerances: Optional[Mapping[str, float]] = None,
               progress: Optional[Callable[[str, Optional[float], Optional[list]], None]]
               = None,
               model_values: Optional[Mapping[str, Any]] = None, bars: bool = False
               ) -> Report:
    """Run the cases of `level` ('quick' or 'full'); `fmu_start_values` go to the FMU only,
    `tolerances` override TOLERANCES values by case key (e.g. {'static_forces': 1e-20}),
    `model_values` (parameters by FMU name: the study protocol's imperfection, a study case)
    go to the FMU and the reference alike. progress(case, seconds, checks) after each case;
    progress(message, None, None) for progress inside a long case."""
    tol = dict(TOLERANCES)
    for key, value in (tolerances or {}).items():
        if key not in tol:
            raise ValueError(f"unknown tolerance {key!r}; known: {', '.join(sorted(tol))}")
        tol[key] = Tolerance(float(value), tol[key].kind, tol[key].why + " (OVERRIDDEN)")
    cases = plan(level)
    started = time.perf_counter()
    report = Report(level, str(fmu_path))
    with fmu.extracted(fmu_path) as folder:
        pb = make_problem(folder, fmu.model_description(folder), model_values,
                          fmu_start_values, tol,
                          say=(lambda text: progress(text, None, None)) if progress else
                          (lambda text: None), bars=bars)
        for name, func in cases:
            t0 = time.perf_counter()
            out = func(pb)
            checks, extra = out if isinstance(out, tuple) else (out, None)
            seconds = time.perf_counter() - t0
            report.checks += checks
            report.cases[name] = {"seconds": seconds, **({"data": extra} if extra else {})}
            if progress is not None:
                progress(name, seconds, checks)
    report.seconds = time.perf_counter() - started
    report.cases["_tolerances"] = {k: asdict(v) for k, v in tol.items()}
    report.cases["_model_values"] = {k: jsonable(v, str) for k, v in pb.model_values.items()}
    return report


def make_problem(folder: Path, md, model_values: Optional[Mapping[str, Any]] = None,
                 fmu_start_values: Optional[Mapping[str, Any]] = None,
                 tol: Optional[Mapping[str, Tolerance]] = None,
                 say: Callable[[str], None] = lambda text: None, bars: bool = False
                 ) -> Problem:
    """The Problem of an extracted FMU: its declared start values, `model_values` applied to
    both solvers, `fmu_start_values` to the FMU alone (each checked against its declaration)."""
    params, inputs, rtol, atol = declared_problem(md)
    variables = fmu.variables_by_name(md)
    both = _checked(variables, model_values)
    values = _checked(variables, fmu_start_values)
    if float(both.get("mesh_phase_source", 0)) != 0:
        raise ValueError("model_values: mesh_phase_source must be 0 (the reference "
                         "prescribes the mesh phase, SPEC §8)")
    params.update({k: float(v) for k, v in both.items() if k in ref.BASELINE})
    inputs.update({k: float(v) for k, v in both.items() if k in ref.BASELINE_INPUTS})
    rtol = float(values.get("rtol", both.get("rtol", rtol)))
    atol = float(values.get("atol", both.get("atol", atol)))
    return Problem(folder, md, params, inputs, both, values, rtol, atol,
                   dict(tol or TOLERANCES), say=say, bars=bars)


def _checked(variables, values: Optional[Mapping[str, Any]]) -> dict:
    """`values` by FMU name, each checked against its declared type and range."""
    return {name: fmu.check_value(fmu.lookup(variables, name), value)
            for name, value in (values or {}).items()}


# ---- output -------------------------------------------------------------------------------------

HEADER = ("case", "quantity", "difference", "tolerance", "unit", "verdict")


def _rows(checks) -> list[tuple[str, ...]]:
    return [(c.case, c.quantity, f"{c.measured:.3g}", f"{c.tolerance:.3g}", c.unit, c.verdict)
            for c in checks]


def format_table(checks) -> str:
    rows = [HEADER] + _rows(checks)
    widths = [max(len(r[i]) for r in rows) for i in range(len(HEADER))]
    lines = ["  ".join(v.ljust(w) for v, w in zip(r, widths)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def summary(report: Report) -> str:
    failed = [c for c in report.checks if not c.passed]
    coexist = sum(c.coexisting for c in report.checks)
    return (f"verify {report.level}: {len(report.checks) - len(failed)}/{len(report.checks)} "
            f"checks pass, {len(failed)} fail"
            + (f" ({coexist} of the passing are COEXIST: own runs on coexisting attractors, "
               "the shadow checks hold)" if coexist else "")
            + f", {report.seconds:.1f} s")


def to_json(report: Report) -> dict:
    return {"level": report.level, "fmu": report.fmu, "passed": report.passed,
            "seconds": report.seconds,
            "checks": [{**asdict(c), "verdict": c.verdict} for c in report.checks],
            "cases": report.cases}


def to_markdown(report: Report) -> str:
    out = [f"# crossgear verify --{report.level}", "", f"FMU: `{report.fmu}`  ", summary(report),
           "", "| " + " | ".join(HEADER) + " | note |",
           "|" + "---|" * (len(HEADER) + 1)]
    for c, row in zip(report.checks, _rows(report.checks)):
        out.append("| " + " | ".join(row) + f" | {c.note} |")
    out += ["", "## Tolerances", ""]
    for key, t in report.cases["_tolerances"].items():
        out.append(f"- **{key}** ({t['value']:g}, {t['kind']}): {t['why']}")
    out += ["", "Chaotic points are compared by statistics over a long window, "
            "not point by point: trajectories on a separating branch diverge after a few "
            "periods whatever the solver tolerance. A shadow check starts the reference from "
            "the FMU's own state there; a COEXIST verdict marks an own-run difference that the "
            "shadow check explains (see chaotic_rms).", ""]
    return "\n".join(out)


def write_reports(report: Report, out_dir: str | Path) -> tuple[Path, Path]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    j, m = out / "verify.json", out / "verify.md"
    j.write_text(json.dumps(jsonable(to_json(report), str), indent=2) + "\n")
    m.write_text(to_markdown(report))
    return j, m
