"""The native FMU's Windows binary (binaries/win64/CrossGearTrain.dll, mingw-w64) in a Windows
host with no Python: c_host/host.c (beside this file) built with mingw-w64 and run under wine,
against the same host built with gcc on the linux64 binary (whose numbers are fmpy's and the
pythonfmu build's bit for bit: test_native_host.py, test_native_fmu.py). Both hosts print
F_mesh[1] and u[1] after each of 200 steps of 1 ms ("trace") of the baseline at 100 N.m.

The two builds agree to the integrator's error level, not bit for bit. Every operation is IEEE
double in both (-ffp-contract=off, no fast-math); the libm differs: mingw-w64 links its own
sin, cos and pow (libmingwex, x87 code) where linux calls glibc's. On 200 000 arguments of the
model's ranges, sin and cos differ from glibc's for 0.25 % of them, mostly by 1 ulp (by up to
305 ulp next to their zeros, where fsin and fcos reduce by a 66-bit pi), pow(err, -1/5) for
0.1 % by 1 ulp. The first 17 steps are the same bits (33 when the linux build is made to call
fsin and fcos as well, which leaves pow, mostly). From there the adaptive Dormand-Prince step
sequence differs, and the builds differ as two runs of one integrator whose communication
points differ in a last bit (tests/harness/cosim/test_masters.py): F_mesh[1] by at most
6.6e-11 relative over 200 ms (8.1e-11 over 2 s), u[1] by 4.1e-13 (2.1e-17 m; F_mesh[1] acts on
u[1] less the 5e-5 m backlash, some 100 times smaller, so it shows the same difference
relatively larger). The baseline is periodic and holds the differences there: REL = 1e-9,
test_masters' bound for the same cause, a hundredth of rtol = 1e-8 (docs/model.md 2.8), ten
times what was measured. The run at 150 N.m accelerates (50 N.m net) through the resonances,
and there the same differences grow to O(1) within 2 s (measured): only its value after 200 ms
(4.5e-12 apart) is compared.

Found on the way: mingw's pow rounds its intermediate products at the x87 precision control,
64 bits in a mingw program's main thread and 53 in every other Windows thread, so the DLL
stepped an instance differently in a thread ("threads DIFFER") until core.h pinned pow's
precision; "threads ok" under wine holds that.

Wine: a project-owned prefix (WINE_PREFIX) made once by wineboot (5-8 s here; under a lock,
for two sessions at once) and reused; a run of the host then takes 0.6 s with wineserver to
start, 0.1 s with it running. 200 cycles, not the linux test's 10 000: the leak count is
valgrind's there, the numbers are the point here.
"""
from __future__ import annotations

import fcntl
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from fmu_src.components.compiled_exporter import fmi_headers
from fmu_src.native.exporter import MINGW

HOST = Path(__file__).resolve().parent / "c_host" / "host.c"
CYCLES, STEPS = 200, 200
REL = 1e-9
DLL = "binaries/win64/CrossGearTrain.dll"
OBJDUMP = MINGW.replace("-gcc", "-objdump")
# Debian's wine64 package puts its loader in /usr/lib/wine only (the wine package adds the
# /usr/bin/wine wrapper)
DEBIAN_WINE64 = "/usr/lib/wine/wine64"
WINE = (shutil.which("wine64") or (DEBIAN_WINE64 if os.access(DEBIAN_WINE64, os.X_OK) else None)
        or shutil.which("wine"))
CACHE = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
WINE_PREFIX = CACHE / "crossgear" / "wine"
WINE_TIMEOUT = 300                  # a first wineboot on a slow machine

needs_mingw = pytest.mark.skipif(shutil.which(MINGW) is None,
                                 reason=f"{MINGW} is not installed (Debian: "
                                        "gcc-mingw-w64-x86-64; .ci/run installs it): the FMU "
                                        "has no win64 binary")
needs_wine = pytest.mark.skipif(WINE is None, reason="wine is not installed (Debian: wine64; "
                                                     ".ci/run installs it)")
pytestmark = [needs_mingw, pytest.mark.xdist_group("wine")]     # one worker builds the hosts


