"""Power-flow files: DIR/powerflow.json and three figures per operating point.

    result = with_figures(result, "out/powerflow")        # the points name their PNGs
    write_json(replace(result, settings=settings), "out/powerflow/powerflow.json")
    read_powerflow("out/powerflow/powerflow.json")        # -> PowerflowResult
"""
from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from harness.jsondata import from_record, record  # noqa: E402
from harness.experiments.powerflow import (PATH_NAMES, SAMPLES_PER_PERIOD,  # noqa: E402
                                           PowerflowPoint, PowerflowResult)
from harness.protocol import F_NAMES as MESH_NAMES, N_MODE  # noqa: E402

TAIL_PERIODS = 20              # mesh periods shown in the time-history figures

NOTES = {
    "sampled": f"F_mesh, P (mean/std/min/max) are computed from the time histories sampled "
               f"at the communication points, {SAMPLES_PER_PERIOD} per mesh period, over the "
               f"recorded window",
    "integrated": "Kd, F_max, mode_frac, sep_frac, back_frac, impacts, P_mean and stat_time "
                  "are the FMU's window statistics (docs/model.md §5), integrated over every internal "
                  "step since stats_reset at the window start",
    "Kd": "Kd_i = F_max_i / F_nom, F_nom = tau_in / (4 r_b cos(beta)), tau_in averaged over "
          "the window (docs/model.md §7)",
    "modes": "0 none in contact, I one mesh, II two on one side, III one on each side, IV "
             "three, V all four (docs/model.md §7)",
    "power_balance": "out1_over_out2 = P_mean_out1 / P_mean_out2 (FMU); sampled_out1_over_out2"
                     " from the sampled means",
}


def to_json(result: PowerflowResult) -> dict:
    return {"points": [record(p) for p in result.points], "hysteresis": result.hysteresis(),
            "notes": NOTES, "settings": dict(result.settings)}


def write_json(result: PowerflowResult, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(to_json(result), indent=1, allow_nan=True) + "\n")
    return path


def read_powerflow(path: str | Path) -> PowerflowResult:
    """The result a powerflow.json holds (its hysteresis and notes are derived: left out)."""
    doc = json.loads(Path(path).read_text())
    return PowerflowResult(tuple(from_record(PowerflowPoint, p) for p in doc["points"]),
                           doc.get("settings") or {})


# ---- figures ------------------------------------------------------------------------------

def _stem(point: PowerflowPoint) -> str:
    return f"powerflow_{point.f_mesh:g}Hz_{point.branch}"


def with_figures(result: PowerflowResult, folder: str | Path,
                 tail_periods: int = TAIL_PERIODS) -> PowerflowResult:
    """The result whose points name their figures, drawn into folder (point_figures)."""
    return replace(result, points=tuple(
        replace(p, figures=point_figures(p, folder, tail_periods)) for p in result.points))


def point_figures(p: PowerflowPoint, folder: str | Path,
                  tail_periods: int = TAIL_PERIODS) -> dict[str, str]:
    """Three PNGs of a point: mesh forces and path powers over the last `tail_periods` mesh
    periods, and the contact-mode timeline over the window; {kind: file name}."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    hist = p.history
    t = hist["t"]
    per = p.window["samples_per_period"]
    tail = slice(max(0, len(t) - tail_periods * per), None)
    tt = (t[tail] - t[0]) * 1e3
    title = f"{p.f_mesh:g} Hz, {p.branch} branch"
    names = {}
    for kind, cols, ylabel, what in (
            ("forces", MESH_NAMES, "mesh force (N)", "mesh forces"),
            ("power", PATH_NAMES, "power (W)", "instantaneous power of the four paths")):
        fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
        for i, name in enumerate(cols, start=1):
            label = f"mesh {i}" + (f" (Kd = {p.Kd[i - 1]:.3f})" if kind == "forces" else "")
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
    names["modes"] = _modes_figure(p, folder / f"{_stem(p)}_modes.png", title)
    return names


def _modes_figure(p: PowerflowPoint, out: Path, title: str) -> str:
    t, mode = p.history["t"], p.history["mode"]
    fig, (ax, bar) = plt.subplots(1, 2, figsize=(10, 3.6), width_ratios=(4, 1),
                                  layout="constrained")
    ax.step((t - t[0]) * 1e3, mode, where="post", lw=0.6)
    ax.set_yticks(range(N_MODE), ["0", "I", "II", "III", "IV", "V"])
    ax.set_ylim(-0.5, N_MODE - 0.5)
    ax.set_xlabel("time in the window (ms)")
    ax.set_ylabel("power-flow mode")
    ax.set_title(f"contact mode: {title}")
    ax.grid(True, alpha=0.3)
    bar.barh(range(N_MODE), p.mode_frac)
    bar.set_yticks(range(N_MODE), ["0", "I", "II", "III", "IV", "V"])
    bar.set_ylim(-0.5, N_MODE - 0.5)
    bar.set_xlim(0, 1)
    bar.set_xlabel("time share (FMU)")
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out.name
