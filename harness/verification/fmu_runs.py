"""The FMU's side of the verification: its runs, all through the continuation engine.

    rows = fmu_sweep(pb, [600.0, 800.0], settle=50, record=30)   # statistics per point
    t, u = fmu_trajectory(pb, 550.0, periods=20, per_period=20)  # u[1..7] from the start

A verification point records its whole window on the Poincaré section (every recorded mesh
period sampled), so a point counts as periodic only if its whole statistics window is: a
window that still holds the decay of a chaotic transient (the first points after a chaotic
stretch) is not compared point by point.
"""
from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator, Optional, Sequence

import numpy as np

from harness import engine, fmi
from harness.analysis import poincare as pc
from harness.protocol import B_C, N_MESH, N_U, U_NAMES
from harness.verification.problem import Problem

STAT_NAMES = ([f"rms_u[{i}]" for i in range(1, N_U + 1)]
              + [f"F_max[{i}]" for i in range(1, N_MESH + 1)]
              + [f"Kd[{i}]" for i in range(1, N_MESH + 1)]
              + [f"sep_frac[{i}]" for i in range(1, N_MESH + 1)]
              + [f"mode_frac[{m}]" for m in range(6)])
PULSE = 1e-6            # perturbation k: tau_load1 raised by PULSE x k for 1/20 mesh period


def period(samples) -> int:
    """Poincaré period of samples of u[1..7] in m (0: not a settled periodic motion)."""
    return pc.period(np.asarray(samples) / B_C) if len(samples) else 0


def window(record: int) -> engine.Window:
    """The verification window: `record` periods, every one sampled on the section."""
    return engine.Window(record, tuple(STAT_NAMES), engine.Poincare(record))


def row(point: engine.Point) -> dict:
    """The window statistics, the Poincaré period (key "period") and samples ("poincare",
    K x 7 deltas in m) of one point."""
    return {**point.stats, "period": period(point.poincare), "poincare": point.poincare}


def points(inst: fmi.Instance, freqs: Sequence[float], settle: int, record: int,
           **options) -> Iterator[tuple[dict, engine.Point]]:
    """(row, engine point) of each frequency in turn, continuing in `inst`."""
    for point in engine.walk(inst, engine.frequency_path(freqs), settle, window(record),
                             **options):
        yield row(point), point


def fmu_sweep(pb: Problem, freqs, settle, record, extra=None) -> list[dict]:
    """Statistics per point, continuing in one instance (docs/model.md §6)."""
    with fmi.instance(pb.folder, pb.start({"f_mesh": freqs[0], **(extra or {})}),
                      model_description_=pb.md, echo=None) as inst:
        return [r for r, _ in points(inst, freqs, settle, record)]


def fmu_trajectory(pb: Problem, f: float, periods: int, per_period: int,
                   extra=None) -> tuple[np.ndarray, np.ndarray]:
    """(t, u[1..7]) from the static start at f_mesh = f: t[0] = 0 and then `per_period`
    samples per mesh period over `periods` periods."""
    history = engine.Window(periods, (), engine.History(per_period, tuple(U_NAMES)),
                            reset_stats=False)
    with fmi.instance(pb.folder, pb.start({"f_mesh": f, **(extra or {})}),
                      model_description_=pb.md, echo=None) as inst:
        first = list(fmi.get_values(inst, U_NAMES).values())
        _, samples, times, _ = engine.run_window(inst, f, history)
    return np.concatenate([[0.0], times]), np.vstack([first, samples])


@contextmanager
def restored(pb: Problem, f: float, saved: engine.SavedState) -> Iterator[fmi.Instance]:
    """A new FMU instance continuing from a saved state."""
    with fmi.instance(pb.folder, pb.start({"f_mesh": f}), model_description_=pb.md,
                      echo=None) as inst:
        engine.restore_state(inst, saved)
        yield inst


def pulse(pb: Problem, inst: fmi.Instance, f: float, k: int) -> None:
    """Perturbation k: tau_load1 raised by PULSE x k for 1/20 mesh period."""
    tau = pb.start().get("tau_load1", pb.inputs["tau_load1"])
    fmi.set_values(inst, {"tau_load1": tau * (1.0 + PULSE * k)})
    fmi.do_step(inst, 0.05 / f)
    fmi.set_values(inst, {"tau_load1": tau})


def blocks(inst: fmi.Instance, f: float, window_periods: int, block: int) -> list[dict]:
    """The FMU's statistics of each `block` periods of `window_periods` (restarted per block)."""
    out = []
    for _ in range(window_periods // block):
        fmi.set_values(inst, {"stats_reset": True})
        fmi.do_step(inst, block / f)
        out.append(fmi.get_values(inst, STAT_NAMES))
    return out


def continued_exit(pb: Problem, fs: Sequence[float], saved: engine.SavedState, k: int,
                   settle: int, record: int, separated) -> Optional[float]:
    """Continue the FMU down `fs` from `saved`, run k perturbed; the first frequency where
    the motion is no longer `separated` (its exit), or None."""
    with restored(pb, fs[0], saved) as inst:
        if k:
            pulse(pb, inst, fs[0], k)
        for r, point in points(inst, fs, settle, record):
            if not separated(r):
                return point.f_mesh
    return None


SCHEDULE_OUTPUTS = ("w_in", "w_out1", "w_out2", "phi_in") + tuple(
    f"F_mesh[{i}]" for i in range(1, N_MESH + 1))
SCHEDULE_STATS = tuple(f"{name}[{i}]" for name in ("F_max", "sep_frac", "impacts")
                       for i in range(1, N_MESH + 1))


def fmu_schedule(pb: Problem, t, tau_in, tau_load1, tau_load2, window: int,
                 extra=None, outputs: Sequence[str] = SCHEDULE_OUTPUTS
                 ) -> tuple[list[dict], list[dict]]:
    """The FMU driven as a co-simulation master drives it: the torques of interval k set
    before the step from t[k] to t[k+1] and held over it, `stats_reset` at the start of
    every `window`-th step (the first window opens at initialization). The first interval's
    torques are set before initialization, so the start state is theirs (docs/model.md §4).
    Returns `outputs` (default SCHEDULE_OUTPUTS) at t[0..n] and SCHEDULE_STATS at the end of
    each whole window."""
    n = len(t) - 1
    names = list(outputs)
    first = {"tau_in": tau_in[0], "tau_load1": tau_load1[0], "tau_load2": tau_load2[0]}
    outputs, stats = [], []
    with fmi.instance(pb.folder, pb.start({**(extra or {}), **first}),
                      model_description_=pb.md, echo=None) as inst:
        outputs.append(fmi.get_values(inst, names))
        for k in range(n):
            fmi.set_values(inst, {"tau_in": tau_in[k], "tau_load1": tau_load1[k],
                                  "tau_load2": tau_load2[k],
                                  "stats_reset": bool(k > 0 and k % window == 0)})
            inst.time = float(t[k])
            fmi.do_step(inst, float(t[k + 1] - t[k]))
            outputs.append(fmi.get_values(inst, names))
            if (k + 1) % window == 0:
                stats.append(fmi.get_values(inst, SCHEDULE_STATS))
    return outputs, stats
