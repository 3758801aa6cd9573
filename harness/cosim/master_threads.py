"""Which thread libcosim and ecos call the FMUs from: the calling thread, or their worker pools.

By default both masters step the FMUs in a pool of worker threads. libcosim's fixed-step
algorithm starts std::thread::hardware_concurrency() - 1 workers that poll their task queue
with sched_yield, and hands every doStep to them. ecos gives the doSteps to TBB's
parallel_for. The drivetrain's doSteps take 1-19 us each. For FMUs that small, each hand-off
(a futex wake, a context switch, the GIL moving to another thread) costs more than running the
steps side by side gains. On two cores the polling worker also takes the core the FMU calls
need. benchmarks/cosim_masters.py measures both ways side by side.

So `crossgear cosim` runs both masters on the calling thread unless --master-threads pool is
given. Neither Python API takes a thread count, so each is set where the master reads it:

- libcosim: the C++ API has fixed_step_algorithm(step, workerThreadCount), but the C API that
  libcosimpy loads does not take it. The pool's size is hardware_concurrency() - 1, read once,
  when the execution is created. A small library, compiled with gcc and loaded RTLD_GLOBAL
  before libcosimc.so, comes first in the symbol lookup and so takes the place of
  std::thread::hardware_concurrency(). It answers 1 while `calling_thread_libcosim()` is
  active, so the pool gets no worker and runs each task at once on the caller. Outside that
  block it answers what libstdc++ does (get_nprocs()).
- ecos: TBB's documented control, a tbb::global_control(max_allowed_parallelism, 1) held for
  the run. It is created through libtbb's exported r1::create, and its value read back.

Each block yields an Outcome that says whether the calling thread was had, and if not why
not. The run records it (cosim.json "fmu_calls_on"), so a run that fell back to the pool says
so instead of passing for one that did not.
"""
from __future__ import annotations

import contextlib
import ctypes
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Optional

CALLING, POOL = "calling", "pool"
CHOICES = (CALLING, POOL)
DEFAULT = CALLING

# std::thread::hardware_concurrency(), as libstdc++ computes it, unless a count is forced;
# the forced answers are counted, so a caller knows libcosim asked this library and not another
_SHIM_SOURCE = r"""
#include <sys/sysinfo.h>
static unsigned forced_count = 0, forced_answers = 0;
void crossgear_force_hardware_concurrency(unsigned n) { forced_count = n; forced_answers = 0; }
unsigned crossgear_forced_answers(void) { return forced_answers; }
unsigned _ZNSt6thread20hardware_concurrencyEv(void) {
    if (forced_count) {
        forced_answers++;
        return forced_count;
    }
    int n = get_nprocs();
    return n < 0 ? 0 : (unsigned)n;
}
"""
_shim: Optional[ctypes.CDLL] = None
_shim_problem: Optional[str] = None   # why there is no shim, once known


def check_choice(threads: str, master: Optional[str] = None) -> str:
    """`threads` if it is a choice (and one `master` has); ValueError naming the choices."""
    if threads not in CHOICES:
        raise ValueError(f"master threads {threads!r}: choose {' or '.join(CHOICES)}")
    if master == "fmpy" and threads != CALLING:
        raise ValueError(f"master threads {threads!r}: the fmpy loop has no worker threads; "
                         "a pool applies to libcosim and ecos")
    return threads


def libcosim_loaded() -> bool:
    """Whether libcosimpy has loaded libcosimc.so already (then the shim comes too late).
    libcosimpy loads it at its first call into libcosim, not at import."""
    internal = sys.modules.get("libcosimpy._internal")
    return internal is not None and getattr(internal, "__lib", None) is not None


