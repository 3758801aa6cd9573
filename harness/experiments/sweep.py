"""Frequency sweeps (docs/model.md §6): the engine's walk over the mesh frequency, as rows.

    rows = sweep("out/CrossGearTrain.fmu", direction="both", settings=protocol_set)
    rows = sweep_direction(fmu_folder, "forward", frequencies(200, 3000, 10))

One FMU instance per direction; each point continues from the previous point's final state:
set f_mesh = f, settle `settle` mesh periods, then record `record` with the statistics
restarted at its start, the last `poincare` of them sampled on the Poincaré section once per
mesh period (harness/engine.py). A row holds the window statistics (docs/model.md §5, keys as
COLUMNS), the Poincaré period of the point (harness/analysis/poincare.py: 1..8 for a settled
periodic motion, 0 otherwise) and the samples themselves (key "poincare", u[1..7] in m).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence

from harness import engine, fmi
from harness.analysis import poincare as pc
from harness.parallel import check_workers, process_pool
from harness.progress import bar_reporter
from harness.protocol import (B_C, BACK_COLUMN, DF, DIRECTIONS, DRIVEN, F_MAX, F_MIN, N_MESH,
                              N_MODE, N_U, OMEGA_N_NAMES, POINCARE, PROTOCOL_SET, RECORD,
                              SEP_COLUMN, SETTLE, check_direction, frequencies, omega_n,
                              ordered)

COLUMNS: tuple[str, ...] = (
    ("direction", "f_mesh", "Omega")
    + tuple(f"rms_u{i}" for i in range(1, N_U + 1))
    + tuple(f"std_u{i}" for i in range(1, N_U + 1))
    + tuple(f"x_rms{i}" for i in range(1, N_U + 1))
    + tuple(f"Kd{i}" for i in range(1, N_MESH + 1))
    + tuple(SEP_COLUMN.format(i) for i in range(1, N_MESH + 1))
    + tuple(f"impacts{i}" for i in range(1, N_MESH + 1))
    + tuple(f"mode{i}" for i in range(N_MODE))
    + tuple(BACK_COLUMN.format(i) for i in range(1, N_MESH + 1))
    + ("period", "poincare_spread")
)
INT_COLUMNS = tuple(f"impacts{i}" for i in range(1, N_MESH + 1)) + ("period",)

Row = dict
OnSweepPoint = Callable[[int, int, Row], None]     # (index, points, row) after each point


def row(direction: str, point: engine.Point, w_n: float) -> Row:
    """The sweep row of one engine point (statistics of engine.SWEEP_STATS)."""
    s, f = point.stats, point.f_mesh
    out: Row = {"direction": direction, "f_mesh": f, "Omega": 2.0 * math.pi * f / w_n}
    for i in range(1, N_U + 1):
        out[f"rms_u{i}"] = s[f"rms_u[{i}]"]
    for i in range(1, N_U + 1):
        rms, mean = s[f"rms_u[{i}]"], s[f"mean_u[{i}]"]
        out[f"std_u{i}"] = math.sqrt(max(rms * rms - mean * mean, 0.0))
    for i in range(1, N_U + 1):
        out[f"x_rms{i}"] = s[f"rms_u[{i}]"] / B_C
    for i in range(1, N_MESH + 1):
        out[f"Kd{i}"] = s[f"Kd[{i}]"]
    for i in range(1, N_MESH + 1):
        out[SEP_COLUMN.format(i)] = s[f"sep_frac[{i}]"]
    for i in range(1, N_MESH + 1):
        out[f"impacts{i}"] = int(s[f"impacts[{i}]"])
    for i in range(N_MODE):
        out[f"mode{i}"] = s[f"mode_frac[{i}]"]
    for i in range(1, N_MESH + 1):
        out[BACK_COLUMN.format(i)] = s[f"back_frac[{i}]"]
    samples = point.poincare.tolist()
    x = [[u / B_C for u in sample] for sample in samples]
    out["period"] = pc.period(x) if x else 0
    out["poincare_spread"] = pc.spread(x) if x else math.nan
    out["poincare"] = samples
    return out


def _check_windows(settle, record, poincare) -> int:
    if int(settle) != settle or settle < 0 or int(record) != record or record < 1:
        raise ValueError(f"settle must be an integer >= 0 and record >= 1, got {settle!r}, "
                         f"{record!r}")
    return min(POINCARE, int(record)) if poincare is None else poincare


def start_values(f0: float, settings: Optional[Mapping[str, Any]] = None) -> dict:
    """An instance's start values: the protocol's, f_mesh at the first point, then
    `settings` (FMU names; the values driven at every point are refused)."""
    driven = sorted(set(DRIVEN) & set(settings or {}))
    if driven:
        raise ValueError(f"{driven[0]}: is driven by the sweep and cannot be set")
    return {**PROTOCOL_SET, "f_mesh": f0, **(settings or {})}


def sweep_direction(fmu_path: str | Path, direction: str, freqs: Iterable[float],
                    settle: int = SETTLE, record: int = RECORD,
                    settings: Optional[Mapping[str, Any]] = None,
                    progress: Optional[OnSweepPoint] = None,
                    poincare: Optional[int] = None) -> list[Row]:
    """Sweep `freqs` [Hz] in `direction` ('forward' ascending, 'backward' descending) in one
    instance of the FMU (file or extracted folder); start values as start_values(). A failing
    point raises engine.PartialResult naming the direction and frequency, with the rows
    computed before it in .done."""
    freqs = ordered(freqs, direction)
    if not freqs:
        raise ValueError("no sweep frequencies")
    if any(not (math.isfinite(f) and f > 0) for f in freqs):
        raise ValueError(f"sweep frequencies must be positive, got {freqs}")
    window = engine.Window(record, sampling=engine.Poincare(_check_windows(settle, record,
                                                                           poincare)))
    values = start_values(freqs[0], settings)
    rows: list[Row] = []
    try:
        with fmi.instance(fmu_path, values, instance_name=f"sweep-{direction}") as inst:
            w_n = omega_n(fmi.get_values(inst, OMEGA_N_NAMES))
            for point in engine.walk(inst, engine.frequency_path(freqs), settle, window):
                rows.append(row(direction, point, w_n))
                if progress is not None:
                    progress(point.index, len(freqs), rows[-1])
    except fmi.FMUError as exc:
        f = engine.failed_at(exc, freqs[0])
        raise engine.PartialResult(f"{direction} sweep failed at f_mesh = {f:g} Hz (after "
                                   f"{len(rows)} points): {exc}", rows,
                                   {"direction": direction, "f_mesh": f}) from None
    return rows


def _direction_job(fmu_path, direction, freqs, settle, record, settings, bar, position,
                   poincare=None) -> list[Row]:
    """One direction, with a progress bar on terminal line `position` if `bar`."""
    with bar_reporter(bar, f"{direction:8s}", len(freqs), position) as tick:
        return sweep_direction(fmu_path, direction, freqs, settle, record, settings,
                               (lambda i, n, r: tick(f"{r['f_mesh']:g} Hz")) if bar else None,
                               poincare)


def sweep_directions(fmu_path: str | Path, directions: Sequence[str], freqs: Sequence[float],
                     settle: int = SETTLE, record: int = RECORD,
                     settings: Optional[Mapping[str, Any]] = None, workers: int = 1,
                     bar: bool = False, poincare: Optional[int] = None) -> list[Row]:
    """Rows of each direction in `directions`, concatenated in that order.

    workers > 1 runs the directions in separate processes (one direction each); the rows are
    identical to a serial run. If a direction fails, PartialResult.done holds every row
    computed before the failure (completed directions first).
    """
    for d in directions:
        check_direction(d)
    check_workers(workers)
    freqs, settings = list(freqs), dict(settings or {})
    if workers == 1 or len(directions) == 1:
        done: list[Row] = []
        for d in directions:
            try:
                done += _direction_job(fmu_path, d, freqs, settle, record, settings, bar, 0,
                                       poincare)
            except engine.PartialResult as exc:
                raise engine.PartialResult(str(exc), done + exc.done, exc.where) from None
        return done
    with process_pool(min(workers, len(directions))) as pool:
        futures = [pool.submit(_direction_job, str(fmu_path), d, freqs, settle, record,
                               settings, bar, pos, poincare)
                   for pos, d in enumerate(directions)]
        results, failure = [], None
        for fut in futures:
            try:
                results.append(fut.result())
            except engine.PartialResult as exc:
                results.append(exc.done)
                failure = failure or exc
    rows = [r for part in results for r in part]
    if failure is not None:
        raise engine.PartialResult(str(failure), rows, failure.where)
    return rows


def sweep(fmu_path: str | Path, *, direction: str = "both", fmin: float = F_MIN,
          fmax: float = F_MAX, df: float = DF, settle: int = SETTLE, record: int = RECORD,
          settings: Optional[Mapping[str, Any]] = None, workers: int = 1,
          progress: bool = False, poincare: Optional[int] = None) -> list[Row]:
    """The quasi-static frequency sweep of docs/model.md §6 as rows (keys COLUMNS, plus the
    Poincaré samples): direction 'forward', 'backward' or 'both' (forward rows first).

    `settings` are FMU start values by name (SI), applied over the protocol's values
    (models/studies.toml [protocol.set]: pass harness.protocol_set() for the study protocol).
    """
    directions = list(DIRECTIONS) if direction == "both" else [check_direction(direction)]
    return sweep_directions(fmu_path, directions, frequencies(fmin, fmax, df), settle, record,
                            settings, workers, progress, poincare)
