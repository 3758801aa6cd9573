"""The native CrossGearTrain.fmu (fmu_src/native) against the pythonfmu one: the same model
description but for what must differ, no Python inside, the same numbers, and every wrong
call answered with fmi2Error by the call itself.

The numbers are the pythonfmu FMU's bit for bit, from every start: the C core performs the
numba core's operations in the same order on the same libm (test_native_core.py), and the
start (constants, equilibria, given state) the Python core's (test_native_start.py).

Runs of the native FMU go in-process (it is plain C); anything that needs a fresh process (no
numba, raw calls) runs through tests/fmu_scripts.py.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from fmu_src.components import compiled_exporter as CE
from fmu_src.crossgear_core import variables as V
from fmu_src.native import exporter as NE
from tests.fmu_scripts import RAW_PRELUDE, model_description_xml, run_script
from tests.fmu_scripts import assert_like_the_pythonfmu_build
from tests.paths import ROOT

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")

TIMEOUT = 300
OUTPUTS = [v.name for v in V.of(V.OUTPUT)]

GIVEN = {"start_state": 2, "start_mesh[1]": 2.1e-6, "start_mesh[2]": 1.9e-6,
         "start_mesh[3]": 2.0e-6, "start_mesh[4]": 2.2e-6, "start_twist": 1e-7,
         "start_mesh_rate[1]": 1e-3, "start_phase": 1.0}
CASES = {
    "550 Hz, given": {**GIVEN, "mesh_phase_source": 0},
    "1650 Hz separating, given": {**GIVEN, "mesh_phase_source": 0, "f_mesh": 1650.0,
                                  "start_mesh[1]": 8e-5, "start_mesh[3]": -6e-5},
    "rotation, unbalanced, given": {**GIVEN, "tau_in": 300.0, "tau_load1": 20.0},
    "variational, given": {**GIVEN, "mesh_phase_source": 0, "f_mesh": 1700.0,
                           "variational": True},
    "550 Hz, static": {"start_state": 0, "mesh_phase_source": 0},
    "rotation, quasi-static": {"start_state": 1},
    "1200 Hz, quasi-static, reversed": {"start_state": 1, "mesh_phase_source": 0,
                                        "f_mesh": 1200.0, "tau_in": -100.0,
                                        "tau_load1": -50.0, "tau_load2": -50.0},
}


def simulate(path: Path, start: dict, stop: float = 0.05, **kw):
    return fmpy.simulate_fmu(str(path), stop_time=stop, output_interval=1e-3,
                             start_values=start, output=OUTPUTS, **kw)


# ---- the build ------------------------------------------------------------------------------

def test_model_description_is_the_pythonfmu_ones_but_for_what_must_differ(native_fmu_path,
                                                                          fmu_path):
    cosim = assert_like_the_pythonfmu_build(model_description_xml(native_fmu_path),
                                            model_description_xml(fmu_path),
                                            "CrossGearTrain native build (gcc", ", native C)")
    assert cosim.get("canBeInstantiatedOnlyOncePerProcess") == "false"
    files = [f.get("name") for f in cosim.find("SourceFiles")]
    assert "cosimulation.c" in files and "gear.c" in files and "integrator.c" in files


def test_the_fmu_holds_no_python_binds_no_python_and_validates(native_fmu_path):
    with zipfile.ZipFile(native_fmu_path) as z:
        names = set(z.namelist())
    sources = {n[len("sources/"):] for n in names if n.startswith("sources/")}
    # binaries/win64 where mingw-w64 is installed (test_native_win64.py)
    win64 = {"binaries/win64/CrossGearTrain.dll"} if shutil.which(NE.MINGW) else set()
    assert names == {"modelDescription.xml", "binaries/linux64/CrossGearTrain.so", *win64,
                     *(f"sources/{s}" for s in sources)}
    assert {"core_tables.h", "component_build.h", "core.h", *CE.GLUE} <= sources
    assert not [n for n in names if n.endswith((".py", ".pyc", ".txt", ".json"))]
    listed = {f.get("name") for f in
              model_description_xml(native_fmu_path).find("CoSimulation/SourceFiles")}
    assert listed == {s for s in sources if s.endswith(".c")}
    assert validate_fmu(str(native_fmu_path)) == []
    with zipfile.ZipFile(native_fmu_path) as z:
        binary = z.read("binaries/linux64/CrossGearTrain.so")
    assert b"Py_" not in binary and b"libpython" not in binary


def test_the_shipped_sources_build_again_warning_free_and_give_the_same_numbers(
        native_fmu_path, tmp_path):
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(native_fmu_path) as z:
        z.extractall(folder)
    c_files = sorted(p.name for p in (folder / "sources").glob("*.c"))
    rebuilt = tmp_path / "CrossGearTrain.so"
    warnings = CE.compile_binary(folder / "sources", rebuilt, c_files,
                                 (*NE.CORE_FLAGS, "-Werror"))
    assert warnings == ""
    shutil.copyfile(rebuilt, folder / "binaries" / "linux64" / "CrossGearTrain.so")
    again = tmp_path / "again.fmu"
    shutil.make_archive(str(again.with_suffix("")), "zip", folder)
    shutil.move(str(again.with_suffix(".zip")), again)
    a = simulate(native_fmu_path, CASES["1650 Hz separating, given"])
    b = simulate(again, CASES["1650 Hz separating, given"])
    assert all(np.array_equal(a[n], b[n]) for n in a.dtype.names)


# ---- the numbers ----------------------------------------------------------------------------

@pytest.mark.parametrize("case", list(CASES))
def test_every_output_is_the_pythonfmu_ones_bit_for_bit(native_fmu_path, fmu_path, case):
    native = simulate(native_fmu_path, CASES[case], stop=0.1)
    python = simulate(fmu_path, CASES[case], stop=0.1)
    differ = [n for n in native.dtype.names if not np.array_equal(native[n], python[n])]
    assert differ == [], (case, differ[:8])
    if "separating" in case:
        assert native["impacts[1]"][-1] > 0 or native["sep_frac[1]"][-1] > 0


def test_it_runs_where_numba_cannot_be_imported_with_todays_550_hz_numbers(native_fmu_path,
                                                                           fmu_path):
    script = f'''
import sys, json
sys.modules["numba"] = None          # import numba raises ImportError from here on
try:
    import numba
    raise SystemExit("numba imported")
except ImportError:
    pass
import fmpy
r = fmpy.simulate_fmu({str(native_fmu_path)!r}, stop_time=0.1,
                      output=["F_mesh[1]", "F_mesh[2]", "w_in", "Kd[1]", "u[1]"])
print("RESULT " + json.dumps({{n: r[n].tolist() for n in r.dtype.names}}))
'''
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=TIMEOUT)
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = [x for x in proc.stdout.splitlines() if x.startswith("RESULT ")][-1]
    native = {k: np.array(v) for k, v in json.loads(line[7:]).items()}
    python = fmpy.simulate_fmu(str(fmu_path), stop_time=0.1, output=list(native)[1:])
    for name in native:
        assert np.array_equal(native[name], python[name]), name


def test_ecos_simulate_runs_it_with_fmpys_numbers(native_fmu_path, tmp_path):
    # the C++ master inside the ecospy wheel, as a user runs it (`ecos simulate --path FMU
    # --stepSize 1e-4`): it crashed on the pythonfmu build. The wheel ships the program
    # without its execute bit, so a copy is made executable. Its CSV (", " between columns,
    # a comma inside "transition[i,j]") has a row at the start of each step, values printed
    # with 6 decimals: so the forces agree with fmpy's to half of 1e-6 N, plus what ecos's
    # t += h (communication points k*h only to rounding) moves them: |dF/dt| * |t - k*h|,
    # about 1e6 N/s * 1e-16 s, held by 1e-9 of the force
    import ecospy
    program = tmp_path / "ecos"
    shutil.copy(Path(ecospy.__file__).parent / "binaries" / "ecos", program)
    program.chmod(0o755)
    done = subprocess.run([str(program), "simulate", "--path", str(native_fmu_path),
                           "--stepSize", "1e-4", "--stopTime", "0.05", "--noParallel"],
                          capture_output=True, text=True, timeout=TIMEOUT, cwd=tmp_path)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    lines = (tmp_path / "CrossGearTrain.csv").read_text().splitlines()
    header = lines[0].split(", ")
    rows = np.array([[float(x) for x in line.split(", ")] for line in lines[1:]])
    assert rows.shape == (500, len(header))
    ecos_force = rows[:, header.index("instance::F_mesh[1][REAL]")]
    fmpy_run = fmpy.simulate_fmu(str(native_fmu_path), stop_time=0.05, step_size=1e-4,
                                 output_interval=1e-4, output=["F_mesh[1]"])
    assert np.allclose(rows[:, header.index("time")], fmpy_run["time"][:500], rtol=0,
                       atol=1e-12)
    scale = np.abs(fmpy_run["F_mesh[1]"]).max()
    assert scale > 100.0
    assert np.abs(ecos_force - fmpy_run["F_mesh[1]"][:500]).max() <= 5e-7 + 1e-9 * scale


# ---- wrong calls: fmi2Error from the call itself, the process goes on ------------------------

# r[key] = [a call's status, the messages it logged]
SEEN = '''
r = {}
def seen(key, status):
    r[key] = [status, [m for _, m in LOGGED[seen.mark:]]]
    seen.mark = len(LOGGED)
seen.mark = 0
'''
OK, WARNING, ERROR = 0, 1, 3


def expect(r: dict, key: str, status, text=None) -> None:
    """The call `key` of a script returned `status` and logged `text` (if given)."""
    got, messages = r[key]
    assert got == status, (key, got, messages)
    assert text is None or any(text in m for m in messages), (key, text, messages)

NINE = SEEN + '''
def ready(s):
    call(s, "fmi2SetupExperiment", s.component, 0, 0.0, 0.0, 0, 0.0)
    call(s, "fmi2EnterInitializationMode", s.component)
    return call(s, "fmi2ExitInitializationMode", s.component)
s = raw(FMU["gear"], "gear")
c = s.component
TAU, F1 = s.vr["tau_in"], s.vr["F_mesh[1]"]
value = reals(0.0)
call(s, "fmi2SetupExperiment", c, 0, 0.0, 0.0, 0, 0.0)
call(s, "fmi2EnterInitializationMode", c)
seen("exit", call(s, "fmi2ExitInitializationMode", c))
seen("get_unknown_vr", call(s, "fmi2GetReal", c, vrs(99999), 1, value))
seen("set_unknown_vr", call(s, "fmi2SetReal", c, vrs(99999), 1, reals(1.0)))
seen("get_integer_of_real", call(s, "fmi2GetInteger", c, vrs(TAU), 1, ints(0)))
garbage = fmi2FMUstate()
seen("garbage_state", call(s, "fmi2DeSerializeFMUstate", c, b"not a state" * 10, 110,
                           byref(garbage)))
other = raw(FMU["other"], "other")
ready(other)
_, blob = serialized_state(other)
mine = fmi2FMUstate()
seen("state_of_another_build", call(s, "fmi2DeSerializeFMUstate", c, blob, len(blob),
                                    byref(mine)))
seen("exit_again", call(s, "fmi2ExitInitializationMode", c))
seen("wrong_point", call(s, "fmi2DoStep", c, 0.5, 1e-3, 1))
seen("negative_step", call(s, "fmi2DoStep", c, 0.0, -1e-3, 1))
seen("steps", [call(s, "fmi2DoStep", c, k * 1e-3, 1e-3, 1) for k in range(3)])
call(s, "fmi2GetReal", c, vrs(F1), 1, value)
r["F1"] = value[0]
seen("terminate", call(s, "fmi2Terminate", c))
seen("step_after_terminate", call(s, "fmi2DoStep", c, 3e-3, 1e-3, 1))
s.freeInstance()
fresh = raw(FMU["gear"], "fresh")
seen("fresh_exit", ready(fresh))
seen("fresh_steps", [call(fresh, "fmi2DoStep", fresh.component, k * 1e-3, 1e-3, 1)
                     for k in range(3)])
call(fresh, "fmi2GetReal", fresh.component, vrs(F1), 1, value)
r["fresh_F1"] = value[0]
done(r=r)
'''


def test_nine_wrong_calls_return_fmi2Error_and_a_new_instance_works(native_fmu_path,
                                                                    tmp_path):
    other = NE.export_native(ROOT / "models" / "baseline.toml",
                             tmp_path)
    r = run_script(RAW_PRELUDE, {"gear": native_fmu_path, "other": other}, NINE,
                   TIMEOUT)["r"]
    expect(r, "exit", OK)
    expect(r, "get_unknown_vr", ERROR, "value reference 99999 is no variable (this FMU's value "
                                    f"references are 0..{len(V.VARIABLES) - 1})")
    expect(r, "set_unknown_vr", ERROR, "value reference 99999 is no variable")
    expect(r, "get_integer_of_real", ERROR, "is tau_in, not a Integer")
    expect(r, "garbage_state", ERROR, "bytes are not a CrossGearTrain FMU state")
    expect(r, "state_of_another_build", ERROR, "the state was taken from another FMU or build")
    expect(r, "exit_again", ERROR, "fmi2ExitInitializationMode called in step mode")
    expect(r, "wrong_point", ERROR, "the step starts at t = 0.5 s but the model is at t = 0.0 s")
    expect(r, "negative_step", ERROR, "communication step size must be positive and finite")
    expect(r, "steps", [OK] * 3)
    expect(r, "step_after_terminate", ERROR, "fmi2DoStep called in terminated")
    expect(r, "fresh_exit", OK)
    expect(r, "fresh_steps", [OK] * 3)
    assert r["F1"] == r["fresh_F1"] and r["F1"] > 100.0


STARTS = SEEN + '''
s = raw(FMU["gear"], "gear")
c = s.component
seen("rpm", call(s, "fmi2SetReal", c, vrs(s.vr["w_in_start"]), 1, reals(3000.0)))
seen("ste_negative", call(s, "fmi2SetReal", c, vrs(s.vr["ste[1]"]), 1, reals(-1e-6)))
seen("ste_large", call(s, "fmi2SetReal", c, vrs(s.vr["ste[2]"]), 1, reals(2e-4)))
seen("ste_nan", call(s, "fmi2SetReal", c, vrs(s.vr["ste[3]"]), 1, reals(float("nan"))))
seen("ste_phase", call(s, "fmi2SetReal", c, vrs(s.vr["ste_phase[1]"]), 1, reals(7.0)))
call(s, "fmi2Reset", c)
seen("no_equilibrium_set", call(s, "fmi2SetReal", c, vrs(s.vr["tau_in"]), 1,
                                reals(-39.0625)))
call(s, "fmi2SetupExperiment", c, 0, 0.0, 0.0, 0, 0.0)
call(s, "fmi2EnterInitializationMode", c)
value = reals(0.0)
seen("provisional", call(s, "fmi2GetReal", c, vrs(s.vr["F_mesh[1]"]), 1, value))
seen("no_equilibrium", call(s, "fmi2ExitInitializationMode", c))
seen("step_refused", call(s, "fmi2DoStep", c, 0.0, 1e-3, 1))
call(s, "fmi2Reset", c)
call(s, "fmi2SetupExperiment", c, 0, 0.0, 0.0, 0, 0.0)
call(s, "fmi2EnterInitializationMode", c)
seen("after_reset", call(s, "fmi2ExitInitializationMode", c))
seen("late_torque", call(s, "fmi2SetReal", c, vrs(s.vr["tau_in"]), 1, reals(150.0)))
seen("first_step", call(s, "fmi2DoStep", c, 0.0, 1e-3, 1))
seen("second_step", call(s, "fmi2DoStep", c, 1e-3, 1e-3, 1))
done(r=r)
'''


def test_starts_refused_or_warned_in_the_pythonfmu_slaves_words(native_fmu_path):
    r = run_script(RAW_PRELUDE, {"gear": native_fmu_path}, STARTS, TIMEOUT)["r"]
    expect(r, "rpm", ERROR, "refused: w_in_start = 3000.0 rad/s is out of range: allowed "
                         "[-2000, 2000] rad/s (the unit is rad/s; if 3000.0 was meant in rpm, "
                         "give 314.159 rad/s)")
    # the static transmission error's amplitudes and phases (docs/model.md §2.9)
    expect(r, "ste_negative", ERROR, "ste[1] = -1e-06 m is out of range: allowed [0, 0.0001] m")
    expect(r, "ste_large", ERROR, "ste[2] = 0.0002 m is out of range: allowed [0, 0.0001] m")
    expect(r, "ste_nan", ERROR, "ste[3] = nan: expected a finite number in")
    expect(r, "ste_phase", ERROR, "ste_phase[1] = 7.0 rad is out of range: allowed "
                                  "[-6.28319, 6.28319] rad")
    expect(r, "no_equilibrium_set", OK)
    expect(r, "provisional", WARNING, "no static start equilibrium under tau_in = -39.0625")
    expect(r, "no_equilibrium", ERROR, "initialization failed: no static start equilibrium "
                                    "under tau_in = -39.0625, tau_load1 = 50, tau_load2 = 50 "
                                    "N.m: a gear would be held by no mesh")
    expect(r, "step_refused", ERROR, "fmi2DoStep called in initialization mode")
    expect(r, "after_reset", OK)
    expect(r, "late_torque", OK)
    expect(r, "first_step", WARNING, "tau_in changed between exitInitializationMode and the "
                                  "first doStep")
    expect(r, "second_step", OK)


# ---- the backend option -----------------------------------------------------------------------

BASELINE = ROOT / "models" / "baseline.toml"


def _tool(path: Path) -> str:
    return model_description_xml(path).get("generationTool")


def test_export_builds_native_by_default_and_pythonfmu_when_asked(tmp_path, capsys):
    from harness import cli
    assert cli.main(["export", str(BASELINE), "-o", str(tmp_path / "n")]) == 0
    assert _tool(tmp_path / "n" / "CrossGearTrain.fmu").startswith("CrossGearTrain native")
    assert cli.main(["export", str(BASELINE), "-o", str(tmp_path / "p"), "--backend",
                     "pythonfmu", "--require", "tomli"]) == 0
    assert _tool(tmp_path / "p" / "CrossGearTrain.fmu").startswith("PythonFMU")


def test_backend_options_a_careless_user_gives_are_refused_in_one_line(tmp_path, capsys):
    from harness import cli
    assert cli.main(["export", str(BASELINE), "-o", str(tmp_path), "--require", "tomli"]) == 2
    assert "--require tomli: only the pythonfmu FMU has a requirements.txt" in \
        capsys.readouterr().err
    fmu = tmp_path / "x.fmu"
    fmu.write_bytes(b"")
    assert cli.main(["sweep", "--fmu", str(fmu), "--backend", "native", "-o",
                     str(tmp_path / "s.csv")]) == 2
    assert "--backend native: the FMU is given" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["export", str(BASELINE), "--backend", "numba"])
    assert "invalid choice: 'numba'" in capsys.readouterr().err


def test_without_gcc_the_default_is_the_pythonfmu_build_with_one_line_why(tmp_path, capsys,
                                                                         monkeypatch):
    from harness import build
    monkeypatch.setattr(build.shutil, "which", lambda name: None)
    path = build.build_fmu(BASELINE, tmp_path)
    assert _tool(path).startswith("PythonFMU")
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("crossgear: gcc not found, so CrossGearTrain.fmu "
                                               "is the pythonfmu build")
