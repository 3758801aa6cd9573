"""Parameter studies (docs/model.md §6): every case of a study swept forward and backward.

    grid, plans, _ = load_protocol(names=["backlash"])
    results = run_studies(plans, "out/CrossGearTrain.fmu", grid, workers=2)
    results[0].cases[0].rows["forward"]          # the sweep rows of case 1, forward
    # (frozen StudyResult of frozen CaseResult, built once every sweep is in)

One FMU (the baseline model) serves every case: a case's values are passed as start values,
so no case needs a build of its own. Each job is one (case, direction) sweep
(experiments/sweep.py sweep_direction: one instance, continuation); with workers > 1 the jobs
run in worker processes. A failing job is recorded with its case, direction, frequency and
message; the other jobs' results are kept. Files and figures: harness/output/study_files.py.
"""
from __future__ import annotations

import math
import queue as queue_module
import time
from concurrent.futures import FIRST_COMPLETED, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Optional, Sequence

from dask.distributed import as_completed

from harness import engine, fmi
from harness.cluster import dask_client, ship_fmu, worker_fmu
from harness.experiments.sweep import sweep_direction
from harness.parallel import check_workers, manager, process_pool
from harness.protocol import DIRECTIONS, Grid, StudyPlan


RUN, COPIED, RESUMED = "run", "copied", "resumed"


@dataclass(frozen=True)
class CaseResult:
    """One case of a study: its sweeps by direction, in the order they finished."""

    index: int                                  # 0-based case index
    value: Optional[float]
    start_values: dict
    rows: dict = field(default_factory=dict)    # direction -> rows (sweep order)
    seconds: dict = field(default_factory=dict)  # direction -> wall time of the job [s]
    errors: dict = field(default_factory=dict)  # direction -> message
    # direction -> where its rows come from: RUN (swept now), COPIED (the rows of an
    # identical case swept now) or RESUMED (read back from an interrupted run)
    origin: dict = field(default_factory=dict)

    def all_rows(self) -> list[dict]:
        return [r for d in DIRECTIONS for r in self.rows.get(d, [])]


# direction -> (rows, seconds, error message or None, origin or None), as the jobs finished
Outcomes = Mapping[str, tuple]


def case_result(index: int, value: Optional[float], start_values: Mapping,
                outcomes: Outcomes) -> CaseResult:
    """The case from its sweeps' outcomes (the dicts keep the order the outcomes came in,
    which summary.json's seconds and errors follow)."""
    return CaseResult(
        index, value, dict(start_values),
        rows={d: list(o[0]) for d, o in outcomes.items()},
        seconds={d: o[1] for d, o in outcomes.items()},
        errors={d: o[2] for d, o in outcomes.items() if o[2] is not None},
        origin={d: o[3] for d, o in outcomes.items() if o[3] is not None})


@dataclass(frozen=True)
class StudyResult:
    plan: StudyPlan
    grid: Grid
    cases: tuple[CaseResult, ...]
    wall_seconds: float
    workers: int

    @property
    def errors(self) -> list[str]:
        return [f"study {self.plan.name} case {c.index + 1} ({_value_text(self.plan, c)}): "
                f"{msg}" for c in self.cases for msg in c.errors.values()]


def _value_text(plan: StudyPlan, case: CaseResult) -> str:
    return f"{plan.label} = {case.value:g}" if case.value is not None else "no value"


OnStudyPoint = Callable[[int, int, str], None]   # (points done, points total, description)


# ---- jobs -----------------------------------------------------------------------------------

def sweep_job(folder, direction: str, freqs: Sequence[float], settle: int, record: int,
               start_values: Mapping, report=None):
    """One (case, direction) sweep: (rows, seconds, error message or None); never raises for
    a failing FMU (the rows before the failure are kept)."""
    started = time.perf_counter()
    try:
        rows = sweep_direction(folder, direction, freqs, settle, record, start_values, report)
        return rows, time.perf_counter() - started, None
    except engine.PartialResult as exc:
        return exc.done, time.perf_counter() - started, str(exc)
    except (fmi.FMUError, ValueError) as exc:   # e.g. a start value the FMU refuses
        return [], time.perf_counter() - started, f"{direction} sweep failed: {exc}"


