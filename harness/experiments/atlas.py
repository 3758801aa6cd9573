"""The operating atlas: the sweep both ways at every combination of design parameters.

    plan = plan_atlas(["load=50:400:8", "b_mm=0.04:0.12:3"], grid=Grid(df=20.0))
    for task, result in run_tasks(plan, fmu_path, plan.tasks(), workers=2):
        ...                                   # TaskResult: rows of one sweep, or the error

A varied quantity is any parameter or input of the model written as in a model file (SI, an
element such as kappa[1], or a unit suffix: b_mm, beta_deg, w_in_start_rpm; an indexed name
such as b_mm or k_twist sets every element), or a named combination (COMBINATIONS: `load`
sets tau_in and, in static balance with an equal split, tau_load1 = tau_load2 =
tau_in·r_a/(2 r_b)). Values are START:STOP:N, N evenly spaced values with both ends.

Each task is one sweep of one combination in one direction (experiments/sweep.py on the
engine), so a task's rows are those `crossgear sweep` gives for that case. Tasks run in this
process (workers = 1), on a local Dask cluster (workers = N) or on an existing one (scheduler
address); results come back as they finish, in any order, each identified by its task. A task
whose FMU fails returns its error (and the rows before it); a task whose worker dies is retried
once by Dask, then reported with its error. Writing the store: harness/output/atlas_store.py.
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Optional, Sequence

from dask.distributed import as_completed

from fmu_src import model_file
from harness import engine, fmi
from harness.cluster import dask_client, ship_fmu, worker_fmu
from harness.experiments.sweep import sweep_direction
from harness.protocol import DIRECTIONS, Grid, ProtocolError, check_direction

COMBINATIONS = {
    "load": "input torque tau_in [N.m]; tau_load1 = tau_load2 = tau_in r_a / (2 r_b)",
}


class AtlasError(ValueError):
    """An atlas setting that cannot be used; the message names it and what is allowed."""


# ---- what varies ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Vary:
    """One varied quantity: its name as written (a dimension of the atlas) and its values."""

    name: str
    values: tuple[float, ...]

    def settings(self, value: float, model: Mapping[str, Any]) -> dict:
        """FMU start values (SI) that set this quantity to `value` over the model's values."""
        if self.name == "load":
            share = value * model["r_a"] / (2.0 * model["r_b"])
            return _expand({"tau_in": value, "tau_load1": share, "tau_load2": share})
        return _expand({self.name: value}, broadcast=True)


def _expand(mapping: Mapping[str, Any], broadcast: bool = False) -> dict:
    """model_file.expand, with a scalar spread over every element of an indexed name."""
    if broadcast:
        mapping = {k: [v] * model_file.array_length(k) if model_file.array_length(k) else v
                   for k, v in mapping.items()}
    try:
        return model_file.expand(mapping, source="--vary")
    except model_file.ModelFileError as exc:
        raise AtlasError(str(exc)) from None


def parse_vary(text: str) -> Vary:
    """NAME=START:STOP:N -> Vary (N >= 1 evenly spaced values, both ends included)."""
    name, sep, spec = text.partition("=")
    name, parts = name.strip(), spec.split(":")
    if not sep or not name or len(parts) != 3:
        raise AtlasError(f"--vary {text!r}: expected NAME=START:STOP:N, e.g. b_mm=0.04:0.12:3")
    try:
        start, stop, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise AtlasError(f"--vary {text!r}: START and STOP must be numbers, N an integer") \
            from None
    if n < 1 or not (math.isfinite(start) and math.isfinite(stop)) or (n == 1 and start != stop):
        raise AtlasError(f"--vary {text!r}: N must be >= 1 (N = 1 needs START = STOP) and "
                         "START, STOP finite")
    values = tuple(start + (stop - start) * k / (n - 1) for k in range(n)) if n > 1 else (start,)
    return Vary(name, values)


# ---- the plan -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Task:
    """One sweep: the combination (index into each Vary's values) and the direction."""

    index: tuple[int, ...]
    direction: str
    settings: Mapping[str, Any]          # FMU start values: protocol, then the combination
    label: str                           # "b_mm = 0.08, load = 200, forward"


