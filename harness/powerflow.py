"""Power flow at operating points (SPEC §7, paper §3): a plain functional API.

    points = powerflow("out/CrossGearTrain.fmu", [550.0, 1650.0], periods=1000)
    write_json(points, "out/powerflow.json"); figures(points, "out")

Each operating point is reached as in a sweep (harness/sweep.py), on two branches:

* forward: one instance, continuation upward from F_MIN = 200 Hz in steps of `df` (optionally
  `coarse_df` below the lowest requested point), `settle` mesh periods at each continuation
  point and nothing recorded;
* backward: one instance, continuation downward from F_MAX = 3000 Hz in steps of `df`.

The requested points are visited in order on each branch (the branch's instance carries on to
the next point after recording one). At a point: settle `settle` mesh periods, then set
stats_reset for the first communication step of the window and record `periods` mesh periods
in communication steps of 1/SAMPLES_PER_PERIOD mesh period, sampling F_mesh[1..4],
P_mesh[1..4], P_in, P_out1, P_out2, contact[1..4] and mode after each step. The FMU's window
statistics (Kd, F_max, mode_frac, P_mean_*, ...; integrated over every internal step) are
read at the end of the window. Inside a hysteresis band the two branches differ.

The FMU is known only through its modelDescription (harness/fmu.py); fmu_src is never
imported here.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence

import numpy as np

from harness import fmu
from harness import sweep as sw

FREQS = (550.0, 1650.0)        # Hz, SPEC §7 operating points
PERIODS = 1000                 # mesh periods recorded at an operating point
SAMPLES_PER_PERIOD = 20        # communication steps per mesh period in the window
SETTLE = sw.SETTLE             # mesh periods settled at every point (continuation and target)
DF = sw.DF                     # Hz, continuation step
F_MIN, F_MAX = sw.F_MIN, sw.F_MAX
BRANCHES = ("forward", "backward")
N_MESH, N_MODE = 4, 6
TAIL_PERIODS = 20              # mesh periods shown in the time-history figures

MESH_NAMES = [f"F_mesh[{i}]" for i in range(1, N_MESH + 1)]
PATH_NAMES = [f"P_mesh[{i}]" for i in range(1, N_MESH + 1)]
PORT_NAMES = ["P_in", "P_out1", "P_out2"]
CONTACT_NAMES = [f"contact[{i}]" for i in range(1, N_MESH + 1)]
HISTORY_NAMES = MESH_NAMES + PATH_NAMES + PORT_NAMES + CONTACT_NAMES + ["mode"]
STAT_NAMES = ([f"Kd[{i}]" for i in range(1, N_MESH + 1)]
              + [f"F_max[{i}]" for i in range(1, N_MESH + 1)]
              + [f"sep_frac[{i}]" for i in range(1, N_MESH + 1)]
              + [f"back_frac[{i}]" for i in range(1, N_MESH + 1)]
              + [f"impacts[{i}]" for i in range(1, N_MESH + 1)]
              + [f"mode_frac[{i}]" for i in range(N_MODE)]
              + ["P_mean_in", "P_mean_out1", "P_mean_out2", "stat_time"])

NOTES = {
    "sampled": f"F_mesh, P (mean/std/min/max) are computed from the time histories sampled "
               f"at the communication points, {SAMPLES_PER_PERIOD} per mesh period, over the "
               f"recorded window",
    "integrated": "Kd, F_max, mode_frac, sep_frac, back_frac, impacts, P_mean and stat_time "
                  "are the FMU's window statistics (SPEC §5), integrated over every internal "
                  "step since stats_reset at the window start",
    "Kd": "Kd_i = F_max_i / F_nom, F_nom = tau_in / (4 r_b cos(beta)), tau_in averaged over "
          "the window (SPEC §7)",
    "modes": "0 none in contact, I one mesh, II two on one side, III one on each side, IV "
             "three, V all four (SPEC §7)",
    "power_balance": "out1_over_out2 = P_mean_out1 / P_mean_out2 (FMU); sampled_out1_over_out2"
                     " from the sampled means",
}


class PowerFlowError(fmu.FMUError):
    """A branch failed; `points` holds the points computed before the failure."""

    def __init__(self, message: str, points: Sequence[dict] = ()):
        super().__init__(message)
        self.points = list(points)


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
        below = [f for f in sw.frequencies(f_min, f_max, coarse_df or df) if f < lo - tol]
        between = [f for f in sw.frequencies(f_min, f_max, df) if lo + tol < f < hi - tol]
    else:
        hi, lo = targets[0], targets[-1]
        n = int(math.floor((f_max - f_min) / df + 1e-9))
        down = [round(f_max - i * df, 9) for i in range(n + 1)]
        below = [f for f in down if f > hi + tol]          # "before" the first target
        between = [f for f in down if lo + tol < f < hi - tol]
    grid = [f for f in below + between if all(abs(f - g) > tol for g in targets)]
    grid = sorted(set(grid) | set(targets), reverse=(branch == "backward"))
    return [(f, any(abs(f - g) <= tol for g in targets)) for f in grid]


# ---- one branch -------------------------------------------------------------------------

def _summary(values: np.ndarray) -> dict:
    """{"mean", "std", "min", "max"}: per column lists if 2-D, floats if 1-D."""
    out = {"mean": values.mean(axis=0), "std": values.std(axis=0),
           "min": values.min(axis=0), "max": values.max(axis=0)}
    return {k: (v.tolist() if isinstance(v, np.ndarray) else float(v)) for k, v in out.items()}


def _ratio(a: float, b: float) -> Optional[float]:
    return float(a / b) if b != 0 and math.isfinite(a / b) else None


def record_point(inst: fmu.Instance, f: float, branch: str, periods: int,
                 samples: int = SAMPLES_PER_PERIOD) -> dict:
    """Record the window at the current state and frequency f; the point's dict.

    The histories (key "history", numpy arrays by FMU name plus "t") are kept in the dict for
    the figures; write_json leaves them out.
    """
    h = 1.0 / (f * samples)
    n = int(periods) * int(samples)
    hist = np.empty((n, len(HISTORY_NAMES)))
    t = np.empty(n)
    t0 = inst.time
    fmu.set_values(inst, {"stats_reset": True})
    for k in range(n):
        inst.time = t0 + k * h
        fmu.do_step(inst, h)
        if k == 0:
            fmu.set_values(inst, {"stats_reset": False})
        t[k] = t0 + (k + 1) * h
        hist[k] = list(fmu.get_values(inst, HISTORY_NAMES).values())
    inst.time = t0 + n * h
    s = fmu.get_values(inst, STAT_NAMES)
    col = {name: hist[:, j] for j, name in enumerate(HISTORY_NAMES)}
    forces = hist[:, :N_MESH]
    paths = hist[:, N_MESH:2 * N_MESH]
    p_in, p_o1, p_o2 = col["P_in"], col["P_out1"], col["P_out2"]
    mode = col["mode"].astype(int)
    sampled_modes = np.bincount(mode, minlength=N_MODE)[:N_MODE] / n
    mode_frac = [float(s[f"mode_frac[{i}]"]) for i in range(N_MODE)]
    point = {
        "f_mesh": float(f),
        "branch": branch,
        "Kd": [float(s[f"Kd[{i}]"]) for i in range(1, N_MESH + 1)],
        "F_max": [float(s[f"F_max[{i}]"]) for i in range(1, N_MESH + 1)],
        "mode_frac": mode_frac,
        "dominant_mode": int(np.argmax(mode_frac)),
        "mode_frac_sampled": sampled_modes.tolist(),
        "sep_frac": [float(s[f"sep_frac[{i}]"]) for i in range(1, N_MESH + 1)],
        "back_frac": [float(s[f"back_frac[{i}]"]) for i in range(1, N_MESH + 1)],
        "impacts": [int(s[f"impacts[{i}]"]) for i in range(1, N_MESH + 1)],
        "F_mesh": _summary(forces),
        "P": {"in": _summary(p_in), "out1": _summary(p_o1), "out2": _summary(p_o2),
              "mesh": _summary(paths)},
        "P_mean": {"in": float(s["P_mean_in"]), "out1": float(s["P_mean_out1"]),
                   "out2": float(s["P_mean_out2"])},
        "power_balance": {
            "out1_over_out2": _ratio(s["P_mean_out1"], s["P_mean_out2"]),
            "sampled_out1_over_out2": _ratio(float(p_o1.mean()), float(p_o2.mean())),
            "outputs_over_input": _ratio(s["P_mean_out1"] + s["P_mean_out2"], s["P_mean_in"]),
        },
        "window": {"periods": int(periods), "samples_per_period": int(samples),
                   "t_start": float(t0), "t_end": float(inst.time),
                   "stat_time": float(s["stat_time"])},
        "history": {"t": t, **col},
    }
    return point


def run_branch(folder: str | Path, targets: Sequence[float], branch: str,
               periods: int = PERIODS, settle: int = SETTLE, df: float = DF,
               coarse_df: Optional[float] = None,
               start_values: Optional[Mapping[str, Any]] = None,
               samples: int = SAMPLES_PER_PERIOD,
               progress: Optional[Callable[[str, float, bool], None]] = None) -> list[dict]:
    """The points of `targets` on one branch, in visiting order; one FMU instance."""
    path = approach(targets, branch, df, coarse_df if branch == "forward" else None)
    values = dict(sw.PROTOCOL_SET)
    values["f_mesh"] = path[0][0]
    values.update(start_values or {})
    points: list[dict] = []
    f = path[0][0]
    try:
        with fmu.instance(folder, values, instance_name=f"powerflow-{branch}") as inst:
            for f, is_target in path:
                fmu.set_values(inst, {"f_mesh": f, "stats_reset": False})
                if settle:
                    fmu.do_step(inst, settle / f)
                if is_target:
                    point = record_point(inst, f, branch, periods, samples)
                    point["approach"] = {
                        "from": path[0][0], "df": df,
                        "coarse_df": coarse_df if branch == "forward" else None,
                        "settle": settle, "record": 0,
                        "continuation_points": sum(1 for g, _ in path
                                                   if (g <= f if branch == "forward"
                                                       else g >= f)) - 1}
                    points.append(point)
                if progress is not None:
                    progress(branch, f, is_target)
    except fmu.FMUError as exc:
        raise PowerFlowError(f"{branch} branch failed at f_mesh = {f:g} Hz: {exc}",
                             points) from None
    return points


def powerflow(fmu_path: str | Path, freqs: Sequence[float] = FREQS, periods: int = PERIODS,
              settle: int = SETTLE, df: float = DF, coarse_df: Optional[float] = None,
              start_values: Optional[Mapping[str, Any]] = None,
              samples: int = SAMPLES_PER_PERIOD,
              progress: Optional[Callable[[str, float, bool], None]] = None) -> list[dict]:
    """Points of every frequency on both branches: ascending f, forward before backward."""
    if int(periods) != periods or periods < 1:
        raise ValueError(f"periods = {periods!r}: must be an integer >= 1")
    if int(settle) != settle or settle < 0:
        raise ValueError(f"settle = {settle!r}: must be an integer >= 0")
    if int(samples) != samples or samples < 1:
        raise ValueError(f"samples = {samples!r}: must be an integer >= 1")
    freqs = sorted({float(f) for f in freqs})
    done: list[dict] = []

    def run_in(folder):
        for branch in BRANCHES:
            try:
                done.extend(run_branch(folder, freqs, branch, periods, settle, df, coarse_df,
                                       start_values, samples, progress))
            except PowerFlowError as exc:
                raise PowerFlowError(str(exc), done + exc.points) from None

    path = Path(fmu_path)
    if path.is_dir():
        run_in(path)
    else:
        with fmu.extracted(path) as folder:
            run_in(folder)
    return sorted(done, key=lambda p: (p["f_mesh"], BRANCHES.index(p["branch"])))


# ---- hysteresis, JSON ---------------------------------------------------------------------

def branch_difference(points: Sequence[dict]) -> list[dict]:
    """Per frequency with both branches: max relative Kd difference, modes of each branch."""
    by = {(p["f_mesh"], p["branch"]): p for p in points}
    out = []
    for f in sorted({p["f_mesh"] for p in points}):
        fw, bw = by.get((f, "forward")), by.get((f, "backward"))
        if fw is None or bw is None:
            continue
        rel = max(abs(a - b) / max(abs(a), abs(b), 1e-300) for a, b in zip(fw["Kd"], bw["Kd"]))
        out.append({"f_mesh": f, "Kd_max_rel_diff": rel,
                    "branches_differ": bool(rel > 1e-3),
                    "dominant_mode": {"forward": fw["dominant_mode"],
                                      "backward": bw["dominant_mode"]}})
    return out


def to_json(points: Sequence[dict], settings: Optional[Mapping[str, Any]] = None) -> dict:
    clean = [{k: v for k, v in p.items() if k != "history"} for p in points]
    return {"points": clean, "hysteresis": branch_difference(points), "notes": NOTES,
            "settings": dict(settings or {})}


def write_json(points: Sequence[dict], path: str | Path,
               settings: Optional[Mapping[str, Any]] = None) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(to_json(points, settings), indent=1, allow_nan=True) + "\n")
    return path


# ---- figures ------------------------------------------------------------------------------

def _stem(point: Mapping) -> str:
    return f"powerflow_{point['f_mesh']:g}Hz_{point['branch']}"


def figures(points: Sequence[dict], folder: str | Path,
            tail_periods: int = TAIL_PERIODS) -> list[Path]:
    """Three PNGs per point: mesh forces and path powers over the last `tail_periods` mesh
    periods, and the contact-mode timeline over the window. Names go into point["figures"]."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for p in points:
        hist = p["history"]
        t = hist["t"]
        per = p["window"]["samples_per_period"]
        tail = slice(max(0, len(t) - tail_periods * per), None)
        tt = (t[tail] - t[0]) * 1e3
        title = f"{p['f_mesh']:g} Hz, {p['branch']} branch"
        names = {}
        for kind, cols, ylabel, what in (
                ("forces", MESH_NAMES, "mesh force (N)", "mesh forces"),
                ("power", PATH_NAMES, "power (W)", "instantaneous power of the four paths")):
            fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
            for i, name in enumerate(cols, start=1):
                label = f"mesh {i}" + (f" (Kd = {p['Kd'][i - 1]:.3f})" if kind == "forces"
                                       else "")
                # meshes 3, 4 dashed: in a symmetric train they lie on meshes 1, 2
                ax.plot(tt, hist[name][tail], "--" if i > 2 else "-",
                        lw=1.6 if i <= 2 else 1.0, label=label)
            ax.set_xlabel("time in the window (ms)")
            ax.set_ylabel(ylabel)
            ax.set_title(f"{what}, last {tail_periods} mesh periods: {title}")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8, ncol=2)
            out = folder / f"{_stem(p)}_{kind}.png"
            fig.savefig(out, dpi=110)
            plt.close(fig)
            names[kind] = out.name
            written.append(out)
        fig, (ax, bar) = plt.subplots(1, 2, figsize=(10, 3.6), width_ratios=(4, 1),
                                      layout="constrained")
        ax.step((t - t[0]) * 1e3, hist["mode"], where="post", lw=0.6)
        ax.set_yticks(range(N_MODE), ["0", "I", "II", "III", "IV", "V"])
        ax.set_ylim(-0.5, N_MODE - 0.5)
        ax.set_xlabel("time in the window (ms)")
        ax.set_ylabel("power-flow mode")
        ax.set_title(f"contact mode: {title}")
        ax.grid(True, alpha=0.3)
        bar.barh(range(N_MODE), p["mode_frac"])
        bar.set_yticks(range(N_MODE), ["0", "I", "II", "III", "IV", "V"])
        bar.set_ylim(-0.5, N_MODE - 0.5)
        bar.set_xlim(0, 1)
        bar.set_xlabel("time share (FMU)")
        out = folder / f"{_stem(p)}_modes.png"
        fig.savefig(out, dpi=110)
        plt.close(fig)
        names["modes"] = out.name
        written.append(out)
        p["figures"] = names
    return written