def wine_env() -> dict:
    """The environment of a wine run: the project's prefix, no debug channels, no Gecko or
    Mono install prompt, no display."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env.update(WINEPREFIX=str(WINE_PREFIX), WINEDEBUG="-all",
               WINEDLLOVERRIDES="mscoree,mshtml=")
    return env


@pytest.fixture(scope="module")
def wine_prefix() -> Path:
    """WINE_PREFIX, made by wineboot the first time (one session at a time: the lock). The
    marker, not system.reg: wineserver writes the registry only when it exits, seconds later."""
    ready = WINE_PREFIX / ".crossgear-wineboot-done"
    WINE_PREFIX.parent.mkdir(parents=True, exist_ok=True)
    with open(WINE_PREFIX.parent / "wine.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not ready.is_file():
            log = WINE_PREFIX.parent / "wineboot.log"           # a file: see run_host
            with open(log, "w") as out:
                code = subprocess.run([WINE, "wineboot", "--init"], env=wine_env(),
                                      timeout=WINE_TIMEOUT, stdin=subprocess.DEVNULL,
                                      stdout=out, stderr=out).returncode
            assert code == 0, f"wineboot in {WINE_PREFIX}: {log.read_text()[-2000:]}"
            ready.touch()
    return WINE_PREFIX


@pytest.fixture(scope="module")
def unpacked(native_fmu_path, tmp_path_factory):
    """(folder with the FMU unpacked, the host's arguments after BINARY)."""
    folder = tmp_path_factory.mktemp("win64-host")
    with zipfile.ZipFile(native_fmu_path) as z:
        z.extractall(folder / "fmu")
    md = read_model_description(str(native_fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    args = [md.guid, str(CYCLES), str(STEPS), str(vr["F_mesh[1]"]), str(vr["tau_in"]),
            str(vr["u[1]"]), "trace"]
    return folder, args


def compile_host(command: list, program: Path) -> Path:
    done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 0 and not done.stderr, done.stderr
    return program


def run_host(command: list, log: Path, env=None) -> dict:
    """The host's output: {"cycles": [...], "threads": [...], "trace": {k: (F1, u1)}}. Into
    log.out and log.err, not pipes: what wine starts beside the program (wineserver and its
    services) holds a pipe open seconds after the program is done (2.5 s a run, measured),
    and subprocess would wait for it."""
    out, err = log.with_suffix(".out"), log.with_suffix(".err")
    with open(out, "w") as stdout, open(err, "w") as stderr:
        code = subprocess.run(command, stdout=stdout, stderr=stderr, env=env,
                              timeout=WINE_TIMEOUT, stdin=subprocess.DEVNULL).returncode
    text = out.read_text()
    assert code == 0, text[-2000:] + err.read_text()[-2000:]
    result: dict = {"trace": {}}
    for line in text.splitlines():
        key, *values = line.split()
        if key == "trace":
            result["trace"][int(values[0])] = (float(values[1]), float(values[2]))
        else:
            result[key] = values
    return result


@pytest.fixture(scope="module")
def linux_run(unpacked):
    folder, args = unpacked
    program = compile_host(["gcc", "-std=c11", "-D_POSIX_C_SOURCE=200809L", "-O2", "-Wall",
                            "-Wextra", "-Werror", f"-I{fmi_headers()}", "-o",
                            str(folder / "host"), str(HOST), "-ldl", "-lpthread"],
                           folder / "host")
    binary = folder / "fmu" / "binaries" / "linux64" / "CrossGearTrain.so"
    return run_host([str(program), str(binary), *args], folder / "linux64")


@pytest.fixture(scope="module")
def win64_run(unpacked, wine_prefix):
    folder, args = unpacked
    program = compile_host([MINGW, "-std=c11", "-O2", "-Wall", "-Wextra", "-Werror",
                            f"-I{fmi_headers()}", "-o", str(folder / "host.exe"), str(HOST),
                            "-static"], folder / "host.exe")
    # wine maps drive Z: to /
    dll = "Z:" + str(folder / "fmu" / DLL).replace("/", "\\")
    return run_host([WINE, str(program), dll, *args], folder / "win64", env=wine_env())


def _imports_and_exports(binary: Path) -> tuple[set, set]:
    text = subprocess.run([OBJDUMP, "-p", str(binary)], capture_output=True, text=True,
                          check=True).stdout
    imports = {line.split(":")[1].strip() for line in text.splitlines()
               if line.strip().startswith("DLL Name:")}
    exports = {line.split()[-1] for line in text.splitlines()
               if line.strip().startswith("[") and "fmi2" in line}
    return imports, exports


def test_the_fmu_holds_a_dll_that_needs_only_windows_own_dlls(native_fmu_path, unpacked):
    with zipfile.ZipFile(native_fmu_path) as z:
        assert DLL in z.namelist()
    imports, exports = _imports_and_exports(unpacked[0] / "fmu" / DLL)
    assert {name.lower() for name in imports} == {"kernel32.dll", "msvcrt.dll"}
    assert {"fmi2Instantiate", "fmi2DoStep", "fmi2GetReal", "fmi2SetReal",
            "fmi2SerializeFMUstate", "fmi2FreeInstance"} <= exports
    assert len(exports) == 34                 # FMI 2.0 co-simulation's functions, all of them


@needs_wine
def test_the_windows_host_under_wine_gives_linuxs_numbers_to_the_integrators_error(
        linux_run, win64_run):
    for run in (linux_run, win64_run):
        assert run["cycles"][0] == str(CYCLES)
        assert run["threads"][0] == "ok"      # no thread steps differently (core.h: x87 pow)
    assert sorted(win64_run["trace"]) == list(range(1, STEPS + 1))
    assert close(win64_run["cycles"][2], linux_run["cycles"][2])
    assert all(close(w, l) for w, l in zip(win64_run["threads"][2:], linux_run["threads"][2:]))
    apart = max(relative(w, l) for k in range(1, STEPS + 1)
                for w, l in zip(win64_run["trace"][k], linux_run["trace"][k]))
    assert apart <= REL, f"F_mesh[1] or u[1] {apart:.3g} apart, relative (REL {REL:g})"


def relative(a, b) -> float:
    a, b = float(a), float(b)
    return abs(a - b) / max(abs(a), abs(b)) if a != b else 0.0


def close(a, b) -> bool:
    return relative(a, b) <= REL
