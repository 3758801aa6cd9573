"""Power flow at operating points (docs/model.md §7, paper §3): Kd, contact modes, powers.

    result = powerflow("out/CrossGearTrain.fmu", [550.0, 1650.0], periods=1000)
    result.point(550.0, "forward").Kd      # PowerflowResult of PowerflowPoint

Each operating point is reached as in a sweep, on two branches, by the engine's walk:

* forward: one instance, continuation upward from F_MIN = 200 Hz in steps of `df` (optionally
  `coarse_df` below the lowest requested point), `settle` mesh periods at each continuation
  point and nothing recorded;
* backward: one instance, continuation downward from F_MAX = 3000 Hz in steps of `df`.

The requested points are visited in order on each branch (the branch's instance carries on to
the next point after recording one). At a point the window is `periods` mesh periods in
communication steps of 1/SAMPLES_PER_PERIOD mesh period (engine.History), sampling the mesh
forces, path and port powers, contact states and mode after each step; the FMU's window
statistics (Kd, F_max, mode_frac, P_mean_*, ...; integrated over every internal step) are
read at its end. Inside a hysteresis band the two branches differ. Files and figures:
harness/output/powerflow_files.py.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence

import numpy as np

from harness import engine, fmi
from harness.jsondata import in_memory, omit_when_none
from harness.protocol import (CONTACT_NAMES, DF, DIRECTIONS, F_MAX, F_MIN, F_NAMES, N_MESH,
                              N_MODE, PROTOCOL_SET, SETTLE, frequencies)

FREQS = (550.0, 1650.0)        # Hz, docs/model.md §7 operating points
PERIODS = 1000                 # mesh periods recorded at an operating point
SAMPLES_PER_PERIOD = 20        # communication steps per mesh period in the window
BRANCHES = DIRECTIONS          # a branch is the sweep direction that reaches the point

PATH_NAMES = [f"P_mesh[{i}]" for i in range(1, N_MESH + 1)]
PORT_NAMES = ["P_in", "P_out1", "P_out2"]
HISTORY_NAMES = F_NAMES + PATH_NAMES + PORT_NAMES + CONTACT_NAMES + ["mode"]
STAT_NAMES = ([f"Kd[{i}]" for i in range(1, N_MESH + 1)]
              + [f"F_max[{i}]" for i in range(1, N_MESH + 1)]
              + [f"sep_frac[{i}]" for i in range(1, N_MESH + 1)]
              + [f"back_frac[{i}]" for i in range(1, N_MESH + 1)]
              + [f"impacts[{i}]" for i in range(1, N_MESH + 1)]
              + [f"mode_frac[{i}]" for i in range(N_MODE)]
              + ["P_mean_in", "P_mean_out1", "P_mean_out2", "stat_time"])

OnPowerflowPoint = Callable[[str, float, bool], None]      # (branch, f_mesh, is_target)


# ---- the result -------------------------------------------------------------------------

@dataclass(frozen=True, kw_only=True)
class PowerflowPoint:
    """One operating point on one branch. The fields are powerflow.json's keys, in its order
    (the per-mesh lists mesh 1..4, the mode lists modes 0, I..V); "summaries" are
    {"mean", "std", "min", "max"} of the sampled histories (per mesh lists for F_mesh and
    P["mesh"], numbers for the ports)."""

    f_mesh: float                        # Hz
    branch: str                          # forward | backward
    Kd: list                             # FMU window statistics (integrated) ...
    F_max: list                          # N
    mode_frac: list
    dominant_mode: int                   # the mode of the largest mode_frac
    mode_frac_sampled: list              # mode shares of the sampled history
    sep_frac: list
    back_frac: list
    impacts: list
    F_mesh: dict                         # summary of the sampled mesh forces [N]
    P: dict                              # {"in", "out1", "out2", "mesh"}: summaries [W]
    P_mean: dict                         # {"in", "out1", "out2"}: FMU window means [W]
    power_balance: dict                  # ratios of the mean powers (None if undefined)
    window: dict                         # periods, samples_per_period, t_start, t_end, ...
    approach: dict                       # the continuation that reached the point
    figures: Optional[dict] = omit_when_none()   # {kind: PNG name} once drawn
    history: Optional[dict] = in_memory()  # arrays by FMU name plus "t", for the figures


@dataclass(frozen=True)
class PowerflowResult:
    """The power flow's points (ascending f_mesh, forward before backward) and the settings
    its caller records with them (written to and read from powerflow.json)."""

    points: tuple[PowerflowPoint, ...]
    settings: Mapping[str, Any] = field(default_factory=dict)

    def point(self, f_mesh: float, branch: str) -> Optional[PowerflowPoint]:
        """The point at f_mesh (to rounding) on branch, or None."""
        return next((p for p in self.points
                     if math.isclose(p.f_mesh, f_mesh) and p.branch == branch), None)

    def hysteresis(self) -> list[dict]:
        return branch_difference(self.points)


# ---- continuation paths -----------------------------------------------------------------

def approach(targets: Iterable[float], branch: str, df: float = DF,
             coarse_df: Optional[float] = None, f_min: float = F_MIN,
             f_max: float = F_MAX) -> list[tuple[float, bool]]:
    """[(f, is_target), ...] in visiting order for `branch`.

    forward: f_min, f_min + step, ... ascending through every target (step = coarse_df below
    the lowest target if given, else df); backward: f_max, f_max - df, ... descending. Grid
    points are those of the branch's grid strictly between targets; each target is visited
    once, exactly at its own frequency.
    """
    if branch not in BRANCHES:
        raise ValueError(f"branch {branch!r}: expected one of {', '.join(BRANCHES)}")
    targets = sorted({float(f) for f in targets}, reverse=(branch == "backward"))
    if not targets:
        raise ValueError("no operating points")
    for f in targets:
        if not (math.isfinite(f) and f_min <= f <= f_max):
            raise ValueError(f"operating point {f!r} Hz: must lie in [{f_min:g}, {f_max:g}] Hz")
    for name, step in (("df", df), ("coarse_df", coarse_df)):
        if step is not None and not (math.isfinite(step) and step > 0):
            raise ValueError(f"{name} = {step!r} Hz: must be positive")
    tol = 1e-9
    if branch == "forward":
        lo, hi = targets[0], targets[-1]
        below = [f for f in frequencies(f_min, f_max, coarse_df or df) if f < lo - tol]
        between = [f for f in frequencies(f_min, f_max, df) if lo + tol < f < hi - tol]
    else:
        hi, lo = targets[0], targets[-1]
        n = int(math.floor((f_max - f_min) / df + 1e-9))
        down = [round(f_max - i * df, 9) for i in range(n + 1)]
        below = [f for f in down if f > hi + tol]          # "before" the first target
        between = [f for f in down if lo + tol < f < hi - tol]
    grid = [f for f in below + between if all(abs(f - g) > tol for g in targets)]
    grid = sorted(set(grid) | set(targets), reverse=(branch == "backward"))
    return [(f, any(abs(f - g) <= tol for g in targets)) for f in grid]


def stops(path: Sequence[tuple[float, bool]]) -> list[engine.Stop]:
    """The engine's stops of an approach: every grid point, recording at the targets."""
    return [engine.Stop(f, {}, is_target) for f, is_target in path]


