"""Figures of the nonlinear state of a point and of the bifurcation diagram (matplotlib, Agg).

Per point (a StatePoint of harness/experiments/state_point.py, with its history), four PNGs:
time history of x1..x4 over the last TAIL_PERIODS mesh periods, phase portrait x1' against x1
with the Poincaré samples on it, the Poincaré map (x1, x1') once per mesh period, and the
amplitude spectrum of x1 against f / f_mesh (Hz on the top axis). The bifurcation diagram:
Poincaré samples of x1 against the mesh frequency, forward and backward in two panels.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from harness.experiments.bifurcation import BifurcationResult  # noqa: E402
from harness.experiments.state_point import StatePoint  # noqa: E402

TAIL_PERIODS = 20        # mesh periods shown in the time history and the phase portrait
DPI = 120
KINDS = ("time", "phase", "poincare", "spectrum")


def _title(point: StatePoint, what: str) -> str:
    kind = point.kind + (f" {point.period}" if point.kind == "periodic" else "")
    return (f"{what}\nf_mesh = {point.f_mesh:g} Hz, {point.branch} branch: {kind}, "
            f"λ = {point.lyapunov_per_s:.3g} 1/s")


def _save(fig, path: Path) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path.name


def _tail(point: StatePoint, periods: int = TAIL_PERIODS) -> slice:
    h = point.history
    n = min(len(h["t"]), periods * point.window["samples_per_period"])
    return slice(len(h["t"]) - n, len(h["t"]))


def time_figure(point: StatePoint, path: Path) -> str:
    h, tail = point.history, _tail(point)
    t_ms = (h["t"][tail] - h["t"][tail][0]) * 1e3
    fig, ax = plt.subplots(figsize=(8, 4))
    for i in range(4):
        ax.plot(t_ms, h["x"][tail, i], lw=1, label=f"x{i + 1}")
    lo, hi = ax.get_ylim()
    for edge in point.backlash_x[:1]:    # contact edge of mesh 1, if in view
        if lo <= edge <= hi:
            ax.axhline(edge, color="k", lw=0.6, ls=":", label="b1 / b_c")
    ax.set_xlabel(f"t − t0 [ms] (last {TAIL_PERIODS} mesh periods)")
    ax.set_ylabel("x_i = δ_i / b_c [-]")
    ax.legend(ncol=4, fontsize=8)
    ax.set_title(_title(point, "time history"), fontsize=9)
    return _save(fig, path)


def phase_figure(point: StatePoint, path: Path) -> str:
    h, tail = point.history, _tail(point, 10 * TAIL_PERIODS)
    fig, ax = plt.subplots(figsize=(6, 5))
    ax.plot(h["x"][tail, 0], h["xd"][tail, 0], lw=0.5, color="C0")
    ax.plot(h["poincare_x"][:, 0], h["poincare_xd"][:, 0], "o", ms=3, color="C3",
            label="once per mesh period")
    ax.set_xlabel("x1 = δ1 / b_c [-]")
    ax.set_ylabel("x1' = δ̇1 / (b_c ω_n) [-]")
    ax.legend(fontsize=8)
    ax.set_title(_title(point, "phase portrait"), fontsize=9)
    return _save(fig, path)


def poincare_figure(point: StatePoint, path: Path) -> str:
    h = point.history
    fig, ax = plt.subplots(figsize=(6, 5))
    ax.plot(h["poincare_x"][:, 0], h["poincare_xd"][:, 0], ".", ms=4, color="C3")
    ax.set_xlabel("x1 = δ1 / b_c [-]")
    ax.set_ylabel("x1' = δ̇1 / (b_c ω_n) [-]")
    ax.ticklabel_format(useOffset=False)
    ax.set_title(_title(point, f"Poincaré map ({len(h['poincare_x'])} mesh periods)"),
                 fontsize=9)
    return _save(fig, path)


def spectrum_figure(point: StatePoint, path: Path) -> str:
    h, f = point.history, point.f_mesh
    keep = h["freq"] > 0
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.semilogy(h["freq"][keep] / f, np.maximum(h["amp"][keep], 1e-12), lw=0.8)
    ax.set_xlabel("f / f_mesh [-]")
    ax.set_ylabel("amplitude of x1 [-]")
    top = ax.secondary_xaxis("top", functions=(lambda r: r * f, lambda hz: hz / f))
    top.set_xlabel("f [Hz]")
    ax.set_title(_title(point, "amplitude spectrum"), fontsize=9)
    return _save(fig, path)


FIGURES = {"time": time_figure, "phase": phase_figure, "poincare": poincare_figure,
           "spectrum": spectrum_figure}


def point_figures(point: StatePoint, folder: str | Path) -> dict[str, str]:
    """Write the four figures of a point into folder; {kind: file name}."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    stem = f"nonlinear_{point.f_mesh:g}Hz_{point.branch}"
    return {kind: draw(point, folder / f"{stem}_{kind}.png") for kind, draw in FIGURES.items()}


def bifurcation_figure(result: BifurcationResult, path: str | Path) -> Path:
    """Poincaré samples of x1 against f_mesh: forward and backward in two panels, dots."""
    path = Path(path)
    fig, axes = plt.subplots(2, 1, figsize=(10, 7), sharex=True, sharey=True)
    for ax, branch, colour in zip(axes, ("forward", "backward"), ("C0", "C3")):
        part = result.branch(branch)
        points = zip(part.f_mesh, part.x1) if part is not None else ()
        for f, xs in points:
            ax.plot(np.full(len(xs), f), xs, ls="none", marker=".", ms=1.5, color=colour)
        ax.set_ylabel("x1 = δ1 / b_c on the section [-]")
        ax.set_title(f"{branch} sweep ({'ascending' if branch == 'forward' else 'descending'}"
                     f" f_mesh)", fontsize=9)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("mesh frequency f_mesh [Hz]")
    grid = result.grid
    fig.suptitle(f"Bifurcation diagram: {grid.get('samples', '?')} Poincaré samples per point "
                 f"after {grid.get('settle', '?')} mesh periods", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path
