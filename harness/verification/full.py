"""The whole-sweep cases of `crossgear verify --full` (verification/cases.py holds the rest).

The default sweep (docs/model.md §6, 281 points each way) runs its two directions in two worker
processes, each running the FMU and the reference on the same points; every point's FMU
state (serialized, FMI) and reference state are kept, so the cases that start inside the
backward sweep continue from it instead of sweeping down again:

* the sweep itself: curves point by point where both find the same periodic motion, the
  jump-up frequencies (cases.compare_sweep's rules, on the rows computed here);
* the chaotic points: 1650 Hz on the backward branch, and on the forward branch the middle of
  its first chaotic stretch at or above 1650 Hz (see forward_chaotic_point). Statistics over
  a long window, as a spread: the FMU runs 8 times from its sweep state, 1e-6 apart, and the
  reference's value must lie within the FMU's range extended by the required tolerance. Twice:
  the reference started from the FMU's own state there (a shadow run: FMI gives the deltas
  and rates as outputs) against the FMU, always checked; and each solver continuing its own
  sweep. After a chaotic stretch the two sweeps may reach different coexisting attractors
  (k_twist = 5e7: sep_frac 0.66 in the FMU, 0.30 in the reference); where the shadow run
  reproduces the FMU, the FMU's motion is a motion of the reference's equations and a
  difference between the own runs is reported as COEXIST, not as a failure. FMI 2.0 cannot
  set an FMU's state vector, so the converse (the FMU from the reference's state) is not run;
* the exit frequency of the backward branch (where it falls off the separated branch back
  into contact), compared as a spread: from a state on the separated branch a little above
  the exit, the FMU continues N_FMU_RUNS times with tiny, different perturbations and the
  reference N_REF_RUNS times; the reference's exits must lie within the FMU's spread, one grid
  step either side (the exit depends on the trajectory and on round-off, so one
  number would compare noise). The reference also continues from the FMU's state where the
  FMU's runs start (shadow, always checked), and the own-run comparison becomes COEXIST when
  only it fails.
"""
from __future__ import annotations

import dataclasses
import math
from concurrent.futures import Future, as_completed
from contextlib import contextmanager
from typing import Callable, Mapping, Optional, Sequence

import numpy as np

from harness import engine, fmi
from harness.cluster import dask_client, ship_fmu, worker_fmu
from harness import reference as ref
from harness.parallel import process_pool
from harness.progress import bar_reporter
from harness.protocol import DIRECTIONS, N_MESH, N_U
from harness.verification import fmu_runs
from harness.verification.cases import compare_sweep, ref_stats
from harness.verification.fmu_runs import period, restored
from harness.verification.problem import Problem, problem, problem_spec
from harness.verification.tolerances import check, coexisting

N_FMU_RUNS = 6          # exit-frequency runs of the FMU: the sweep's own and 5 perturbed
N_REF_RUNS = 2          # of the reference: the sweep's own and 1 perturbed (its runs are slow)
EXIT_LEAD = 20          # start the exit runs this many grid steps above the FMU's exit
# A chaotic point's statistics are taken in blocks of CHAOTIC_BLOCK periods (the length of
# a sweep point's record window, docs/model.md §6) over verify.CHAOTIC_WINDOW periods. Kd, a window
# maximum, is an extreme value that does not settle with the window: measured over 8 FMU runs
# 1e-6 apart (tau_load1 pulse), the window's Kd spreads by 2-6 % at the baseline (1650 Hz
# backward, 1750 Hz forward) and by 6-15 % at k_twist 5e7 (1770 Hz forward) even over 10000
# periods, so a 5 % comparison of it would compare sampling noise. The mean of the 100-period
# values spreads by at most 2.2 % over 10000 periods (0.4-2.2 % over the three points), so
# the required 5 % is checked on it; the window maximum is reported beside it.
CHAOTIC_BLOCK = 100
# Even so a chaotic statistic is a random variable of the trajectory: the FMU runs
# N_CHAOTIC_RUNS times from the same state with tiny perturbations (PULSE), and the
# reference's value must lie within the FMU's spread extended by the required tolerance, as for
# the exit frequency. Measured spreads of the 100-period Kd mean over 10000 periods: 0.4-2.5 %
# at most points, 7-9 % for the rarely impacting meshes 2 and 4 at k_twist 5e7 (1910 Hz).
N_CHAOTIC_RUNS = 8
# Perturbations far below any physical tolerance and far above round-off (1e-16 relative):
# FMU: tau_load1 raised by fmu_runs.PULSE (1e-6) x k for 1/20 mesh period, run k
NUDGE = 1e-9            # reference: delta_1 moved by NUDGE x k x b_c, run k (~5e-14 m)


