"""The atlas store: DIR/atlas.zarr, an xarray Dataset written task by task, resumable.

    ds = build_atlas(plan, fmu_path, "out/atlas", workers=2)      # runs what is missing
    xarray.open_zarr("out/atlas/atlas.zarr")                      # dims: each varied name,
                                                                   # direction, f_mesh
One variable per sweep CSV column (experiments/sweep.py COLUMNS: Omega, rms_u1..7, std_u1..7,
x_rms1..7, Kd1..4, sep1..4, impacts1..4, mode0..5, back1..4, period, poincare_spread), with
units; the model, the protocol and the plan as attributes; `done` (1 once a task's sweep is
written) per combination and direction. The store is created with every chunk empty (one chunk
per task: one combination, one direction, all frequencies); each finished task writes its
chunk and then its `done` flag, so an interrupted atlas started again with the same arguments
runs only the tasks not done and ends with the same store as an uninterrupted run. A store made
by other arguments is refused, not overwritten.
"""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any, Callable, Optional

import dask.array as da
import numpy as np
import xarray as xr

from harness.experiments.atlas import AtlasPlan, Task, TaskResult, run_task, run_tasks
from harness.experiments.sweep import COLUMNS, INT_COLUMNS
from harness.jsondata import jsonable

STORE_NAME = "atlas.zarr"
VARIABLES = tuple(c for c in COLUMNS if c not in ("direction", "f_mesh"))
MISSING_INT = -1                     # an integer column of a task not (yet) computed
UNITS = {"Omega": "1", "period": "mesh periods (0: no period up to 8)", "poincare_spread": "1",
         **{f"rms_u{i}": "m" for i in range(1, 8)}, **{f"std_u{i}": "m" for i in range(1, 8)},
         **{f"x_rms{i}": "1 (delta / b_c)" for i in range(1, 8)},
         **{f"Kd{i}": "1" for i in range(1, 5)}, **{f"sep{i}": "1 (time share)" for i in range(1, 5)},
         **{f"impacts{i}": "1 (count)" for i in range(1, 5)},
         **{f"mode{m}": "1 (time share)" for m in range(6)},
         **{f"back{i}": "1 (time share)" for i in range(1, 5)}}


class StoreMismatch(ValueError):
    """DIR/atlas.zarr holds an atlas of other arguments."""


def describe(plan: AtlasPlan) -> dict:
    """The attributes that identify an atlas: equal ones resume, others are refused."""
    return jsonable({"varies": {v.name: list(v.values) for v in plan.varies},
                     "grid": {"f_min": plan.grid.f_min, "f_max": plan.grid.f_max,
                              "df": plan.grid.df, "settle": plan.grid.settle,
                              "record": plan.grid.record},
                     "directions": list(plan.directions), "protocol": dict(plan.protocol),
                     "model": dict(plan.model)})


def template(plan: AtlasPlan) -> xr.Dataset:
    """The empty atlas: every variable missing (NaN, or -1 for counts), chunked by task."""
    freqs = plan.grid.frequencies()
    dims = tuple(v.name for v in plan.varies) + ("direction", "f_mesh")
    shape = plan.shape + (len(plan.directions), len(freqs))
    chunks = (1,) * (len(shape) - 1) + (len(freqs),)
    data = {}
    for name in VARIABLES:
        integer = name in INT_COLUMNS
        fill = MISSING_INT if integer else np.nan
        data[name] = (dims, da.full(shape, fill, chunks=chunks,
                                    dtype=np.int64 if integer else np.float64),
                      {"units": UNITS[name]})
    data["done"] = (dims[:-1], da.zeros(shape[:-1], chunks=chunks[:-1], dtype=np.int8),
                    {"units": "1", "description": "1 once the task's sweep is written"})
    coords = {v.name: (v.name, np.array(v.values), {"description": "varied: as in a model "
                                                                   "file (unit suffix)"})
              for v in plan.varies}
    coords["direction"] = ("direction", np.array(plan.directions))
    coords["f_mesh"] = ("f_mesh", np.array(freqs), {"units": "Hz"})
    attrs = {k: json.dumps(v, sort_keys=True) for k, v in describe(plan).items()}
    attrs["title"] = "CrossGearTrain operating atlas: the sweep both ways at every combination"
    return xr.Dataset(data, coords=coords, attrs=attrs)


