"""Worker processes for FMU runs: the one process pool every experiment uses.

    with process_pool(2) as pool:
        futures = [pool.submit(job, ...) for ...]

Workers are spawned, never forked: a forked copy of a process that has loaded an FMU shares
its loaded library and numba state, which pythonfmu does not survive. Each worker leaves at
exit without the interpreter's teardown (leave_without_teardown_at_exit), because pythonfmu
0.7 can leave the heap damaged in a process whose FMU instances ran the compiled core
(fmu_src/slave_template.py, _ALIVE) and the teardown then aborts the process ("corrupted
double-linked list") after all its work is done. A worker's results are already sent to its
parent by then.
"""
from __future__ import annotations

import atexit
import multiprocessing
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from typing import Iterator


def leave_without_teardown_at_exit() -> None:
    """Initializer for worker processes that run FMUs: at exit, leave at once."""
    atexit.register(_leave)


def _leave() -> None:
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def check_workers(workers) -> int:
    if isinstance(workers, bool) or int(workers) != workers or workers < 1:
        raise ValueError(f"workers = {workers!r}: must be an integer >= 1")
    return int(workers)


@contextmanager
def process_pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """A pool of `workers` spawned processes that leave without teardown."""
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=check_workers(workers), mp_context=context,
                             initializer=leave_without_teardown_at_exit) as pool:
        yield pool


def manager():
    """A spawned multiprocessing Manager (for progress queues shared with workers)."""
    return multiprocessing.get_context("spawn").Manager()