# ---- one direction, FMU and reference, states kept ----------------------------------------

def sweep_direction(spec: Mapping, direction: str, freqs: Sequence[float],
                    settle: int, record: int, bar: Optional[int] = None) -> dict:
    """Rows, saved FMU states, FMU end states and reference points of one direction (worker
    job); bar = a terminal line for a progress bar (None: silent)."""
    pb = problem(spec)
    fs = sorted(freqs, reverse=(direction == "backward"))
    rows, states, ends = [], [], []
    with bar_reporter(bar is not None, f"{'FMU ' + direction:18s}", len(fs), bar or 0,
                      leave=False) as tick, \
            fmi.instance(pb.folder, pb.start({"f_mesh": fs[0]}), model_description_=pb.md,
                         echo=None) as inst:
        for r, point in fmu_runs.points(inst, fs, settle, record, keep_state=True,
                                        keep_end=True):
            rows.append(r)
            states.append(point.final)
            ends.append(reference_start(point.end))
            tick(f"{point.f_mesh:g} Hz")
    with bar_reporter(bar is not None, f"{'reference ' + direction:18s}", len(fs), bar or 0,
                      leave=False) as tick:
        points = ref.sweep(pb.params, pb.inputs, fs, settle, record, poincare=record,
                           progress=lambda i, n, point: tick(f"{point.f_mesh:g} Hz"))
    return {"direction": direction, "freqs": fs, "rows": rows, "fmu_states": states,
            "fmu_ends": ends, "points": points}


def reference_start(end: engine.EndState) -> ref.State:
    """The FMU's motion at the end of a sweep point as a reference start state, read from its
    outputs (FMI gives no state vector): the seven deltas and rates. The mesh phase is 0: a
    point ends after whole mesh periods and the protocol's phase is 2 pi times the integral
    of f_mesh (docs/model.md §6); phi0 is a parameter both solvers have."""
    return ref.State(end.time, 0.0, end.u, end.v, None)


def run_directions(pb: Problem, freqs, settle, record, workers: int = 2,
                   bars: bool = False) -> dict:
    """{direction: sweep_direction(...)} for both: on the Dask cluster at pb.scheduler, in
    `workers` processes, or (workers = 1) in this one. A direction kept by an interrupted
    run of the same arguments (pb.resume) is read back, not run again."""
    spec = problem_spec(pb)
    done = {d: pb.resume.get(f"sweep {d}") if pb.resume is not None else None
            for d in DIRECTIONS}
    todo = [d for d in DIRECTIONS if done[d] is None]
    if pb.scheduler is not None and todo:
        with dask_client(1, pb.scheduler) as client:
            shipped = ship_fmu(client, pb.fmu_file)
            jobs = {d: client.submit(_remote_direction, shipped, spec, d, list(freqs), settle,
                                     record, pure=False) for d in todo}
            for d in todo:
                done[d] = _keep(pb, d, jobs[d].result())
    elif workers <= 1 or len(todo) <= 1:
        for d in todo:
            done[d] = _keep(pb, d, sweep_direction(spec, d, freqs, settle, record,
                                                   0 if bars else None))
    else:
        with process_pool(2) as pool:
            jobs = {pool.submit(sweep_direction, spec, d, list(freqs), settle, record,
                                (k if bars else None)): d
                    for k, d in enumerate(todo)}
            for job in as_completed(jobs):          # each kept as soon as it is done
                done[jobs[job]] = _keep(pb, jobs[job], job.result())
    return done


