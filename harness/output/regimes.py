"""Where the impact regimes lie: no impact, single-sided and double-sided impacts (analysis/
atlas.py impact_regime) over the mesh frequency and one studied or varied quantity, one
panel per sweep direction.

    regime_figure(values, freqs, regimes, "τ_in (N·m)", "torque_ste", "out/x.png")
    study_regimes("torque_ste", label, [(value, rows), ...], "out/studies/torque_ste")

regimes is (direction, value, frequency) with NaN where nothing was computed. With a static
transmission error the map shows the classic result: the load against the error decides the
regime (docs/model.md §2.9).
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping, Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import BoundaryNorm, ListedColormap  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from harness.analysis.atlas import REGIME_NAMES, impact_regime  # noqa: E402
from harness.analysis.curves import split_directions  # noqa: E402
from harness.protocol import BACK_COLUMN, DIRECTIONS, N_MESH, SEP_COLUMN  # noqa: E402

COLOURS = ("#d9ead3", "#f6b26b", "#cc0000")     # no impact, single-, double-sided
DPI = 110


def regime_figure(values: Sequence[float], freqs: Sequence[float], regimes: np.ndarray,
                  label: str, title: str, path: str | Path,
                  directions: Sequence[str] = DIRECTIONS) -> Path:
    """regimes (direction, value, frequency) as coloured cells, one panel per direction."""
    cmap = ListedColormap(COLOURS)
    norm = BoundaryNorm([-0.5, 0.5, 1.5, 2.5], cmap.N)
    fig, axes = plt.subplots(1, len(directions), figsize=(5.4 * len(directions), 3.4),
                             squeeze=False, layout="constrained", sharey=True)
    try:
        rows = np.arange(len(values))
        for ax, d, grid in zip(axes.flat, directions, regimes):
            ax.pcolormesh(np.asarray(freqs, float), rows, np.ma.masked_invalid(grid),
                          cmap=cmap, norm=norm, shading="nearest")
            ax.set_title(d, fontsize=9)
            ax.set_xlabel("mesh frequency f_mesh (Hz)")
            ax.set_yticks(rows, [f"{v:g}" for v in values])
        axes.flat[0].set_ylabel(label)
        fig.legend([Patch(color=c) for c in COLOURS], REGIME_NAMES, loc="outside right center",
                   fontsize=8)
        fig.suptitle(f"{title}: impact regimes")
        path = Path(path)
        fig.savefig(path, dpi=DPI)
    finally:
        plt.close(fig)
    return path


def rows_regimes(curves: Sequence[tuple[Optional[float], Sequence[Mapping]]]):
    """(frequencies, regimes (direction, case, frequency)) of a study's cases' sweep rows."""
    freqs = sorted({float(r["f_mesh"]) for _, rows in curves for r in rows})
    at = {f: k for k, f in enumerate(freqs)}
    regimes = np.full((len(DIRECTIONS), len(curves), len(freqs)), np.nan)
    for n, (_, rows) in enumerate(curves):
        for d, part in zip(DIRECTIONS, split_directions(rows)):
            for r in part:
                sep = np.array([[float(r[SEP_COLUMN.format(i)])] for i in range(1, N_MESH + 1)])
                back = np.array([[float(r.get(BACK_COLUMN.format(i), 0.0))]
                                 for i in range(1, N_MESH + 1)])
                regimes[DIRECTIONS.index(d), n, at[float(r["f_mesh"])]] = \
                    impact_regime(sep, back)[0]
    return freqs, regimes


def study_regimes(name: str, label: str,
                  curves: Sequence[tuple[Optional[float], Sequence[Mapping]]],
                  folder: str | Path) -> Path:
    """<folder>/<name>_regimes.png: the study's cases (rows) over the mesh frequency."""
    freqs, regimes = rows_regimes(curves)
    values = [v if v is not None else n + 1 for n, (v, _) in enumerate(curves)]
    return regime_figure(values, freqs, regimes, label, name,
                         Path(folder) / f"{name}_regimes.png")
