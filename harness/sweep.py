"""Frequency sweeps of the CrossGearTrain FMU (SPEC §6): a plain functional API.

    rows = sweep("out/CrossGearTrain.fmu", "forward", frequencies(200, 3000, 10))
    write_csv(rows, "sweep.csv")

One FMU instance per direction; each point continues from the previous point's final state:
set f_mesh = f, run `settle` mesh periods (one communication step), then set stats_reset and
run `record` mesh periods (the statistics restart at its start) and read the statistics
outputs (SPEC §5). The last `poincare` periods of the record window are run as one-period
steps, so u[1..7] is sampled on the Poincaré section once per mesh period (the statistics do
not depend on how the window is cut into steps, issue 2): the row's `period` says whether the
point is a settled periodic motion (harness/poincare.py) and `poincare` holds the samples. The FMU is known only through its modelDescription (harness/fmu.py);
fmu_src is never imported here.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Optional, Sequence

from harness import fmu
from harness import poincare as pc

# SPEC §6 defaults (the same values as models/studies.toml [protocol]; the harness does not
# import fmu_src, so they are repeated here)
F_MIN = 200.0          # Hz
F_MAX = 3000.0         # Hz
DF = 10.0              # Hz
SETTLE = 200           # mesh periods before recording, per point
RECORD = 100           # mesh periods recorded, per point
B_C = 5e-5             # m, x = delta / b_c, fixed across studies
POINCARE = 20          # mesh periods sampled on the Poincaré section at the end of a point:
                       # enough to see a period up to poincare.P_MAX = 8 repeat twice
PROTOCOL_SET = {"mesh_phase_source": 0}   # studies.toml [protocol.set]: f_mesh prescribed

DIRECTIONS = ("forward", "backward")
N_U, N_MESH, N_MODE = 7, 4, 6

COLUMNS: tuple[str, ...] = (
    ("direction", "f_mesh", "Omega")
    + tuple(f"rms_u{i}" for i in range(1, N_U + 1))
    + tuple(f"std_u{i}" for i in range(1, N_U + 1))
    + tuple(f"x_rms{i}" for i in range(1, N_U + 1))
    + tuple(f"Kd{i}" for i in range(1, N_MESH + 1))
    + tuple(f"sep{i}" for i in range(1, N_MESH + 1))
    + tuple(f"impacts{i}" for i in range(1, N_MESH + 1))
    + tuple(f"mode{i}" for i in range(N_MODE))
    + tuple(f"back{i}" for i in range(1, N_MESH + 1))
    + ("period", "poincare_spread")
)
INT_COLUMNS = tuple(f"impacts{i}" for i in range(1, N_MESH + 1)) + ("period",)

_STAT_NAMES = (
    [f"rms_u[{i}]" for i in range(1, N_U + 1)]
    + [f"mean_u[{i}]" for i in range(1, N_U + 1)]
    + [f"Kd[{i}]" for i in range(1, N_MESH + 1)]
    + [f"sep_frac[{i}]" for i in range(1, N_MESH + 1)]
    + [f"impacts[{i}]" for i in range(1, N_MESH + 1)]
    + [f"mode_frac[{i}]" for i in range(N_MODE)]
    + [f"back_frac[{i}]" for i in range(1, N_MESH + 1)]
)
_U_NAMES = [f"u[{i}]" for i in range(1, N_U + 1)]
_OMEGA_N_NAMES = ["k_mean[1]", "J_a1", "J_b1", "r_a", "r_b"]

Row = dict


class SweepError(fmu.FMUError):
    """A sweep point failed; `rows` holds the rows computed before it (same direction)."""

    def __init__(self, message: str, rows: Sequence[Row] = (), direction: str = "",
                 f_mesh: float = math.nan):
        super().__init__(message)
        self.rows = list(rows)
        self.direction = direction
        self.f_mesh = f_mesh

    def __reduce__(self):   # picklable across worker processes, rows included
        return (type(self), (str(self), self.rows, self.direction, self.f_mesh))


def frequencies(f_min: float = F_MIN, f_max: float = F_MAX, df: float = DF) -> list[float]:
    """The ascending points f_min, f_min + df, ..., f_max (f_max included if on the grid)."""
    if not (math.isfinite(f_min) and f_min > 0):
        raise ValueError(f"f_min = {f_min!r} Hz: must be a positive number")
    if not (math.isfinite(f_max) and f_max >= f_min):
        raise ValueError(f"f_max = {f_max!r} Hz: must be >= f_min = {f_min!r} Hz")
    if not (math.isfinite(df) and df > 0):
        raise ValueError(f"df = {df!r} Hz: must be positive")
    n = int(math.floor((f_max - f_min) / df + 1e-9))
    return [round(f_min + i * df, 9) for i in range(n + 1)]


def ordered(freqs: Iterable[float], direction: str) -> list[float]:
    """`freqs` ascending for 'forward', descending for 'backward'."""
    if direction not in DIRECTIONS:
        raise ValueError(f"direction {direction!r}: expected one of {', '.join(DIRECTIONS)}")
    return sorted((float(f) for f in freqs), reverse=(direction == "backward"))


def omega_n(values: Mapping[str, float]) -> float:
    """ω_n = sqrt(k_mean[1] / m_e1) [rad/s], m_e1 = m_a1·m_b1/(m_a1 + m_b1), m = J/r²."""
    m_a1 = values["J_a1"] / values["r_a"] ** 2
    m_b1 = values["J_b1"] / values["r_b"] ** 2
    return math.sqrt(values["k_mean[1]"] / (m_a1 * m_b1 / (m_a1 + m_b1)))


def _row(direction: str, f: float, w_n: float, s: Mapping[str, Any],
         samples: Sequence[Sequence[float]]) -> Row:
    row: Row = {"direction": direction, "f_mesh": f, "Omega": 2.0 * math.pi * f / w_n}
    for i in range(1, N_U + 1):
        row[f"rms_u{i}"] = s[f"rms_u[{i}]"]
    for i in range(1, N_U + 1):
        rms, mean = s[f"rms_u[{i}]"], s[f"mean_u[{i}]"]
        row[f"std_u{i}"] = math.sqrt(max(rms * rms - mean * mean, 0.0))
    for i in range(1, N_U + 1):
        row[f"x_rms{i}"] = s[f"rms_u[{i}]"] / B_C
    for i in range(1, N_MESH + 1):
        row[f"Kd{i}"] = s[f"Kd[{i}]"]
    for i in range(1, N_MESH + 1):
        row[f"sep{i}"] = s[f"sep_frac[{i}]"]
    for i in range(1, N_MESH + 1):
        row[f"impacts{i}"] = int(s[f"impacts[{i}]"])
    for i in range(N_MODE):
        row[f"mode{i}"] = s[f"mode_frac[{i}]"]
    for i in range(1, N_MESH + 1):
        row[f"back{i}"] = s[f"back_frac[{i}]"]
    x = [[u / B_C for u in sample] for sample in samples]
    row["period"] = pc.period(x) if x else 0
    row["poincare_spread"] = pc.spread(x) if x else math.nan
    row["poincare"] = [list(sample) for sample in samples]
    return row


def sweep(fmu_path: str | Path, direction: str, freqs: Iterable[float], settle: int = SETTLE,
          record: int = RECORD, start_values: Optional[Mapping[str, Any]] = None,
          progress: Optional[Callable[[int, int, Row], None]] = None,
          poincare: Optional[int] = None) -> list[Row]:
    """Sweep `freqs` [Hz] in `direction` ('forward' ascending, 'backward' descending).

    One instance of the FMU (file or extracted folder); start values mesh_phase_source = 0,
    f_mesh = the first frequency, then `start_values` (FMU names, checked by the
    modelDescription). The last `poincare` (<= record; default min(POINCARE, record)) mesh
    periods are sampled on the Poincaré section (row keys period, poincare_spread, poincare: samples of u[1..7] in m).
    progress(i, n, row) is called after each point. A failing point raises
    SweepError naming the frequency, the direction and the FMU's message; its .rows holds the
    rows computed before it.
    """
    freqs = ordered(freqs, direction)
    if not freqs:
        raise ValueError("no sweep frequencies")
    if any(not (math.isfinite(f) and f > 0) for f in freqs):
        raise ValueError(f"sweep frequencies must be positive, got {freqs}")
    if int(settle) != settle or settle < 0 or int(record) != record or record < 1:
        raise ValueError(f"settle must be an integer >= 0 and record >= 1, got {settle!r}, "
                         f"{record!r}")
    poincare = min(POINCARE, int(record)) if poincare is None else poincare
    if int(poincare) != poincare or not 0 <= poincare <= record:
        raise ValueError(f"poincare = {poincare!r}: must be an integer in [0, record = "
                         f"{record}] mesh periods")
    values = dict(PROTOCOL_SET)
    values["f_mesh"] = freqs[0]
    values.update(start_values or {})
    rows: list[Row] = []
    path = Path(fmu_path)
    if path.is_dir():
        _sweep_in(path, direction, freqs, settle, record, poincare, values, progress, rows)
    else:
        with fmu.extracted(path) as folder:
            _sweep_in(folder, direction, freqs, settle, record, poincare, values, progress, rows)
    return rows


def record_window(inst: fmu.Instance, f: float, record: int, poincare: int) -> list[list[float]]:
    """Run `record` mesh periods with the statistics restarted at the start; the last
    `poincare` of them one period per step, returning u[1..7] after each of those steps."""
    head = record - poincare
    steps = ([head] if head else []) + [1] * poincare       # mesh periods per doStep
    samples = []
    fmu.set_values(inst, {"stats_reset": True})
    for k, periods in enumerate(steps):
        fmu.do_step(inst, periods / f)
        if k == 0:
            fmu.set_values(inst, {"stats_reset": False})
        if periods == 1 and k >= len(steps) - poincare:
            samples.append(list(fmu.get_values(inst, _U_NAMES).values()))
    return samples


def _sweep_in(folder, direction, freqs, settle, record, poincare, values, progress,
              rows) -> None:
    f = freqs[0]
    try:
        with fmu.instance(folder, values, instance_name=f"sweep-{direction}") as inst:
            w_n = omega_n(fmu.get_values(inst, _OMEGA_N_NAMES))
            for i, f in enumerate(freqs):
                fmu.set_values(inst, {"f_mesh": f, "stats_reset": False})
                if settle:
                    fmu.do_step(inst, settle / f)
                samples = record_window(inst, f, record, poincare)
                rows.append(_row(direction, f, w_n, fmu.get_values(inst, _STAT_NAMES),
                                 samples))
                if progress is not None:
                    progress(i, len(freqs), rows[-1])
    except SweepError:
        raise
    except fmu.FMUError as exc:
        raise SweepError(f"{direction} sweep failed at f_mesh = {f:g} Hz (after {len(rows)} "
                         f"points): {exc}", rows, direction, f) from None


# ---- both directions, optionally in worker processes -----------------------------------------

def _tqdm_progress(direction: str, total: int, position: int = 0):
    from tqdm import tqdm
    bar = tqdm(total=total, desc=f"{direction:8s}", unit="pt", position=position, leave=True)

    def report(i, n, row):
        bar.set_postfix_str(f"{row['f_mesh']:g} Hz", refresh=False)
        bar.update(1)
    return bar, report


def _sweep_worker(fmu_path, direction, freqs, settle, record, start_values, bar, position,
                  poincare=None):
    handle, report = _tqdm_progress(direction, len(freqs), position) if bar else (None, None)
    try:
        return sweep(fmu_path, direction, freqs, settle, record, start_values, report,
                     poincare)
    finally:
        if handle is not None:
            handle.close()


def sweep_directions(fmu_path: str | Path, directions: Sequence[str], freqs: Sequence[float],
                     settle: int = SETTLE, record: int = RECORD,
                     start_values: Optional[Mapping[str, Any]] = None, workers: int = 1,
                     bar: bool = False, poincare: Optional[int] = None) -> list[Row]:
    """Rows of each direction in `directions`, concatenated in that order.

    workers > 1 runs the directions in separate processes (spawned, one direction each); the
    rows are identical to a serial run. If a direction fails, SweepError.rows holds every row
    computed before the failure (completed directions first).
    """
    for d in directions:
        if d not in DIRECTIONS:
            raise ValueError(f"direction {d!r}: expected one of {', '.join(DIRECTIONS)}")
    freqs = list(freqs)
    start_values = dict(start_values or {})
    done: list[Row] = []
    if workers <= 1 or len(directions) == 1:
        for pos, d in enumerate(directions):
            try:
                done += _sweep_worker(fmu_path, d, freqs, settle, record, start_values, bar, 0,
                                      poincare)
            except SweepError as exc:
                raise SweepError(str(exc), done + exc.rows, exc.direction, exc.f_mesh) from None
        return done
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    context = multiprocessing.get_context("spawn")   # never fork a process that ran an FMU
    with ProcessPoolExecutor(max_workers=min(workers, len(directions)), mp_context=context,
                             initializer=fmu.leave_without_teardown_at_exit) as pool:
        futures = [pool.submit(_sweep_worker, str(fmu_path), d, freqs, settle, record,
                               start_values, bar, pos, poincare)
                   for pos, d in enumerate(directions)]
        results, failure = [], None
        for fut in futures:
            try:
                results.append(fut.result())
            except SweepError as exc:
                results.append(exc.rows)
                failure = failure or exc
    rows = [r for part in results for r in part]
    if failure is not None:
        raise SweepError(str(failure), rows, failure.direction, failure.f_mesh)
    return rows


# ---- CSV ------------------------------------------------------------------------------------

def _text(value) -> str:
    if isinstance(value, float):
        return repr(value)
    return str(value)


def write_csv(rows: Iterable[Row], path: str | Path) -> Path:
    """Write rows with the fixed column order COLUMNS (floats at full precision)."""
    path = Path(path)
    if path.parent != Path(""):
        path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(COLUMNS)
        for row in rows:
            writer.writerow([_text(row[c]) for c in COLUMNS])
    return path


def read_csv(path: str | Path) -> list[Row]:
    """Rows of a sweep CSV, numbers as float (impacts as int)."""
    with open(path, newline="") as fh:
        out = []
        for rec in csv.DictReader(fh):
            row: Row = {}
            for k, v in rec.items():
                row[k] = v if k == "direction" else (int(v) if k in INT_COLUMNS
                                                      else float(v))
            out.append(row)
    return out
