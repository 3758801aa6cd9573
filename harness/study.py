"""Parameter studies (SPEC §6): every case of a study swept forward and backward.

    plan = StudyPlan("backlash", "half backlash b (mm)", (0.04, 0.08),
                     ({"b[1]": 4e-5, ...}, {"b[1]": 8e-5, ...}))
    result = run_study(plan, "out/CrossGearTrain.fmu", Grid(), workers=2)
    write_study(result, "studies")      # studies/backlash/{case1.csv, ..., summary.json, *.png}

One FMU (the baseline model) serves every case: a case's values are passed as start values
(harness.sweep's start_values), so no case needs a build of its own. Each job is one
(case, direction) sweep through harness.sweep.sweep in one FMU instance with continuation;
with workers > 1 the jobs run in spawned worker processes (concurrent.futures). A failing job
is recorded with its case, direction, frequency and message; the other jobs' results are kept.

The harness does not import fmu_src: a StudyPlan holds FMU names and SI values only. Reading
models/studies.toml (fmu_src.model_file.load_studies) is the CLI's business (study_cli.py).
"""
from __future__ import annotations

import json
import math
import time
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence

from harness.jsondata import jsonable
from harness import analysis
from harness import fmu
from harness import sweep as sw

SUMMARY_SCHEMA = 1
SUMMARY_NAME = "summary.json"


@dataclass(frozen=True)
class StudyPlan:
    """What to sweep: a study's cases as FMU start values, with their legend values."""

    name: str
    label: str                                  # studied quantity and unit, for legends
    values: tuple[float, ...]                   # per case, in the label's unit
    cases: tuple[Mapping[str, Any], ...]        # per case {FMU name: SI value}

    def __post_init__(self):
        if not self.cases:
            raise ValueError(f"study {self.name!r}: no cases")
        if self.values and len(self.values) != len(self.cases):
            raise ValueError(f"study {self.name!r}: {len(self.values)} values for "
                             f"{len(self.cases)} cases")

    def value(self, index: int) -> Optional[float]:
        return self.values[index] if self.values else None


@dataclass(frozen=True)
class Grid:
    """The sweep protocol: frequencies [Hz] and windows [mesh periods] per point."""

    f_min: float = sw.F_MIN
    f_max: float = sw.F_MAX
    df: float = sw.DF
    settle: int = sw.SETTLE
    record: int = sw.RECORD

    def frequencies(self) -> list[float]:
        return sw.frequencies(self.f_min, self.f_max, self.df)


@dataclass
class CaseResult:
    index: int                                  # 0-based case index
    value: Optional[float]
    start_values: dict
    rows: dict = field(default_factory=dict)    # direction -> rows (sweep order)
    seconds: dict = field(default_factory=dict)  # direction -> wall time of the job [s]
    errors: dict = field(default_factory=dict)  # direction -> message

    def all_rows(self) -> list[dict]:
        return [r for d in sw.DIRECTIONS for r in self.rows.get(d, [])]


@dataclass
class StudyResult:
    plan: StudyPlan
    grid: Grid
    cases: list[CaseResult]
    wall_seconds: float
    workers: int

    @property
    def errors(self) -> list[str]:
        return [f"study {self.plan.name} case {c.index + 1} ({_value_text(self.plan, c)}): "
                f"{msg}" for c in self.cases for msg in c.errors.values()]


def _value_text(plan: StudyPlan, case: CaseResult) -> str:
    return f"{plan.label} = {case.value:g}" if case.value is not None else "no value"


# ---- jobs -----------------------------------------------------------------------------------

def _sweep_job(folder, direction: str, freqs: Sequence[float], settle: int, record: int,
               start_values: Mapping[str, Any], report=None):
    """One (case, direction) sweep: (rows, seconds, error message or None); never raises for
    a failing FMU (the rows before the failure are kept)."""
    started = time.perf_counter()
    try:
        rows = sw.sweep(folder, direction, freqs, settle, record, start_values, report)
        return rows, time.perf_counter() - started, None
    except sw.SweepError as exc:
        return exc.rows, time.perf_counter() - started, str(exc)
    except (fmu.FMUError, ValueError) as exc:   # e.g. a start value the FMU refuses
        return [], time.perf_counter() - started, f"{direction} sweep failed: {exc}"


def _worker_job(folder: str, direction: str, freqs, settle, record, start_values, queue,
                job_id: int):
    """_sweep_job in a worker process; progress goes to the parent through `queue`."""
    report = None
    if queue is not None:
        def report(i, n, row):
            queue.put((job_id, row["f_mesh"]))
    return _sweep_job(folder, direction, freqs, settle, record, start_values, report)


Progress = Callable[[int, int, str], None]   # (points done, points total, description)


def run_studies(plans: Sequence[StudyPlan], fmu_path: str | Path, grid: Grid = Grid(),
                workers: int = 1, progress: Optional[Progress] = None) -> list[StudyResult]:
    """Run every (study, case, direction) job, `workers` at a time; results per study.

    The FMU is extracted once and every job reads the same folder. Jobs are spread over the
    whole list of studies, so `study all` keeps every worker busy to the end.
    """
    if int(workers) != workers or workers < 1:
        raise ValueError(f"workers = {workers!r}: must be an integer >= 1")
    freqs = grid.frequencies()
    path = Path(fmu_path)
    if path.is_dir():
        return _run_in(plans, path, grid, freqs, workers, progress)
    with fmu.extracted(path) as folder:
        return _run_in(plans, folder, grid, freqs, workers, progress)


