"""Ways around two faults of pythonfmu 0.7.0's wrapper, shared by every FMU this project builds.

Shipped in every pythonfmu FMU this project builds (CrossGearTrain and the components) as
resources/pythonfmu_fixes.py, loaded once per process under a fixed name; each slave calls
install() when it is instantiated and keep_thread_state() at the top of its every-step calls.

- install(): the double release of its Python state at process exit (below). One handler per
  process, covering every pythonfmu FMU loaded in the process, ours or not.
- keep_thread_state(): the wrapper enters Python with PyGILState_Ensure and leaves with
  PyGILState_Release; on a thread Python did not create (libcosim's and ecos' worker threads)
  no thread state exists before the call, so every call creates one and every return deletes
  it again, which cost more than CrossGearTrain's doStep (the gear alone under libcosim: 110 us
  a step, 30 us with the state kept; benchmarks/cosim_masters.py for the drivetrain).

Pure standard library; never raises.
"""
import atexit
import ctypes
import os
import sys
import threading
from pathlib import Path

# pythonfmu 0.7.0's wrapper library (every pythonfmu FMU's binaries/linux64/<id>.so is a copy)
# keeps its PyState in a namespace-scope std::shared_ptr. At exit() that shared_ptr's static
# destructor (registered with __cxa_atexit) frees the state without clearing the pointer; then
# _dl_fini runs the library's destructor onLibraryUnload, whose finalizePythonInterpreter()
# (`pyState = nullptr`) releases the same control block again: a write into freed heap memory
# (and a second free when the word there reads 1), which glibc reports later at whichever free
# consolidates first ("corrupted double-linked list" in openblas' or libgfortran's cleanup in
# _dl_fini). Calling finalizePythonInterpreter() once from a Python atexit handler, before
# exit() runs those destructors, releases the state once and empties the pointer, so the two
# later releases do nothing. Done for every pythonfmu library loaded in the process (any
# pythonfmu FMU beside this one has the same fault); Linux only (on Windows DllMain runs
# before a DLL's static destructors). See benchmarks/exit_abort.py;
# CROSSGEAR_PYTHONFMU_EXIT_BUG=1 leaves the fault in place (to study it).
_INSTALLED = []


def install() -> None:
    """Register the release at Python exit, once per process (Linux only)."""
    if not _INSTALLED and sys.platform.startswith("linux") \
            and not os.environ.get("CROSSGEAR_PYTHONFMU_EXIT_BUG"):
        _INSTALLED.append(release_pythonfmu_states)
        atexit.register(release_pythonfmu_states)


def release_pythonfmu_states() -> None:
    try:
        spans = {}      # FMU library loaded in this process -> its address range
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as maps:
            for line in maps:
                fields = line.split(None, 5)
                path = Path(fields[5].strip()) if len(fields) == 6 else None
                if path is None or path.suffix != ".so" or path.parent.name != "linux64" \
                        or path.parent.parent.name != "binaries":
                    continue
                low, high = (int(x, 16) for x in fields[0].split("-"))
                a, b = spans.get(str(path), (low, high))
                spans[str(path)] = (min(a, low), max(b, high))
        for path, (low, high) in spans.items():
            try:
                release = ctypes.CDLL(path, mode=os.RTLD_NOW | os.RTLD_NOLOAD) \
                    .finalizePythonInterpreter
            except (OSError, AttributeError):
                continue                    # no longer loaded, or not a pythonfmu library
            if low <= (ctypes.cast(release, ctypes.c_void_p).value or 0) < high:
                release.argtypes, release.restype = [], None
                release()
    except Exception:                       # never a traceback at exit
        pass


_KEPT_THREADS = set()        # idents of the threads whose Python thread state is kept


def keep_thread_state() -> None:
    """Keep the calling thread's Python thread state alive between calls into the FMU: one
    extra PyGILState_Ensure on a thread other than the main one, never released. pythonfmu's
    calls then find the state and only take and drop the GIL."""
    ident = threading.get_ident()
    if ident in _KEPT_THREADS:
        return
    _KEPT_THREADS.add(ident)
    if ident != threading.main_thread().ident:
        ctypes.pythonapi.PyGILState_Ensure()