# ---- one point --------------------------------------------------------------------------

def _summary(values: np.ndarray) -> dict:
    """{"mean", "std", "min", "max"}: per column lists if 2-D, floats if 1-D."""
    out = {"mean": values.mean(axis=0), "std": values.std(axis=0),
           "min": values.min(axis=0), "max": values.max(axis=0)}
    return {k: (v.tolist() if isinstance(v, np.ndarray) else float(v)) for k, v in out.items()}


def _ratio(a: float, b: float) -> Optional[float]:
    return float(a / b) if b != 0 and math.isfinite(a / b) else None


def window(periods: int, samples: int = SAMPLES_PER_PERIOD) -> engine.Window:
    return engine.Window(int(periods), tuple(STAT_NAMES),
                         engine.History(int(samples), tuple(HISTORY_NAMES)))


def point_result(point: engine.Point, branch: str, periods: int, samples: int,
                 approach: Mapping[str, Any]) -> PowerflowPoint:
    """The operating point from the engine's recorded point and the continuation that
    reached it (the histories kept for the figures, left out of the JSON)."""
    s, hist, n = point.stats, point.samples, len(point.times)
    col = {name: hist[:, j] for j, name in enumerate(HISTORY_NAMES)}
    p_in, p_o1, p_o2 = col["P_in"], col["P_out1"], col["P_out2"]
    mode = col["mode"].astype(int)
    mode_frac = [float(s[f"mode_frac[{i}]"]) for i in range(N_MODE)]
    meshes = range(1, N_MESH + 1)
    return PowerflowPoint(
        f_mesh=float(point.f_mesh),
        branch=branch,
        Kd=[float(s[f"Kd[{i}]"]) for i in meshes],
        F_max=[float(s[f"F_max[{i}]"]) for i in meshes],
        mode_frac=mode_frac,
        dominant_mode=int(np.argmax(mode_frac)),
        mode_frac_sampled=(np.bincount(mode, minlength=N_MODE)[:N_MODE] / n).tolist(),
        sep_frac=[float(s[f"sep_frac[{i}]"]) for i in meshes],
        back_frac=[float(s[f"back_frac[{i}]"]) for i in meshes],
        impacts=[int(s[f"impacts[{i}]"]) for i in meshes],
        F_mesh=_summary(hist[:, :N_MESH]),
        P={"in": _summary(p_in), "out1": _summary(p_o1), "out2": _summary(p_o2),
           "mesh": _summary(hist[:, N_MESH:2 * N_MESH])},
        P_mean={"in": float(s["P_mean_in"]), "out1": float(s["P_mean_out1"]),
                "out2": float(s["P_mean_out2"])},
        power_balance={
            "out1_over_out2": _ratio(s["P_mean_out1"], s["P_mean_out2"]),
            "sampled_out1_over_out2": _ratio(float(p_o1.mean()), float(p_o2.mean())),
            "outputs_over_input": _ratio(s["P_mean_out1"] + s["P_mean_out2"], s["P_mean_in"]),
        },
        window={"periods": int(periods), "samples_per_period": int(samples),
                "t_start": float(point.t_start), "t_end": float(point.t_end),
                "stat_time": float(s["stat_time"])},
        approach=dict(approach),
        history={"t": point.times, **col},
    )