def run_study(plan: StudyPlan, fmu_path: str | Path, grid: Grid = Grid(), workers: int = 1,
              progress: Optional[Progress] = None) -> StudyResult:
    """run_studies for one study."""
    return run_studies([plan], fmu_path, grid, workers, progress)[0]


def _run_in(plans, folder: Path, grid: Grid, freqs, workers, progress) -> list[StudyResult]:
    started = time.perf_counter()
    results = [StudyResult(p, grid, [CaseResult(i, p.value(i), dict(c))
                                     for i, c in enumerate(p.cases)], 0.0, workers)
               for p in plans]
    jobs = [(s, c, d) for s, res in enumerate(results) for c in range(len(res.cases))
            for d in sw.DIRECTIONS]
    total = len(jobs) * len(freqs)
    done = 0

    def describe(s, c, d):
        return f"{results[s].plan.name} case {c + 1} {d}"

    def store(job, outcome):
        s, c, d = job
        rows, seconds, error = outcome
        case = results[s].cases[c]
        case.rows[d], case.seconds[d] = rows, seconds
        if error is not None:
            case.errors[d] = error

    if workers == 1:
        for job in jobs:
            s, c, d = job

            def report(i, n, row, job=job):
                nonlocal done
                done += 1
                if progress is not None:
                    progress(done, total, f"{describe(*job)} {row['f_mesh']:g} Hz")
            store(job, _sweep_job(folder, d, freqs, grid.settle, grid.record,
                                  results[s].cases[c].start_values, report))
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor
        context = multiprocessing.get_context("spawn")   # never fork a process that ran an FMU
        with context.Manager() as manager, ProcessPoolExecutor(
                max_workers=min(workers, len(jobs)), mp_context=context,
                initializer=fmu.leave_without_teardown_at_exit) as pool:
            queue = manager.Queue() if progress is not None else None
            futures = {pool.submit(_worker_job, str(folder), d, freqs, grid.settle, grid.record,
                                   results[s].cases[c].start_values, queue, n): (s, c, d)
                       for n, (s, c, d) in enumerate(jobs)}
            pending = set(futures)
            while pending:
                finished, pending = wait(pending, timeout=0.25, return_when=FIRST_COMPLETED)
                done = _drain(queue, jobs, describe, done, total, progress)
                for fut in finished:
                    job = futures[fut]
                    try:
                        store(job, fut.result())
                    except Exception as exc:   # a worker died: keep the others' results
                        store(job, ([], math.nan, f"{job[2]} sweep failed: worker process: "
                                                  f"{type(exc).__name__}: {exc}"))
            _drain(queue, jobs, describe, done, total, progress)
    wall = time.perf_counter() - started
    for res in results:
        res.wall_seconds = wall
    return results


def _drain(queue, jobs, describe, done, total, progress) -> int:
    if queue is None:
        return done
    import queue as queue_module
    while True:
        try:
            job_id, f = queue.get_nowait()
        except queue_module.Empty:
            return done
        done += 1
        progress(done, total, f"{describe(*jobs[job_id])} {f:g} Hz")


# ---- files ----------------------------------------------------------------------------------

def case_csv_name(index: int) -> str:
    return f"case{index + 1}.csv"


def summary(result: StudyResult) -> dict:
    """The JSON summary of a study: per case the features of both directions' curves."""
    plan, grid = result.plan, result.grid
    cases = []
    for case in result.cases:
        fw, bw = case.rows.get("forward", []), case.rows.get("backward", [])
        cases.append({
            "case": case.index + 1,
            "value": case.value,
            "start_values": case.start_values,
            "csv": case_csv_name(case.index),
            "seconds": case.seconds,
            "errors": case.errors,
            "curves": analysis.curve_summary(fw, bw),
        })
    return jsonable({
        "schema": SUMMARY_SCHEMA,
        "study": plan.name,
        "label": plan.label,
        "values": list(plan.values),
        "grid": {"f_min": grid.f_min, "f_max": grid.f_max, "df": grid.df,
                 "settle": grid.settle, "record": grid.record, "b_c": sw.B_C},
        "workers": result.workers,
        "wall_seconds": result.wall_seconds,
        "cases": cases,
    })


def write_study(result: StudyResult, out_dir: str | Path, figures: bool = True) -> Path:
    """Write DIR/<study>/: case<N>.csv (both directions), summary.json and the figures."""
    folder = Path(out_dir) / result.plan.name
    folder.mkdir(parents=True, exist_ok=True)
    for case in result.cases:
        sw.write_csv(case.all_rows(), folder / case_csv_name(case.index))
    with open(folder / SUMMARY_NAME, "w") as fh:
        json.dump(summary(result), fh, indent=1, allow_nan=False)
        fh.write("\n")
    if figures:
        from harness import plots
        plots.study_figures(result.plan.name, result.plan.label,
                            [(c.value, c.all_rows()) for c in result.cases], folder)
    return folder
