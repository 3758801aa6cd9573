"""Dask for FMU runs: a client on a new local cluster or an existing one, the FMU shipped.

    with dask_client(workers=2, scheduler=None) as client:      # or scheduler="tcp://...:8786"
        fmu = ship_fmu(client, "out/CrossGearTrain.fmu")        # a future of the file's bytes
        future = client.submit(job, fmu, ...)                   # job calls worker_fmu(data)

The FMU file travels to every worker with the tasks (no shared file system needed); each
worker process extracts it once (keyed by its content) and fills its numba compile cache with
one instance and one step before the first task, so no task pays for compilation. Workers leave
without the interpreter's teardown, as every process that ran the FMU does
(harness/parallel.py). The project must be installed on the workers (`pip install -e .`).
"""
from __future__ import annotations

import hashlib
import tempfile
import time
import zipfile
from pathlib import Path
from typing import Optional

import dask
from dask.distributed import Client, Future, LocalCluster, WorkerPlugin

from harness import engine, fmi
from harness.parallel import leave_without_teardown_at_exit


class _LeaveWithoutTeardown(WorkerPlugin):
    """Dask workers run FMUs too: they leave without the interpreter's teardown
    (harness/parallel.py explains why)."""

    def setup(self, worker):
        leave_without_teardown_at_exit()


class dask_client:
    """A Dask client on a new local cluster or on the scheduler at an address."""

    def __init__(self, workers: int, scheduler: Optional[str]):
        self.workers, self.scheduler = workers, scheduler
        self.cluster = self.client = None

    def __enter__(self) -> Client:
        if self.scheduler is None:
            # the workers' statistical profiler samples every thread 100 times a second: off,
            # it costs the FMU's Python-heavy stepping a few per cent
            dask.config.set({"distributed.worker.profile.enabled": False})
            self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                        processes=True, dashboard_address=None)
            self.client = Client(self.cluster)
        else:
            self.client = Client(self.scheduler, timeout="20s")
        self.client.register_plugin(_LeaveWithoutTeardown(), name="crossgear-teardown")
        return self.client

    def __exit__(self, *exc) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


EXTRACTED: dict[str, Path] = {}          # per worker process: FMU digest -> extracted folder


def worker_fmu(data: bytes) -> Path:
    """The shipped FMU extracted once per worker process (keyed by its content)."""
    key = hashlib.sha256(data).hexdigest()
    if key not in EXTRACTED:
        folder = Path(tempfile.mkdtemp(prefix="crossgear-atlas-"))
        path = folder / "CrossGearTrain.fmu"
        path.write_bytes(data)
        with zipfile.ZipFile(path) as archive:
            archive.extractall(folder / "unzipped")
        EXTRACTED[key] = folder / "unzipped"
    return EXTRACTED[key]


def warm(data: bytes) -> float:
    """A short walk of the shipped FMU (two points, each with a window): every kernel the
    tasks use is compiled into the numba cache (or loaded from it) before the first task.
    Returns its seconds."""
    started = time.perf_counter()
    window = engine.Window(record=2, sampling=engine.Poincare(1))
    with fmi.instance(worker_fmu(data), {"mesh_phase_source": 0, "f_mesh": 1700.0},
                      echo=None) as inst:
        list(engine.walk(inst, engine.frequency_path([1700.0, 1710.0]), 2, window))
    return time.perf_counter() - started


def ship_fmu(client: Client, fmu_path: str | Path) -> Future:
    """The FMU's bytes on every worker (a future to pass to tasks), the workers warmed."""
    data = Path(fmu_path).read_bytes()
    shipped = client.scatter(data, broadcast=True)
    client.run(warm, data)
    return shipped
