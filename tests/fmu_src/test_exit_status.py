"""A process that ran CrossGearTrain beside other pythonfmu FMUs exits with status 0.

pythonfmu 0.7.0's wrapper library (each FMU's binaries/linux64/<id>.so) releases its PyState
twice at process exit: the static destructor of its std::shared_ptr frees it in exit(), then
the library destructor's finalizePythonInterpreter() releases the stale pointer again in
_dl_fini; in a few percent of processes glibc then aborts ("corrupted double-linked list").
The slave empties that pointer from a Python atexit handler for every pythonfmu library in the
process (fmu_src/pythonfmu_fixes.py, shipped in every FMU). benchmarks/exit_abort.py measures it.

Each case runs the co-simulation loop of benchmarks/exit_abort.py (CrossGearTrain, a governor
and two fans, the components being tiny pythonfmu FMUs of the benchmark) in fresh processes.
"""
from __future__ import annotations

import importlib.util
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.paths import ROOT

SHARED_PTR_DTOR = "_ZNSt10shared_ptrIN9pythonfmu7PyStateEED1Ev"   # in pythonfmu 0.7.0's binary


def _benchmark():
    spec = importlib.util.spec_from_file_location("exit_abort", ROOT / "benchmarks" /
                                                  "exit_abort.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def loop_fmus(fmu_path, tmp_path_factory) -> Path:
    return _benchmark().build(tmp_path_factory.mktemp("exit_loop"), "standin", fmu_path)


def _static_destructor_sees(folder: Path, keep_fault: bool) -> list:
    """The control block each pythonfmu library's static ~shared_ptr<PyState> finds at exit()
    (0: the pointer was emptied before, so nothing is released twice), read with gdb."""
    script = folder / f"gdb_{int(keep_fault)}.txt"
    script.write_text("\n".join([
        "set pagination off",
        "set breakpoint pending on",
        "set environment CROSSGEAR_PYTHONFMU_EXIT_BUG=1" if keep_fault
        else "unset environment CROSSGEAR_PYTHONFMU_EXIT_BUG",
        f"break {SHARED_PTR_DTOR}",
        "commands", "silent", 'printf "PYSTATE %#lx\\n", *(long*)($rdi+8)', "continue", "end",
        "run", ""]))
    command = ["gdb", "-q", "-batch", "-x", str(script), "--args", sys.executable,
               str(ROOT / "benchmarks" / "exit_abort.py"), "--child", str(folder),
               "--steps", "20"]
    proc = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert "loop done" in proc.stdout, proc.stdout[-2000:] + proc.stderr[-2000:]
    return [int(x, 16) for x in re.findall(r"PYSTATE (0x[0-9a-f]+|0)\b", proc.stdout)]


@pytest.mark.skipif(not sys.platform.startswith("linux") or shutil.which("gdb") is None,
                    reason="needs Linux and gdb")
def test_pythonfmu_state_released_once_at_exit(loop_fmus):
    unfixed = _static_destructor_sees(loop_fmus, keep_fault=True)
    if not unfixed:
        pytest.skip(f"no {SHARED_PTR_DTOR} in the wrapper: not pythonfmu 0.7.0's binary")
    # without the hook: each of the three libraries still holds its state when exit() frees
    # it (and finalizePythonInterpreter releases the same block again in _dl_fini)
    assert len(unfixed) == 3 and all(unfixed), unfixed
    # with it: every pointer is already empty, so neither later release does anything
    assert _static_destructor_sees(loop_fmus, keep_fault=False) == [0, 0, 0]


@pytest.mark.slow
def test_loop_processes_exit_with_status_0(loop_fmus):
    # before the fix about 6 in 50 of these processes aborted (SIGABRT); 20 runs
    result = _benchmark().run(loop_fmus, 20, 100, "fixed")
    assert result["statuses"] == {"exit 0": 20}, result
    assert result["loop_finished"] == 20
