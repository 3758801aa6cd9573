"""The native FMU in a host with no Python (c_host/host.c, beside this file): dlopen of its
binary, FMI 2.0 calls only. 10 000 instantiate / initialize / 1 ms step / terminate / free
cycles, then two instances stepped at once in two threads against the same two runs one after
the other (the same bits: no state at process level). Natively, and under valgrind (Debian's;
.ci/run installs it): no error, nothing leaked (every leak kind counts), the process's exit
status 0.
"""
from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import pytest
from fmpy import read_model_description

from fmu_src.components.compiled_exporter import fmi_headers

HOST = Path(__file__).resolve().parent / "c_host" / "host.c"
CYCLES, STEPS = 10_000, 200
VALGRIND = ("valgrind", "-q", "--leak-check=full", "--errors-for-leak-kinds=all",
            "--error-exitcode=9")

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")


@pytest.fixture(scope="module")
def host(native_fmu_path, tmp_path_factory):
    """(command prefix, the FMU's binary) with the host compiled warning-free."""
    folder = tmp_path_factory.mktemp("c-host")
    program = folder / "host"
    done = subprocess.run(["gcc", "-std=c11", "-D_POSIX_C_SOURCE=200809L", "-O2", "-Wall",
                           "-Wextra", "-Werror", f"-I{fmi_headers()}", "-o", str(program),
                           str(HOST), "-ldl", "-lpthread"], capture_output=True, text=True)
    assert done.returncode == 0 and not done.stderr, done.stderr
    with zipfile.ZipFile(native_fmu_path) as z:
        z.extractall(folder / "fmu")
    md = read_model_description(str(native_fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    binary = folder / "fmu" / "binaries" / "linux64" / "CrossGearTrain.so"
    args = [str(binary), md.guid, str(CYCLES), str(STEPS), str(vr["F_mesh[1]"]),
            str(vr["tau_in"]), str(vr["u[1]"])]
    return str(program), args


def _lines(stdout: str) -> dict:
    return {line.split()[0]: line.split()[1:] for line in stdout.splitlines()}


def test_a_c_host_runs_10000_cycles_and_two_threads_with_fmpys_numbers(host,
                                                                       native_fmu_path):
    program, args = host
    done = subprocess.run([program, *args], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    out = _lines(done.stdout)
    assert out["cycles"][0] == str(CYCLES) and out["threads"][0] == "ok"
    one_step = fmpy.simulate_fmu(str(native_fmu_path), stop_time=1e-3, output_interval=1e-3,
                                 output=["F_mesh[1]"])
    assert float(out["cycles"][2]) == one_step["F_mesh[1]"][-1]       # the same bits


def test_the_c_host_is_clean_under_valgrind(host):
    assert shutil.which("valgrind"), "valgrind is not installed (.ci/run installs it)"
    program, args = host
    done = subprocess.run([*VALGRIND, program, *args], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stderr == "", done.stderr[-3000:]          # -q: valgrind prints only errors
    assert _lines(done.stdout)["threads"][0] == "ok"