def load_shim() -> Optional[str]:
    """Load the hardware_concurrency library, once, before libcosimpy loads libcosimc.so.
    None when it is in place; else why not (no gcc, libcosim loaded first), and the pool runs
    as libcosim makes it."""
    global _shim, _shim_problem
    if _shim is not None or _shim_problem is not None:
        return _shim_problem
    if libcosim_loaded():
        _shim_problem = ("libcosimc.so was loaded before CrossGearTrain's hardware_concurrency "
                         "library: call libcosim after harness.cosim.master_threads.load_shim()")
        return _shim_problem
    with tempfile.TemporaryDirectory(prefix="crossgear-threads-") as tmp:
        source, library = Path(tmp) / "concurrency.c", Path(tmp) / "concurrency.so"
        source.write_text(_SHIM_SOURCE)
        try:
            done = subprocess.run(["gcc", "-O2", "-fPIC", "-shared", "-o", str(library),
                                   str(source)], capture_output=True, text=True, timeout=60)
        except (OSError, subprocess.TimeoutExpired) as exc:
            _shim_problem = f"gcc could not build the hardware_concurrency library ({exc})"
            return _shim_problem
        if done.returncode != 0:
            _shim_problem = f"gcc failed on the hardware_concurrency library: {done.stderr[-400:]}"
            return _shim_problem
        # the mapping outlives the file: the folder can go
        _shim = ctypes.CDLL(str(library), mode=ctypes.RTLD_GLOBAL)
    _shim.crossgear_force_hardware_concurrency.argtypes = [ctypes.c_uint]
    _shim.crossgear_forced_answers.restype = ctypes.c_uint
    return None


def import_libcosimpy():
    """libcosimpy's modules, with the shim loaded first (libcosimpy loads libcosimc.so at its
    first call, so the shim must come before any call into libcosim, not only the import)."""
    load_shim()
    from libcosimpy import CosimEnums, CosimExecution, CosimLogging, CosimObserver
    return CosimExecution, CosimEnums, CosimLogging, CosimObserver


@dataclass
class Outcome:
    """Where the master's FMU calls went: `problem` is None when the choice was had, else why
    not (known when the block ends)."""
    threads: str
    problem: Optional[str] = None

    def describe(self, master_pool: str) -> str:
        if self.threads == POOL:
            return master_pool
        if self.problem is None:
            return "the calling thread"
        return f"{master_pool} ({self.problem})"


@contextlib.contextmanager
def calling_thread_libcosim(threads: str) -> Iterator[Outcome]:
    """Around creating a libcosim execution: with CALLING its pool gets no worker."""
    outcome = Outcome(check_choice(threads))
    if threads == POOL:
        yield outcome
        return
    outcome.problem = load_shim()
    if outcome.problem is not None:
        yield outcome
        return
    _shim.crossgear_force_hardware_concurrency(1)
    try:
        yield outcome
    finally:
        asked = _shim.crossgear_forced_answers()
        _shim.crossgear_force_hardware_concurrency(0)
    if asked == 0:
        outcome.problem = ("libcosim did not ask CrossGearTrain's library for "
                           "hardware_concurrency: its pool has its own size")


class _GlobalControl(ctypes.Structure):
    # tbb::detail::d1::global_control (oneTBB 2021): value, reserved, parameter
    _fields_ = [("value", ctypes.c_size_t), ("reserved", ctypes.c_ssize_t),
                ("parameter", ctypes.c_int)]


_MAX_ALLOWED_PARALLELISM = 0
_TBB_CREATE = "_ZN3tbb6detail2r16createERNS0_2d114global_controlE"
_TBB_DESTROY = "_ZN3tbb6detail2r17destroyERNS0_2d114global_controlE"
_TBB_ACTIVE_VALUE = "_ZN3tbb6detail2r127global_control_active_valueEi"


@contextlib.contextmanager
def calling_thread_tbb(threads: str) -> Iterator[Outcome]:
    """Around an ecos run: with CALLING, TBB's parallelism is limited to the calling thread."""
    outcome = Outcome(check_choice(threads))
    if threads == POOL:
        yield outcome
        return
    try:
        tbb = ctypes.CDLL("libtbb.so.12")
        create, destroy = getattr(tbb, _TBB_CREATE), getattr(tbb, _TBB_DESTROY)
        active_value = getattr(tbb, _TBB_ACTIVE_VALUE)
    except (OSError, AttributeError) as exc:
        outcome.problem = f"libtbb.so.12 offers no global_control ({exc})"
        yield outcome
        return
    active_value.restype, active_value.argtypes = ctypes.c_size_t, [ctypes.c_int]
    control = _GlobalControl(1, 0, _MAX_ALLOWED_PARALLELISM)
    create(ctypes.byref(control))
    try:
        got = active_value(_MAX_ALLOWED_PARALLELISM)
        if got != 1:
            outcome.problem = f"TBB's max_allowed_parallelism is {got}, not 1"
        yield outcome
    finally:
        destroy(ctypes.byref(control))
