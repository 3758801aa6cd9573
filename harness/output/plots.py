"""Figures of a study in the paper's manner (matplotlib, Agg backend: no display needed).

Two figures per study: the RMS of the normalized mesh displacements x_rms1..x_rms4 and of the
twists x_rms5..x_rms7 against the mesh frequency f_mesh [Hz], Ω = 2π f_mesh / ω_n on a
secondary x axis; forward sweeps solid, backward dashed; one colour per case, the legend
giving the studied value under the study's label (with its unit).
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from harness.analysis.curves import split_directions  # noqa: E402
from harness.output.regimes import study_regimes  # noqa: E402

MESH_COLUMNS = tuple(f"x_rms{i}" for i in range(1, 5))
TWIST_COLUMNS = tuple(f"x_rms{i}" for i in range(5, 8))
FIGURES = {"mesh": MESH_COLUMNS, "twist": TWIST_COLUMNS}
# the RMS includes the mean (docs/model.md §6: ≈ b/b_c + static deflection), so its variation is small
# beside its level; the standard deviation of x_i (the dynamic part) is drawn beside it
STD_FIGURES = {"mesh_std": tuple(f"x_std{i}" for i in range(1, 5)),
               "twist_std": tuple(f"x_std{i}" for i in range(5, 8))}
STYLE = {"forward": "-", "backward": "--"}


def _omega_per_hz(curves: Sequence[tuple[Optional[float], Sequence[Mapping]]]) -> Optional[float]:
    """Ω per Hz of f_mesh (2π/ω_n), from the rows; None if there are none."""
    for _, rows in curves:
        for r in rows:
            if float(r["f_mesh"]) > 0:
                return float(r["Omega"]) / float(r["f_mesh"])
    return None


def _value(row: Mapping, column: str) -> float:
    """A row's value; x_std<i> is std_u<i> / b_c (b_c = rms_u / x_rms of the same row)."""
    if not column.startswith("x_std"):
        return float(row[column])
    i = column[5:]
    rms, x_rms = float(row[f"rms_u{i}"]), float(row[f"x_rms{i}"])
    scale = x_rms / rms if rms else 0.0
    return float(row[f"std_u{i}"]) * scale


def curve_figure(curves: Sequence[tuple[Optional[float], Sequence[Mapping]]],
                 columns: Sequence[str], label: str, title: str, path: str | Path) -> Path:
    """One panel per column; curves = [(legend value, rows of both directions), ...]."""
    ncols = 2 if len(columns) == 4 else len(columns)
    nrows = (len(columns) + ncols - 1) // ncols
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.2 * ncols, 3.6 * nrows), squeeze=False,
                             layout="constrained")
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    per_hz = _omega_per_hz(curves)
    try:
        for ax, column in zip(axes.flat, columns):
            for n, (value, rows) in enumerate(curves):
                colour = colours[n % len(colours)]
                fw, bw = split_directions(rows)
                name = f"{value:g}" if value is not None else f"case {n + 1}"
                for direction, part in (("forward", fw), ("backward", bw)):
                    if not part:
                        continue
                    pts = sorted((float(r["f_mesh"]), _value(r, column)) for r in part)
                    ax.plot([p[0] for p in pts], [p[1] for p in pts], STYLE[direction],
                            color=colour, lw=1.1,
                            label=name if direction == "forward" else None)
            ax.set_xlabel("mesh frequency f_mesh (Hz)")
            ax.set_ylabel(("std of x" if column.startswith("x_std") else "RMS of x")
                          + column[5:])
            ax.grid(True, alpha=0.3)
            if per_hz:
                top = ax.secondary_xaxis("top", functions=(lambda f: f * per_hz,
                                                           lambda w: w / per_hz))
                top.set_xlabel("Ω")
        for ax in list(axes.flat)[len(columns):]:
            ax.set_visible(False)
        handles, labels = axes.flat[0].get_legend_handles_labels()
        handles += [plt.Line2D([], [], color="k", ls="-"), plt.Line2D([], [], color="k", ls="--")]
        labels += ["forward", "backward"]
        fig.legend(handles, labels, title=label, loc="outside right center", fontsize=8,
                   title_fontsize=8)
        fig.suptitle(title)
        path = Path(path)
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)
    return path


def study_figures(name: str, label: str,
                  curves: Sequence[tuple[Optional[float], Sequence[Mapping]]],
                  folder: str | Path, std: bool = True) -> list[Path]:
    """<folder>/<name>_mesh.png (RMS of x1..x4), <name>_twist.png (x5..x7), if `std`
    <name>_mesh_std.png and <name>_twist_std.png (their standard deviations), and
    <name>_regimes.png (where no impact, single- and double-sided impacts lie)."""
    folder = Path(folder)
    figures = {**FIGURES, **(STD_FIGURES if std else {})}
    out = []
    for kind, cols in figures.items():
        what = "std" if kind.endswith("_std") else "RMS"
        out.append(curve_figure(curves, cols, label,
                                f"{name}: {what} of x{cols[0][5:]}..x{cols[-1][5:]}",
                                folder / f"{name}_{kind}.png"))
    out.append(study_regimes(name, label, curves, folder))
    return out
