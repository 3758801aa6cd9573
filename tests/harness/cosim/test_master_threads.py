"""Where libcosim and ecos call the FMUs (harness.cosim.master_threads): the library that
takes the place of std::thread::hardware_concurrency answers the machine's count except while
a libcosim execution is created for the calling thread, and a process that loaded libcosim
before it is told so instead of being counted as on the calling thread."""
from __future__ import annotations

import ctypes
import os
import subprocess
import sys
import textwrap

import pytest

from harness.cosim import master_threads
from tests.paths import ROOT


def _run(script: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(script)], capture_output=True,
                          text=True, timeout=120, cwd=ROOT)


def test_a_choice_outside_calling_and_pool_is_refused_with_the_choices():
    with pytest.raises(ValueError, match="'two'.*calling or pool"):
        master_threads.check_choice("two")


def test_hardware_concurrency_is_the_machines_except_while_forced():
    """In a fresh process: before libcosim is loaded the library goes in, comes first in the
    global lookup, answers what libstdc++ would (get_nprocs(), which os.cpu_count() also
    reads), and 1 only inside the block; a block in which nobody asked says so."""
    proc = _run("""
        import ctypes, os, sys
        from harness.cosim import master_threads as mt
        assert mt.load_shim() is None
        answer = ctypes.CDLL(None)._ZNSt6thread20hardware_concurrencyEv
        answer.restype = ctypes.c_uint
        outside = answer()
        with mt.calling_thread_libcosim("calling") as asked:
            inside = answer()
        with mt.calling_thread_libcosim("calling") as not_asked:
            pass
        print("RESULT", outside, inside, answer(), asked.problem is None,
              not_asked.problem is None, os.cpu_count(), flush=True)
        os._exit(0)
    """)
    assert proc.returncode == 0, proc.stderr[-2000:]
    outside, inside, after, asked_ok, not_asked_ok, cpus = \
        proc.stdout.split("RESULT ")[1].split()
    assert int(outside) == int(after) == int(cpus) and int(inside) == 1
    assert asked_ok == "True" and not_asked_ok == "False"


def test_libcosim_loaded_first_is_reported_not_hidden():
    proc = _run("""
        import os
        import libcosimpy._internal
        libcosimpy._internal.libcosimc()          # what libcosimpy's first call does
        from harness.cosim import master_threads as mt
        with mt.calling_thread_libcosim("calling") as outcome:
            pass
        print("RESULT", outcome.describe("libcosim's worker pool"), flush=True)
        os._exit(0)
    """)
    assert proc.returncode == 0, proc.stderr[-2000:]
    said = proc.stdout.split("RESULT ")[1]
    assert said.startswith("libcosim's worker pool (") and "loaded before" in said


def test_tbb_is_limited_to_one_thread_only_inside_the_block():
    tbb = pytest.importorskip("ecospy") and ctypes.CDLL("libtbb.so.12")
    active = getattr(tbb, master_threads._TBB_ACTIVE_VALUE)
    active.restype, active.argtypes = ctypes.c_size_t, [ctypes.c_int]
    before = active(0)
    with master_threads.calling_thread_tbb("calling") as outcome:
        assert active(0) == 1 and outcome.problem is None
    assert active(0) == before
    with master_threads.calling_thread_tbb("pool") as outcome:
        assert active(0) == before and outcome.describe("TBB's worker pool") == \
            "TBB's worker pool"