@dataclass(frozen=True)
class AtlasPlan:
    varies: tuple[Vary, ...]
    grid: Grid
    directions: tuple[str, ...]
    protocol: Mapping[str, Any]          # the study protocol's FMU values
    model: Mapping[str, Any]             # the model's values, by FMU name (SI)

    def tasks(self) -> list[Task]:
        out = []
        for index in itertools.product(*(range(len(v.values)) for v in self.varies)):
            values = [v.values[i] for v, i in zip(self.varies, index)]
            settings = dict(self.protocol)
            for v, value in zip(self.varies, values):
                settings.update(v.settings(value, self.model))
            named = ", ".join(f"{v.name} = {value:g}" for v, value in zip(self.varies, values))
            out += [Task(index, d, settings, f"{named}, {d}") for d in self.directions]
        return out

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v.values) for v in self.varies)


def plan_atlas(varies: Sequence[str], model: Mapping[str, Any], protocol: Mapping[str, Any],
               grid: Grid = Grid(), directions: Sequence[str] = DIRECTIONS) -> AtlasPlan:
    """The plan of an atlas: every combination of the --vary values, each swept in every
    direction, each value checked against the model's ranges before anything runs."""
    if not varies:
        raise AtlasError("no --vary: give at least one NAME=START:STOP:N")
    parsed = tuple(parse_vary(v) for v in varies)
    names = [v.name for v in parsed]
    if len(set(names)) != len(names):
        raise AtlasError(f"--vary: {names} names a quantity twice")
    for d in directions:
        check_direction(d)
    plan = AtlasPlan(parsed, grid, tuple(directions), dict(protocol), dict(model))
    driven = {"f_mesh", "stats_reset", "mesh_phase_source"}
    for v in parsed:
        for value in v.values:
            hit = driven & set(v.settings(value, model))
            if hit:
                raise AtlasError(f"--vary {v.name}: sets {sorted(hit)[0]}, which the sweep "
                                 "drives")
    for task in plan.tasks()[::len(plan.directions)]:     # each combination once
        try:
            model_file.expand(task.settings, base=model, source=task.label)
        except model_file.ModelFileError as exc:
            raise AtlasError(f"--vary: {exc}") from None
    return plan


# ---- running tasks ------------------------------------------------------------------------------

@dataclass
class TaskResult:
    rows: list = field(default_factory=list)
    error: Optional[str] = None
    seconds: float = 0.0


def run_task(fmu_path: str | Path, task: Task, grid: Grid) -> TaskResult:
    """One task in this process: its rows, or its error with the rows before it."""
    started = time.perf_counter()
    try:
        rows = sweep_direction(fmu_path, task.direction, grid.frequencies(), grid.settle,
                               grid.record, task.settings)
        return TaskResult(rows, None, time.perf_counter() - started)
    except engine.PartialResult as exc:
        return TaskResult(exc.done, f"{task.label}: {exc}", time.perf_counter() - started)
    except (fmi.FMUError, ValueError, ProtocolError) as exc:
        return TaskResult([], f"{task.label}: {exc}", time.perf_counter() - started)


def run_tasks(plan: AtlasPlan, fmu_path: str | Path, tasks: Sequence[Task], workers: int = 1,
              scheduler: Optional[str] = None,
              task_runner: Callable[..., TaskResult] = run_task
              ) -> Iterator[tuple[Task, TaskResult]]:
    """(task, result) for each of `tasks` as it finishes: in this process (workers = 1, no
    scheduler), on a local Dask cluster of `workers` processes, or on the cluster at
    `scheduler`. The FMU file is shipped to the workers."""
    if scheduler is None and workers == 1:
        with fmi.extracted(fmu_path) as folder:
            for task in tasks:
                yield task, _with_one_retry(task_runner, folder, task, plan.grid)
        return
    with dask_client(workers, scheduler) as client:
        shipped = ship_fmu(client, fmu_path)
        futures = {client.submit(_remote_task, shipped, task, plan.grid, task_runner,
                                 retries=1, pure=False): task
                   for task in tasks}
        for future in as_completed(futures):
            task = futures[future]
            try:
                yield task, future.result()
            except Exception as exc:                 # the worker died twice, or the runner bug
                yield task, TaskResult([], f"{task.label}: {type(exc).__name__}: {exc}")


def _with_one_retry(runner, folder, task, grid) -> TaskResult:
    try:
        return runner(folder, task, grid)
    except Exception:
        try:
            return runner(folder, task, grid)
        except Exception as exc:
            return TaskResult([], f"{task.label}: {type(exc).__name__}: {exc}")


def _remote_task(data: bytes, task: Task, grid: Grid, runner) -> TaskResult:
    return runner(worker_fmu(data), task, grid)