def _worker_job(folder: str, direction: str, freqs, settle, record, start_values, queue,
                job_id: int):
    """_sweep_job in a worker process; progress goes to the parent through `queue`."""
    report = None if queue is None else (lambda i, n, row: queue.put((job_id, row["f_mesh"])))
    return sweep_job(folder, direction, freqs, settle, record, start_values, report)


# ---- runs -----------------------------------------------------------------------------------

JobKey = tuple[str, int, str]        # (study name, 0-based case index, direction)
Finished = Mapping[JobKey, tuple]      # job -> (rows, seconds) computed before
OnJob = Callable[[JobKey, list, float], None]   # a job finished without error


def run_studies(plans: Sequence[StudyPlan], fmu_path: str | Path, grid: Grid = Grid(),
                workers: int = 1, progress: Optional[OnStudyPoint] = None,
                scheduler: Optional[str] = None, finished: Optional[Finished] = None,
                on_job: Optional[OnJob] = None) -> list[StudyResult]:
    """Run every (study, case, direction) job, `workers` at a time (or on the Dask cluster at
    `scheduler`, the FMU file shipped to its workers); results per study.

    The FMU is extracted once and every job reads the same folder. Jobs are spread over the
    whole list of studies, so `study all` keeps every worker busy to the end. Jobs in
    `finished` are taken as they are, not run again (a resumed study); on_job(key, rows,
    seconds) is called as each job finishes without error (to keep it).
    """
    check_workers(workers)
    path = Path(fmu_path)
    jobs = _Jobs(plans, grid, workers, progress, finished or {}, on_job)
    if scheduler is not None:
        if not path.is_file():
            raise ValueError(f"{path}: a cluster run needs the .fmu file, not a folder")
        return _timed(jobs, _run_on_cluster, path, grid, scheduler)
    runner = _run_serial if workers == 1 else _run_parallel
    if path.is_dir():
        return _timed(jobs, runner, path, grid, workers)
    with fmi.extracted(path) as folder:
        return _timed(jobs, runner, folder, grid, workers)


def run_study(plan: StudyPlan, fmu_path: str | Path, grid: Grid = Grid(), workers: int = 1,
              progress: Optional[OnStudyPoint] = None) -> StudyResult:
    """run_studies for one study."""
    return run_studies([plan], fmu_path, grid, workers, progress)[0]


class _Jobs:
    """The (study, case, direction) jobs of a run, their outcomes and the progress count."""

    def __init__(self, plans, grid: Grid, workers: int, progress: Optional[OnStudyPoint],
                 finished: Finished, on_job: Optional[OnJob]):
        self.plans, self.grid, self.workers = list(plans), grid, workers
        # (study, case) -> Outcomes, filled as the jobs finish
        self.outcomes: dict = {(s, c): {} for s, p in enumerate(self.plans)
                               for c in range(len(p.cases))}
        every = [(s, c, d) for s, c in self.outcomes for d in DIRECTIONS]
        self.freqs = grid.frequencies()
        self.total = len(every) * len(self.freqs)
        self.done = 0
        self.progress, self.on_job = progress, on_job
        self.jobs = []                  # the jobs to run; the finished ones are stored now
        # a case that sweeps the same values as another (the baseline in four studies) is
        # swept once: its job's rows are stored for each (the same computation, the same bits)
        self.copies: dict = {}          # job to run -> the jobs that take its rows
        first: dict = {}
        for job in every:
            kept = finished.get(self.key(job))
            if kept is not None:
                self.store(job, (list(kept[0]), kept[1], None), keep=False)
                self.done += len(self.freqs)
                continue
            identity = (tuple(sorted((k, repr(v)) for k, v in self.start_values(job).items())),
                        job[2])
            if identity in first:
                self.copies[first[identity]].append(job)
            else:
                first[identity] = job
                self.copies[job] = []
                self.jobs.append(job)

    def key(self, job) -> JobKey:
        s, c, d = job
        return (self.plans[s].name, c, d)

    def start_values(self, job) -> dict:
        s, c, _ = job
        return dict(self.plans[s].cases[c])

    def tick(self, job, f: float) -> None:
        self.done += 1
        if self.progress is not None:
            s, c, d = job
            self.progress(self.done, self.total,
                          f"{self.plans[s].name} case {c + 1} {d} {f:g} Hz")

    def store(self, job, outcome, keep: bool = True) -> None:
        """A job's (rows, seconds, error), and the same for the jobs that take its rows."""
        for target in [job] + (self.copies.get(job, []) if keep else []):
            s, c, d = target
            rows, seconds, error = outcome
            origin = RESUMED if not keep else (RUN if target is job else COPIED)
            self.outcomes[(s, c)][d] = (list(rows), seconds, error, origin)
            if error is None and keep and self.on_job is not None:
                self.on_job(self.key(target), rows, seconds)
            if target is not job:
                self.done += len(self.freqs)

    def results(self, wall_seconds: float) -> list[StudyResult]:
        """Every study's result from the outcomes stored."""
        return [StudyResult(plan, self.grid, tuple(
                    case_result(c, plan.value(c), values, self.outcomes[(s, c)])
                    for c, values in enumerate(plan.cases)), wall_seconds, self.workers)
                for s, plan in enumerate(self.plans)]