# ---- branches ---------------------------------------------------------------------------

def run_branch(folder: str | Path, targets: Sequence[float], branch: str,
               periods: int = PERIODS, settle: int = SETTLE, df: float = DF,
               coarse_df: Optional[float] = None,
               start_values: Optional[Mapping[str, Any]] = None,
               samples: int = SAMPLES_PER_PERIOD,
               progress: Optional[OnPowerflowPoint] = None) -> list[PowerflowPoint]:
    """The points of `targets` on one branch, in visiting order; one FMU instance."""
    path = approach(targets, branch, df, coarse_df if branch == "forward" else None)
    values = {**PROTOCOL_SET, "f_mesh": path[0][0], **(start_values or {})}
    points: list[PowerflowPoint] = []
    try:
        with fmi.instance(folder, values, instance_name=f"powerflow-{branch}") as inst:
            for point in engine.walk(inst, stops(path), settle, window(periods, samples)):
                if point.recorded:
                    reached = _approach_record(path, point.f_mesh, branch, df, coarse_df,
                                               settle)
                    points.append(point_result(point, branch, periods, samples, reached))
                if progress is not None:
                    progress(branch, point.f_mesh, point.recorded)
    except fmi.FMUError as exc:
        raise branch_failed(exc, branch, path, points) from None
    return points


def branch_failed(exc: fmi.FMUError, branch: str, path, points) -> engine.PartialResult:
    """The PartialResult of a branch that failed, with the points finished before."""
    f = engine.failed_at(exc, path[0][0])
    return engine.PartialResult(f"{branch} branch failed at f_mesh = {f:g} Hz: {exc}", points,
                                {"branch": branch, "f_mesh": f})


def _approach_record(path, f: float, branch: str, df, coarse_df, settle) -> dict:
    return {"from": path[0][0], "df": df,
            "coarse_df": coarse_df if branch == "forward" else None,
            "settle": settle, "record": 0,
            "continuation_points": sum(1 for g, _ in path
                                       if (g <= f if branch == "forward" else g >= f)) - 1}


def powerflow(fmu_path: str | Path, freqs: Sequence[float] = FREQS, periods: int = PERIODS,
              settle: int = SETTLE, df: float = DF, coarse_df: Optional[float] = None,
              start_values: Optional[Mapping[str, Any]] = None,
              samples: int = SAMPLES_PER_PERIOD,
              progress: Optional[OnPowerflowPoint] = None) -> PowerflowResult:
    """Points of every frequency on both branches: ascending f, forward before backward
    (no settings: the caller records its own with dataclasses.replace). A failing branch
    raises engine.PartialResult with every point (PowerflowPoint) finished before it."""
    for name, value, lo in (("periods", periods, 1), ("settle", settle, 0),
                            ("samples", samples, 1)):
        if int(value) != value or value < lo:
            raise ValueError(f"{name} = {value!r}: must be an integer >= {lo}")
    freqs = sorted({float(f) for f in freqs})
    done: list[PowerflowPoint] = []

    def run_in(folder):
        for branch in BRANCHES:
            try:
                done.extend(run_branch(folder, freqs, branch, periods, settle, df, coarse_df,
                                       start_values, samples, progress))
            except engine.PartialResult as exc:
                raise engine.PartialResult(str(exc), done + exc.done, exc.where) from None

    path = Path(fmu_path)
    if path.is_dir():
        run_in(path)
    else:
        with fmi.extracted(path) as folder:
            run_in(folder)
    return PowerflowResult(tuple(sorted(done, key=lambda p: (p.f_mesh,
                                                             BRANCHES.index(p.branch)))))


def branch_difference(points: Sequence[PowerflowPoint]) -> list[dict]:
    """Per frequency with both branches: max relative Kd difference, modes of each branch."""
    by = {(p.f_mesh, p.branch): p for p in points}
    out = []
    for f in sorted({p.f_mesh for p in points}):
        fw, bw = by.get((f, "forward")), by.get((f, "backward"))
        if fw is None or bw is None:
            continue
        rel = max(abs(a - b) / max(abs(a), abs(b), 1e-300) for a, b in zip(fw.Kd, bw.Kd))
        out.append({"f_mesh": f, "Kd_max_rel_diff": rel,
                    "branches_differ": bool(rel > 1e-3),
                    "dominant_mode": {"forward": fw.dominant_mode,
                                      "backward": bw.dominant_mode}})
    return out