def _keep(pb: Problem, direction: str, run: dict) -> dict:
    if pb.resume is not None:
        pb.resume.put(f"sweep {direction}", run)
    return run


def _remote_direction(data: bytes, spec: Mapping, direction: str, freqs, settle: int,
                      record: int) -> dict:
    """sweep_direction on a Dask worker, in the FMU shipped to it."""
    return sweep_direction({**spec, "folder": str(worker_fmu(data))}, direction, freqs, settle,
                           record)


# ---- the chaotic point, continued from the backward sweep ---------------------------------

def case_chaotic(pb: Problem, run: dict, f_point: float, window: int,
                 block: int = CHAOTIC_BLOCK, workers: int = 1, n_fmu: int = N_CHAOTIC_RUNS):
    """A chaotic point over `window` periods in blocks of `block`, continuing a sweep (`run`,
    one direction of run_directions). The FMU runs n_fmu times from its saved state (run k
    perturbed by a tau_load1 pulse PULSE x k): the spread of its statistics. The reference
    runs from the FMU's state (shadow: always checked) and from its own sweep's state (own:
    COEXIST where it fails and the shadow holds); each statistic of each must lie within the
    FMU's spread, extended by the required tolerance. workers >= 2: the two reference runs in
    two processes while the FMU runs."""
    if block < 1 or window < block or window % block:
        raise ValueError(f"window = {window} periods: must be a positive multiple of the "
                         f"block, {block} periods")
    k = _index(run["freqs"], f_point)
    starts = (run["fmu_ends"][k], run["points"][k].final)       # shadow, own
    with _reference_runs(pb, f_point, window, block, starts, workers) as results:
        fmu_runs = [_fmu_window(pb, f_point, run["fmu_states"][k], window, block, r)
                    for r in range(n_fmu)]
        shadow, own = (window_stats(blocks) for blocks in results())
    case = f"chaotic {f_point:g} Hz ({run['direction']})"
    where = f"{window} periods; FMU: {n_fmu} runs 1e-6 apart from its sweep state"
    shadow_checks = _chaotic_checks(pb, f"{case}, reference from the FMU's state", fmu_runs,
                                    shadow, where)
    own_checks = _chaotic_checks(pb, case, fmu_runs, own,
                                 where + "; reference from its own sweep state")
    if all(c.passed for c in shadow_checks):
        own_checks = [coexisting(c, COEXIST_WHY) for c in own_checks]
    return shadow_checks + own_checks, {"fmu": fmu_runs[0], "fmu_runs": fmu_runs,
                                        "reference": own, "reference_from_fmu_state": shadow}


def _fmu_window(pb: Problem, f: float, saved, window: int, block: int, k: int) -> dict:
    """The FMU's window statistics from a saved state; run k > 0 perturbed first."""
    with restored(pb, f, saved) as inst:
        if k:
            fmu_runs.pulse(pb, inst, f, k)
        return window_stats(fmu_runs.blocks(inst, f, window, block))


COEXIST_WHY = ("the reference's own sweep sits on another coexisting attractor: from the "
               "FMU's state it reproduces the FMU's motion")


@contextmanager
def _reference_runs(pb: Problem, f: float, window: int, block: int, starts, workers: int):
    """Gives results(): the _ref_blocks of each start state; with workers >= 2 they run in
    a process pool while the body runs (the FMU's part)."""
    if workers <= 1:
        yield lambda: [_ref_blocks(pb, f, window, block, s) for s in starts]
        return
    with process_pool(min(workers, len(starts))) as pool:
        jobs: list[Future] = [pool.submit(_ref_blocks_job, pb.params, pb.inputs, f, window,
                                          block, s) for s in starts]
        yield lambda: [job.result() for job in jobs]


def _ref_blocks(pb: Problem, f: float, window: int, block: int,
                state: ref.State) -> list[dict]:
    return _ref_blocks_job(pb.params, pb.inputs, f, window, block, state)