def _timed(jobs: _Jobs, runner, *args) -> list[StudyResult]:
    started = time.perf_counter()
    if jobs.jobs:                            # nothing to run when every job was finished
        runner(jobs, *args)
    return jobs.results(time.perf_counter() - started)


def _run_serial(jobs: _Jobs, folder: Path, grid: Grid, workers: int) -> None:
    for job in jobs.jobs:
        jobs.store(job, sweep_job(folder, job[2], jobs.freqs, grid.settle, grid.record,
                                   jobs.start_values(job),
                                   lambda i, n, row, job=job: jobs.tick(job, row["f_mesh"])))


def _run_on_cluster(jobs: _Jobs, fmu_file: Path, grid: Grid, scheduler: str) -> None:
    """Every job on the Dask cluster; progress by finished job (its points at once)."""
    with dask_client(1, scheduler) as client:
        shipped = ship_fmu(client, fmu_file)
        futures = {client.submit(_cluster_job, shipped, job[2], jobs.freqs, grid.settle,
                                 grid.record, jobs.start_values(job), retries=1,
                                 pure=False): job for job in jobs.jobs}
        for future in as_completed(futures):
            job = futures[future]
            try:
                jobs.store(job, future.result())
            except Exception as exc:        # the worker died twice: keep the others' results
                jobs.store(job, ([], math.nan, f"{job[2]} sweep failed: worker: "
                                               f"{type(exc).__name__}: {exc}"))
            for f in jobs.freqs:
                jobs.tick(job, f)


def _cluster_job(data: bytes, direction: str, freqs, settle, record, start_values):
    return sweep_job(worker_fmu(data), direction, freqs, settle, record, start_values)


def _run_parallel(jobs: _Jobs, folder: Path, grid: Grid, workers: int) -> None:
    with manager() as shared, process_pool(min(workers, len(jobs.jobs))) as pool:
        queue = shared.Queue() if jobs.progress is not None else None
        futures = {pool.submit(_worker_job, str(folder), job[2], jobs.freqs, grid.settle,
                               grid.record, jobs.start_values(job), queue, n): job
                   for n, job in enumerate(jobs.jobs)}
        pending = set(futures)
        while pending:
            finished, pending = wait(pending, timeout=0.25, return_when=FIRST_COMPLETED)
            _drain(queue, jobs)
            for fut in finished:
                job = futures[fut]
                try:
                    jobs.store(job, fut.result())
                except Exception as exc:   # a worker died: keep the others' results
                    jobs.store(job, ([], math.nan, f"{job[2]} sweep failed: worker process: "
                                                   f"{type(exc).__name__}: {exc}"))
        _drain(queue, jobs)


def _drain(queue, jobs: _Jobs) -> None:
    if queue is None:
        return
    while True:
        try:
            job_id, f = queue.get_nowait()
        except queue_module.Empty:
            return
        jobs.tick(jobs.jobs[job_id], f)