def open_or_create(plan: AtlasPlan, folder: str | Path) -> tuple[Path, set]:
    """The store's path and the (index, direction) of the tasks already done in it."""
    path = Path(folder) / STORE_NAME
    if not path.exists():
        # written aside and renamed: a run killed while creating leaves no half store
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_name(f"{STORE_NAME}.creating-{os.getpid()}")
        shutil.rmtree(partial, ignore_errors=True)
        template(plan).to_zarr(partial, compute=False, zarr_format=2, consolidated=True)
        partial.rename(path)
        return path, set()
    ds = xr.open_zarr(path)
    want = {k: json.dumps(v, sort_keys=True) for k, v in describe(plan).items()}
    differ = sorted(k for k, v in want.items() if ds.attrs.get(k) != v)
    if differ:
        raise StoreMismatch(f"{path} holds an atlas of other {', '.join(differ)}: give another "
                            "-o DIR, or remove it to start again")
    done = ds["done"].values
    return path, {(idx[:-1], plan.directions[idx[-1]])
                  for idx in zip(*np.nonzero(done)) for idx in [tuple(int(i) for i in idx)]}


def write_task(path: Path, plan: AtlasPlan, task: Task, result: TaskResult) -> None:
    """A finished task's sweep into its chunk, then its done flag (a partial sweep of a
    failing task is written, its flag stays 0, so a later run computes it again)."""
    n_f = len(plan.grid.frequencies())
    k = plan.directions.index(task.direction)
    region = {v.name: slice(i, i + 1) for v, i in zip(plan.varies, task.index)}
    region["direction"] = slice(k, k + 1)
    dims = tuple(region) + ("f_mesh",)
    order = {f: j for j, f in enumerate(plan.grid.frequencies())}   # rows come in sweep order
    data = {}
    for name in VARIABLES:
        integer = name in INT_COLUMNS
        values = np.full(n_f, MISSING_INT if integer else np.nan,
                         dtype=np.int64 if integer else np.float64)
        for row in result.rows:
            values[order[row["f_mesh"]]] = row[name]
        data[name] = (dims, values.reshape((1,) * (len(dims) - 1) + (n_f,)))
    xr.Dataset(data).to_zarr(path, region={**region, "f_mesh": slice(None)})
    if result.error is None:
        flag = np.ones((1,) * len(region), dtype=np.int8)
        xr.Dataset({"done": (tuple(region), flag)}).to_zarr(path, region=region)


def build_atlas(plan: AtlasPlan, fmu_path: str | Path, folder: str | Path, workers: int = 1,
                scheduler: Optional[str] = None,
                progress: Optional[Callable[[Task, TaskResult, int, int], None]] = None,
                task_runner=run_task) -> dict:
    """Run the tasks the store does not hold yet and write each as it finishes; returns
    {"store", "tasks", "skipped", "failed": [messages], "seconds": [per task]}."""
    path, done = open_or_create(plan, folder)
    tasks = plan.tasks()
    todo = [t for t in tasks if (t.index, t.direction) not in done]
    failed, seconds = [], []
    for n, (task, result) in enumerate(run_tasks(plan, fmu_path, todo, workers, scheduler,
                                                 task_runner), 1):
        write_task(path, plan, task, result)
        seconds.append(result.seconds)
        if result.error is not None:
            failed.append(result.error)
        if progress is not None:
            progress(task, result, n, len(todo))
    return {"store": path, "tasks": len(tasks), "skipped": len(tasks) - len(todo),
            "failed": failed, "seconds": seconds}


def load(folder: str | Path) -> xr.Dataset:
    """The atlas of DIR, loaded into memory."""
    return xr.open_zarr(Path(folder) / STORE_NAME).load()


def attribute(ds: xr.Dataset, key: str) -> Any:
    return json.loads(ds.attrs[key])