def _ref_blocks_job(params: Mapping, inputs: Mapping, f: float, window: int, block: int,
                    state: ref.State) -> list[dict]:
    """The reference's statistics of each `block` periods of `window`, chained runs."""
    out = []
    for _ in range(window // block):
        run = ref.simulate(params, inputs, f, state.t + block / f, state0=state)
        out.append(run.stats.as_fmu_names())
        state = run.final
    return out


def window_stats(blocks: Sequence[Mapping[str, float]]) -> dict:
    """Window statistics from equal blocks: rms_u exactly (RMS includes the mean, docs/model.md §6, so
    it is the root of the mean square), time shares as means, Kd[i] as the mean of the block
    values (see CHAOTIC_BLOCK) and Kd_window[i] = the window's own Kd, their maximum."""
    out = {}
    for i in range(1, N_U + 1):
        out[f"rms_u[{i}]"] = math.sqrt(np.mean([b[f"rms_u[{i}]"] ** 2 for b in blocks]))
    for name in [f"mode_frac[{m}]" for m in range(6)] + \
            [f"sep_frac[{i}]" for i in range(1, N_MESH + 1)]:
        out[name] = float(np.mean([b[name] for b in blocks]))
    for i in range(1, N_MESH + 1):
        out[f"Kd[{i}]"] = float(np.mean([b[f"Kd[{i}]"] for b in blocks]))
        out[f"Kd_window[{i}]"] = float(max(b[f"Kd[{i}]"] for b in blocks))
    return out


CHAOTIC_QUANTITIES = (
    [(f"rms_u[{i}]", "chaotic_rms") for i in range(1, N_U + 1)]
    + [(f"mode_frac[{m}]", "chaotic_mode") for m in range(6)]
    + [(f"Kd_window[{i}]", "chaotic_kd") for i in range(1, N_MESH + 1)]
    + [(f"Kd[{i}]", "chaotic_kd") for i in range(1, N_MESH + 1)])


def _chaotic_checks(pb: Problem, case: str, fmu_runs: Sequence[Mapping], want: Mapping,
                    where: str):
    """The statistics of a chaotic window (CHAOTIC_QUANTITIES: RMS, mode shares, Kd): the
    reference's value outside the FMU runs' range [lo, hi], in the tolerance's unit (0
    inside)."""
    checks = []
    for name, key in CHAOTIC_QUANTITIES:
        values = [r[name] for r in fmu_runs]
        lo, hi, x = min(values), max(values), want[name]
        outside = max(lo - x, x - hi, 0.0)
        tol = pb.tol[key]
        measured = outside / abs(x) if tol.kind == "rel" and x != 0.0 else outside
        checks.append(check(case, _chaotic_label(name), measured, tol.value,
                               f"{tol.kind}, outside the FMU's spread",
                               f"reference {x:.4g}, FMU {lo:.4g}..{hi:.4g}; {where}"))
    return checks


def _chaotic_label(name: str) -> str:
    if name.startswith("Kd_window"):
        return name.replace("Kd_window", "Kd") + " (window maximum)"
    if name.startswith("Kd"):
        return f"{name} (mean of {CHAOTIC_BLOCK}-period values)"
    return name


def forward_chaotic_point(forward: dict, f_from: float) -> Optional[float]:
    """The chaotic point of the forward branch: the middle grid point of the FMU's first
    stretch of points without a period at or above f_from (1650 Hz). The verification asks
    for a chaotic point on the forward branch too; at 1650 Hz the forward branch is still
    period 1 (the sweep case compares it, docs/model.md §3), and it jumps at 1750 Hz at the
    baseline. At the jump itself the motion has laminar phases lasting
    thousands of periods (b = 0.12 mm, 1750 Hz: sep_frac[1] over 10000 periods 0.50..0.58
    across 8 FMU runs 1e-6 apart, the 100-period Kd means spread by 16-21 %), so its
    statistics do not settle; in the middle of the stretch they do (<= 2.5 % at the baseline,
    b = 0.12 mm, kappa = 0.3, beta = 25 deg). Measured with benchmarks/chaotic_statistics.py.
    None if there is no such stretch."""
    pts = sorted(zip(forward["freqs"], forward["rows"]), key=lambda p: p[0])
    stretch = []
    for f, row in pts:
        if f < f_from - 1e-9:
            continue
        if row["period"] == 0:
            stretch.append(float(f))
        elif stretch:
            break
    return stretch[len(stretch) // 2] if stretch else None


def _index(freqs: Sequence[float], f: float) -> int:
    k = int(np.argmin(np.abs(np.asarray(freqs) - f)))
    if abs(freqs[k] - f) > 1e-9:
        raise ValueError(f"{f:g} Hz is not on the sweep grid")
    return k


# ---- the exit frequency of the backward branch, as a spread -------------------------------

def separated(stats: Mapping[str, float]) -> bool:
    return any(stats[f"sep_frac[{i}]"] > 0.0 for i in range(1, N_MESH + 1))


def exit_frequency(freqs: Sequence[float], flags: Sequence[bool]) -> Optional[float]:
    """Descending sweep: the first point in contact below the lowest separated point (where
    the sweep has fallen off the separated branch), or None if it never separates or never
    comes back into contact."""
    low = [k for k, flag in enumerate(flags) if flag]
    if not low or low[-1] + 1 >= len(freqs):
        return None
    return float(freqs[low[-1] + 1])


def _continue_ref(pb, fs, state, k, settle, record) -> Optional[float]:
    if k:
        delta = state.delta.copy()
        delta[0] += NUDGE * k * ref.B_C
        state = dataclasses.replace(state, delta=delta)
    for f in fs:
        point = ref.sweep(pb.params, pb.inputs, [f], settle, record, state0=state)[0]
        if not separated(ref_stats(point.stats)):
            return f
        state = point.final
    return None


def case_exit_spread(pb: Problem, backward: dict, settle: int, record: int,
                     say: Callable[[str], None] = lambda text: None):
    fs = backward["freqs"]
    df = abs(fs[1] - fs[0])
    fmu_flags = [separated(r) for r in backward["rows"]]
    ref_flags = [separated(ref_stats(p.stats)) for p in backward["points"]]
    fmu_exit, ref_exit = exit_frequency(fs, fmu_flags), exit_frequency(fs, ref_flags)
    case = "exit frequency (backward)"
    if fmu_exit is None or ref_exit is None:
        both = fmu_exit is None and ref_exit is None
        return [check(case, "exit within the FMU's spread", 0.0 if both else math.inf,
                         pb.tol["exit"].value, "grid steps",
                         "no fall-off the separated branch in either solver" if both else
                         f"only one falls off: FMU {fmu_exit}, reference {ref_exit}")], {}
    # Each solver's runs start from its own state at the last point without a period above
    # its exit: the fall-off is decided there, where the motion is still chaotic (a start on
    # a periodic separated branch further down would only follow that branch). Without such
    # a point, EXIT_LEAD grid steps above the exit.
    fmu_periods = [r["period"] for r in backward["rows"]]
    ref_periods = [period(p.poincare) for p in backward["points"]]
    k_fmu = _spread_start(fmu_periods, fmu_flags, _index(fs, fmu_exit))
    k_ref = _spread_start(ref_periods, ref_flags, _index(fs, ref_exit))
    fmu_exits = [fmu_exit]
    for k in range(1, N_FMU_RUNS):
        fmu_exits.append(fmu_runs.continued_exit(pb, fs[k_fmu + 1:],
                                                 backward["fmu_states"][k_fmu], k, settle,
                                                 record, separated))
        say(f"exit spread: FMU run {k}: {fmu_exits[-1]} Hz")
    ref_exits = [ref_exit]
    for k in range(1, N_REF_RUNS):
        ref_exits.append(_continue_ref(pb, fs[k_ref + 1:], backward["points"][k_ref].final, k,
                                       settle, record))
        say(f"exit spread: reference run {k}: {ref_exits[-1]} Hz")
    shadow_exit = _continue_ref(pb, fs[k_fmu + 1:], backward["fmu_ends"][k_fmu], 0,
                                settle, record)
    say(f"exit spread: reference from the FMU's state: {shadow_exit} Hz")
    unit = f"grid steps ({df:g} Hz)"
    fmu_note = f"FMU from {fs[k_fmu]:g} Hz down: exits {_hz(fmu_exits)}"
    shadow_check = check(case, "reference from the FMU's state: exit outside its spread",
                            _outside(fmu_exits, [shadow_exit], df), pb.tol["exit"].value,
                            unit, f"{fmu_note}; reference from the FMU's state at "
                            f"{fs[k_fmu]:g} Hz: exit {_hz([shadow_exit])}")
    own_check = check(case, "reference exit outside the FMU's spread",
                         _outside(fmu_exits, ref_exits, df), pb.tol["exit"].value, unit,
                         f"{fmu_note}; reference from {fs[k_ref]:g} Hz down: exits "
                         f"{_hz(ref_exits)}")
    if shadow_check.passed:
        own_check = coexisting(own_check, COEXIST_WHY)
    return ([shadow_check, own_check],
            {"fmu_start": fs[k_fmu], "ref_start": fs[k_ref], "fmu_exits": fmu_exits,
             "ref_exits": ref_exits, "ref_exit_from_fmu_state": shadow_exit})


def _outside(fmu_exits, ref_exits, df: float) -> float:
    """How far, in grid steps, the farthest reference exit lies outside the FMU's exits
    (inf: a run without an exit)."""
    known = [f for f in fmu_exits if f is not None]
    if not known:
        return math.inf
    lo, hi = min(known), max(known)
    return max((max(lo - f, f - hi, 0.0) / df if f is not None else math.inf)
               for f in ref_exits)


def _spread_start(periods, flags, k_exit: int) -> int:
    """Index where a solver's exit runs start: its last separated point without a period
    above the exit (in the contiguous separated stretch that ends at the exit), else
    EXIT_LEAD steps above the exit within that stretch."""
    k = k_exit - 1                       # lowest separated point
    top = k
    while top > 0 and flags[top - 1]:
        top -= 1
    for j in range(k, top - 1, -1):
        if periods[j] == 0:
            return j
    return max(top, k - EXIT_LEAD + 1)


def _hz(values) -> str:
    return ", ".join("none" if f is None else f"{f:g}" for f in values) + " Hz"


# ---- the full-sweep case ------------------------------------------------------------------

def case_full_sweep(pb: Problem, freqs, settle, record, f_chaotic: float, window: int,
                    workers: int = 2, say: Callable[[str], None] = lambda text: None,
                    bars: bool = False, block: int = CHAOTIC_BLOCK):
    """Sweep both ways, then the chaotic point and the exit spread from the backward sweep."""
    runs = run_directions(pb, freqs, settle, record, workers, bars)
    say(f"default sweep done ({len(freqs)} points each way)")
    kept = pb.resume.get_or_run if pb.resume is not None else (lambda name, compute: compute())
    checks, info = [], {}
    for direction in DIRECTIONS:
        run = runs[direction]
        c, i = compare_sweep(pb, direction, run["freqs"], run["rows"], run["points"])
        checks += c
        info[direction] = i
    c, info["chaotic"] = kept("chaotic backward",
                              lambda: case_chaotic(pb, runs["backward"], f_chaotic, window,
                                                   block, workers))
    checks += c
    say(f"chaotic {f_chaotic:g} Hz (backward) done")
    f_forward = forward_chaotic_point(runs["forward"], f_chaotic)
    info["forward_chaotic_point"] = f_forward
    if f_forward is None:
        say(f"the forward sweep is periodic at and above {f_chaotic:g} Hz: no forward chaotic "
            "point")
    else:
        c, info["chaotic_forward"] = kept("chaotic forward",
                                          lambda: case_chaotic(pb, runs["forward"], f_forward,
                                                               window, block, workers))
        checks += c
        say(f"chaotic {f_forward:g} Hz (forward) done")
    c, info["exit"] = kept("exit spread",
                           lambda: case_exit_spread(pb, runs["backward"], settle, record, say))
    return checks + c, info
