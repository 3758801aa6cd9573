"""Frequency sweeps of the reference solver: each point continues from the last (docs/model.md §6)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from tqdm import tqdm

from .simulate import RTOL, ATOL, State, simulate
from .window import WindowStats


@dataclass(frozen=True)
class SweepPoint:
    f_mesh: float           # Hz
    stats: WindowStats      # over the record periods
    final: State            # state at the end of the point, the next point's start
    n_steps: int
    poincare: np.ndarray    # (K, 7) delta [m] at the last K mesh-period boundaries


def sweep(params: dict | None, inputs: dict | None, freqs, settle_periods: int = 200,
          record_periods: int = 100, state0: State | None = None,
          progress: bool | Callable[[int, int, SweepPoint], None] | None = None,
          rtol: float = RTOL, atol: float = ATOL, poincare: int = 0) -> list[SweepPoint]:
    """Run the mesh frequencies `freqs` [Hz] in the given order (ascending = forward sweep).

    Each point settles `settle_periods` mesh periods, then records `record_periods`; it starts
    from the previous point's final state (the first from `state0`, default static
    equilibrium), with the mesh phase continuous. progress: True for a tqdm bar, or a callable
    progress(index, n_points, point) called after each point. poincare = K samples the seven
    deltas at the ends of the last K recorded mesh periods (the Poincaré section).
    """
    freqs = [float(f) for f in np.atleast_1d(freqs)]
    if not freqs or any(not np.isfinite(f) or f <= 0.0 for f in freqs):
        raise ValueError(f"freqs must be a non-empty list of mesh frequencies > 0 Hz, got {freqs}")
    if int(settle_periods) != settle_periods or settle_periods < 0 or \
            int(record_periods) != record_periods or record_periods < 1:
        raise ValueError("settle_periods must be an integer >= 0 and record_periods >= 1, got "
                         f"{settle_periods!r}, {record_periods!r}")
    if int(poincare) != poincare or not 0 <= poincare <= record_periods:
        raise ValueError(f"poincare = {poincare!r}: must be an integer in [0, record_periods]")
    bar, report = _progress(progress, freqs)
    points: list[SweepPoint] = []
    state = state0
    try:
        for i, f in enumerate(freqs):
            t0 = 0.0 if state is None else state.t
            n = settle_periods + record_periods
            t_eval = t0 + np.arange(n - poincare + 1, n + 1) / f if poincare else None
            run = simulate(params, inputs, f, t0 + n / f, record_from=t0 + settle_periods / f,
                           state0=state, rtol=rtol, atol=atol, t_eval=t_eval)
            state = run.final
            samples = run.delta if poincare else np.zeros((0, 7))
            points.append(SweepPoint(f, run.stats, run.final, run.n_steps, samples))
            report(i, len(freqs), points[-1])
    finally:
        if bar is not None:
            bar.close()
    return points


def _progress(progress, freqs):
    if progress is True:
        bar = tqdm(total=len(freqs), desc="reference sweep", unit="pt")

        def report(i, n, point):
            bar.set_postfix(f_mesh=f"{point.f_mesh:g} Hz")
            bar.update()
        return bar, report
    if callable(progress):
        return None, progress
    return None, lambda i, n, point: None
