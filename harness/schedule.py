"""Jobs with dependencies on one pool of worker processes, the longest ready one first.

    graph = Graph()
    graph.add(Job("sweep a", run_sweep, (folder, "forward"), cost=3.5))
    graph.add(Job("figures", draw, (path,), cost=1.0, needs=("sweep a",), here=True))
    outcomes = graph.run(workers=2, done=lambda job, outcome: ...)

A job runs a top-level function with picklable arguments in a worker process (or, with
here=True, in this process: cheap work on results held here, such as writing files). A job
whose `needs` have all finished becomes ready; of the ready jobs the one with the largest
`cost` + `tail` (estimated seconds of its own and of the work that waits for it: the longest
chain through it) starts first whenever a worker is free, so long chains do not wait behind
short jobs at the end. `done(job, outcome)` is called in this process as each job
finishes, in the order they finish, and may add jobs (work found only then). A job whose
function raises, or whose worker process dies, has an outcome with its error, and every job
that needs it is not run (an outcome saying which job it waited for); the others go on.

With workers == 1 every job runs in this process, in the same order rules.
"""
from __future__ import annotations

import time
import traceback
from concurrent.futures import FIRST_COMPLETED, BrokenExecutor, wait
from contextlib import ExitStack
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

from harness.parallel import check_workers, process_pool


@dataclass
class Job:
    key: str                               # unique in its graph
    func: Callable[..., Any]
    args: tuple = ()
    cost: float = 1.0                      # estimated seconds: the longest ready one first
    needs: tuple[str, ...] = ()            # keys of jobs that must have finished
    here: bool = False                     # run in this process (not a worker)
    stage: str = ""                        # what it is part of, for the caller
    after: tuple[str, ...] = ()            # keys of jobs that must have finished, whether
                                           # they failed or not (one that is no job: none)
    tail: float = 0.0                      # estimated seconds of the work that waits for it


@dataclass
class Outcome:
    ok: bool
    value: Any = None
    error: Optional[str] = None            # "Type: message" of a failure
    detail: Optional[str] = None           # its traceback
    seconds: float = 0.0
    started: float = 0.0                   # perf_counter in this process
    finished: float = 0.0
    summary: str = ""                      # a failure's own summary, if its exception has one


def _call(func: Callable, args: tuple) -> tuple:
    """(ok, value or error, traceback, seconds, summary): a job's function, its exception
    caught (a traceback only for an exception that is not one of a stage that reports)."""
    started = time.perf_counter()
    try:
        return True, func(*args), None, time.perf_counter() - started, ""
    except Exception as exc:
        summary = getattr(exc, "summary", "")
        return (False, f"{type(exc).__name__}: {' '.join(str(exc).split())}",
                None if summary else traceback.format_exc(), time.perf_counter() - started,
                summary)


def outcome_of(result: tuple, started: float) -> Outcome:
    """The Outcome of a _call result that started at `started` (perf_counter)."""
    ok, value, detail, seconds, summary = result
    return Outcome(ok, value if ok else None, None if ok else value, detail, seconds, started,
                   time.perf_counter(), summary)


@dataclass
class Graph:
    jobs: dict[str, Job] = field(default_factory=dict)
    outcomes: dict[str, Outcome] = field(default_factory=dict)
    _told: set = field(default_factory=set, repr=False)    # skipped jobs already reported

    def add(self, job: Job) -> Job:
        if job.key in self.jobs:
            raise ValueError(f"job {job.key!r} added twice")
        self.jobs[job.key] = job
        return job

    def _ready(self, running: set) -> list[Job]:
        """Jobs not started whose needs have all finished, longest first; jobs whose needs
        failed get their outcome (not run) here."""
        ready = []
        for key, job in self.jobs.items():
            if key in self.outcomes or key in running:
                continue
            failed = [n for n in job.needs if n in self.outcomes and not self.outcomes[n].ok]
            missing = [n for n in job.needs if n not in self.jobs]
            if failed or missing:
                why = (f"not run: {failed[0]} failed" if failed
                       else f"not run: needs {missing[0]}, which is not a job")
                now = time.perf_counter()
                self.outcomes[key] = Outcome(False, error=why, started=now, finished=now)
                continue
            waiting = [n for n in job.after if n in self.jobs and n not in self.outcomes]
            if all(n in self.outcomes for n in job.needs) and not waiting:
                ready.append(job)
        return sorted(ready, key=lambda j: -(j.cost + j.tail))

    def run(self, workers: int = 1,
            done: Optional[Callable[[Job, Outcome], None]] = None) -> dict[str, Outcome]:
        """Run every job (module docstring); the outcomes by key."""
        check_workers(workers)
        report = done or (lambda job, outcome: None)
        if workers == 1:
            self._run_here(report)
        else:
            self._run_pool(workers, report)
        return self.outcomes

    def _finish(self, job: Job, result: tuple, started: float, report) -> None:
        outcome = outcome_of(result, started)
        self.outcomes[job.key] = outcome
        report(job, outcome)

    def _run_here(self, report) -> None:
        while True:
            ready = self._ready(set())
            self._report_skipped(report)
            if not ready:
                return
            job = ready[0]
            started = time.perf_counter()
            self._finish(job, _call(job.func, job.args), started, report)

    def _report_skipped(self, report) -> None:
        for key, outcome in list(self.outcomes.items()):
            if key not in self._told and not outcome.ok and outcome.error \
                    and outcome.error.startswith("not run:"):
                self._told.add(key)
                report(self.jobs[key], outcome)

    def _run_pool(self, workers: int, report) -> None:
        """The jobs on `workers` spawned processes; a pool broken by a dying worker is
        replaced, the jobs it was running failed, the others go on."""
        running: dict = {}                       # future -> (job, started)
        with ExitStack() as stack:
            pool = stack.enter_context(process_pool(workers))
            while True:
                ready = self._ready({job.key for job, _ in running.values()})
                self._report_skipped(report)
                here = [j for j in ready if j.here]
                if here:                         # cheap, on results held here: at once
                    job = here[0]
                    started = time.perf_counter()
                    self._finish(job, _call(job.func, job.args), started, report)
                    continue
                while ready and len(running) < workers:
                    job = ready.pop(0)
                    try:
                        future = pool.submit(_call, job.func, job.args)
                    except BrokenExecutor:
                        pool = stack.enter_context(process_pool(workers))
                        future = pool.submit(_call, job.func, job.args)
                    running[future] = (job, time.perf_counter())
                if not running:
                    return
                finished, _ = wait(list(running), return_when=FIRST_COMPLETED)
                for future in finished:
                    job, started = running.pop(future)
                    try:
                        result = future.result()
                    except Exception as exc:     # the worker process died
                        result = (False, f"worker process: {type(exc).__name__}: {exc}", None,
                                  time.perf_counter() - started, "")
                    self._finish(job, result, started, report)
