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

import atexit
import hashlib
import shutil
import tempfile
import time
import zipfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator, Optional

import dask
from dask.distributed import Client, Future, LocalCluster, WorkerPlugin

from harness import engine, fmi
from harness.parallel import leave_without_teardown_at_exit


class _LeaveWithoutTeardown(WorkerPlugin):
    """Dask workers run FMUs too: they leave without the interpreter's teardown
    (harness/parallel.py explains why)."""

    def setup(self, worker):
        leave_without_teardown_at_exit()


@contextmanager
def dask_client(workers: int, scheduler: Optional[str]) -> Iterator[Client]:
    """A Dask client on a new local cluster of `workers` processes, or on the scheduler at
    an address; closed (and the local cluster stopped) when the block ends."""
    cluster = None
    if scheduler is None:
        # the workers' statistical profiler samples every thread 100 times a second: off,
        # it costs the FMU's Python-heavy stepping a few per cent
        with dask.config.set({"distributed.worker.profile.enabled": False}):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None)
    try:
        client = Client(cluster if cluster is not None else scheduler, timeout="20s")
        try:
            client.register_plugin(_LeaveWithoutTeardown(), name="crossgear-teardown")
            yield client
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


EXTRACTED: dict[str, Path] = {}          # per worker process: FMU digest -> extracted folder


def worker_fmu(data: bytes) -> Path:
    """The shipped FMU extracted once per worker process (keyed by its content)."""
    key = hashlib.sha256(data).hexdigest()
    if key not in EXTRACTED:
        folder = Path(tempfile.mkdtemp(prefix="crossgear-worker-fmu-"))
        atexit.register(shutil.rmtree, folder, True)    # runs before the teardown-less exit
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
