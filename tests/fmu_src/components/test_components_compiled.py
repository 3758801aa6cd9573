"""The compiled component FMUs (fmu_src/components/c/, compiled_exporter.py) against the
pythonfmu ones: the same model description, the same numbers, a bit-exact FMU state, fmpy's
validation, and every misuse answered with an error status while the process goes on.

Why 1e-12 relative: the C physics performs the Python module's floating-point operations in
the same order on the same doubles, calling the same libm (exp, tanh, cosh, pow, in the same
process), and is compiled with -ffp-contract=off (no fused multiply-add) and
-fno-builtin-pow; so the two agree to the last bit here, and what could still differ is
rounding only (another libm or compiler, Python >= 3.12's compensated sum() in the governor's
set-point integral): a few ulp per step, far below 1e-12 after thousands of steps of these
stable models. The bound is taken relative to each output's size over the run, so a value
that crosses zero (w_error, the fan's torque) is compared at the size it has elsewhere.

Anything that runs an FMU runs in a subprocess of its own (pythonfmu 0.7's teardown can
corrupt the heap at exit), which prints one JSON line of what it saw and ends with os._exit.
"""
from __future__ import annotations

import shutil
import sys
import zipfile

import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from fmu_src.components import c_header, clock, fan, governor
from fmu_src.components import compiled_exporter as CE
from fmu_src.components.exporter import ParameterError
from fmu_src.exporter import ExportError
from harness.build import build_component
from tests.fmu_scripts import RAW_PRELUDE as PRELUDE
from tests.fmu_scripts import assert_like_the_pythonfmu_build
from tests.fmu_scripts import model_description_xml, run_script
from tests.paths import ROOT

TIMEOUT = 300
MODELS = {"governor": governor, "fan": fan, "clock": clock}
NAMES = {"governor": "PIGovernor", "fan": "FanLoad", "clock": "WindowClock"}
REL = 1e-12

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed")


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> dict:
    """{"compiled": {name: FMU}, "python": {name: FMU}, "other": a second compiled FanLoad}."""
    out = tmp_path_factory.mktemp("components")
    fmus = {impl: {name: build_component(name, out / impl, implementation=impl)
                   for name in MODELS} for impl in ("compiled", "python")}
    fmus["other"] = build_component("fan", out / "other")
    return fmus


# ---- running FMUs in a subprocess -----------------------------------------------------------

def run_fmus(fmus: dict, body: str) -> dict:
    """Run `body` (which ends with done(...)) after PRELUDE in a fresh interpreter."""
    return run_script(PRELUDE, fmus, body, TIMEOUT)


_xml = model_description_xml


# ---- the build ------------------------------------------------------------------------------

@pytest.mark.parametrize("name", MODELS)
def test_model_description_is_the_pythonfmu_ones_but_for_what_must_differ(built, name):
    c_cosim = assert_like_the_pythonfmu_build(_xml(built["compiled"][name]),
                                              _xml(built["python"][name]),
                                              "CrossGearTrain compiled components (gcc",
                                              ", compiled C)")
    for flag in ("canGetAndSetFMUstate", "canSerializeFMUstate",
                 "canHandleVariableCommunicationStepSize"):
        assert c_cosim.get(flag) == "true", flag
    assert [f.get("name") for f in c_cosim.find("SourceFiles")] == ["cosimulation.c",
                                                                    f"{name}.c"]
    # names, value references, units as fmpy reads them
    c_vars = read_model_description(str(built["compiled"][name])).modelVariables
    py_vars = read_model_description(str(built["python"][name])).modelVariables
    assert [(v.name, v.valueReference, v.type, v.causality, v.variability, v.unit, v.min,
             v.max, v.start) for v in c_vars] == \
           [(v.name, v.valueReference, v.type, v.causality, v.variability, v.unit, v.min,
             v.max, v.start) for v in py_vars]


def test_fmus_hold_binary_and_sources_and_validate(built):
    for name, path in built["compiled"].items():
        assert path.name == f"{NAMES[name]}.fmu"
        with zipfile.ZipFile(path) as z:
            names = set(z.namelist())
        assert names == {"modelDescription.xml", f"binaries/linux64/{NAMES[name]}.so",
                         *(f"sources/{f}" for f in CE.source_files(name))}
        assert validate_fmu(str(path)) == [], name
        read_model_description(str(path), validate=True)


def test_shipped_sources_compile_again_without_a_warning(built, tmp_path):
    # a source FMU: sources/ alone (with the FMI headers) builds the binary, warning-free
    for name, path in built["compiled"].items():
        folder = tmp_path / name
        with zipfile.ZipFile(path) as z:
            z.extractall(folder)
        c_files = [f for f in CE.source_files(name) if f.endswith(".c")]
        warnings = CE.compile_binary(folder / "sources", tmp_path / f"{name}.so", c_files,
                                     ["-Werror", "-Wpedantic", "-Wshadow", "-Wconversion"])
        assert warnings == "", warnings


def test_the_header_holds_the_table_bit_for_bit(built):
    with zipfile.ZipFile(built["compiled"]["governor"]) as z:
        text = z.read(f"sources/{c_header.HEADER}").decode()
    for vr, var in enumerate(governor.VARIABLES):
        assert f"    {c_header.identifier(var.name)} = {vr}," in text
    assert f"{float(2e-3).hex()} /* 0.002 */" in text          # T_filter's start
    assert "#define vr_t_sched(i) (vr_t_sched_1 + (i) - 1)" in text
    assert "#define N_t_sched 8" in text
    with zipfile.ZipFile(built["compiled"]["fan"]) as z:
        fan_text = z.read(f"sources/{c_header.HEADER}").decode()
    assert f"#define MAX_SUBSTEPS {fan.MAX_SUBSTEPS}" in fan_text
    assert f"#define SUBSTEPS_PER_PERIOD {fan.SUBSTEPS_PER_PERIOD}" in fan_text
    with pytest.raises(ValueError, match="not a C-compatible variable name"):
        c_header.identifier("w out")


def test_build_bakes_in_given_start_values(tmp_path):
    path = build_component("fan", tmp_path, {"J": 0.05, "w_start": 100.0})
    scalars = {sv.get("name"): sv.find("Real") for sv in _xml(path).find("ModelVariables")}
    assert float(scalars["J"].get("start")) == 0.05
    assert float(scalars["w"].get("start")) == 100.0          # the input follows w_start
    out = run_fmus({"fan": path}, '''
        s = raw(FMU["fan"])
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        done(values=s.getReal([s.vr["J"], s.vr["w_start"], s.vr["w"], s.vr["K"]]))
    ''')
    assert out["values"] == [0.05, 100.0, 100.0, 2e-3]          # the binary's own starts


def test_a_bad_start_value_is_refused_before_anything_is_built(tmp_path):
    with pytest.raises(ParameterError, match=r"FanLoad: w_eps = 0\.0 rad/s is out of range"):
        build_component("fan", tmp_path, {"w_eps": 0.0})
    with pytest.raises(ValueError, match="implementation 'cython'"):
        build_component("fan", tmp_path, implementation="cython")
    assert not list(tmp_path.iterdir())


def test_a_compile_error_raises_with_gccs_message(tmp_path):
    sources = tmp_path / "sources"
    sources.mkdir()
    (sources / "broken.c").write_text("int f(void) { return undeclared_name; }\n")
    with pytest.raises(ExportError,
                       match=r"(?s)gcc failed \(exit 1\).*error: .undeclared_name. undeclared"):
        CE.compile_binary(sources, tmp_path / "broken.so", ["broken.c"])


# ---- the same numbers ---------------------------------------------------------------------------

# (component, start values, step h, steps, input name, input as a function of t)
CASES = {
    "governor, filtered, schedule with a step, torque limits hit": (
        "governor", {"n_points": 4, "t_sched[1]": 0.0, "t_sched[2]": 0.05,
                     "t_sched[3]": 0.05, "t_sched[4]": 0.2, "w_sched[1]": 30.0,
                     "w_sched[2]": 30.0, "w_sched[3]": 80.0, "w_sched[4]": 120.0,
                     "tau_max": 60.0, "tau_min": -20.0, "tau_start": 5.0},
        1e-4, 3000, "w_meas", "30 + 40*math.sin(2*math.pi*7*t) + 5*math.sin(2*math.pi*1650*t)"),
    "governor, unfiltered": (
        "governor", {"T_filter": 0.0, "tau_max": 400.0, "tau_min": -200.0, "Ki": 100.0},
        1e-4, 3000, "w_meas", "31.4 + 20*math.sin(2*math.pi*3*t)"),
    "fan, no inertia, drag through zero speed": (
        "fan", {"tau_0": 2.0, "K": 5e-4}, 1e-4, 3000, "w", "50*math.sin(2*math.pi*3*t)"),
    "fan, inertia, one substep": (
        "fan", {"tau_0": 2.0, "K": 5e-4, "J": 0.2, "k_shaft": 2e4, "w_start": 20.0},
        1e-4, 3000, "w", "20 + 100*math.sin(2*math.pi*2*t)"),
    "fan, stiff shaft, 15 substeps a step": (
        "fan", {"tau_0": 1.0, "K": 2e-3, "J": 0.05, "k_shaft": 1e6, "c_shaft": 2.0},
        1e-3, 2000, "w", "31.4 - 60*t + 3*math.sin(2*math.pi*40*t)"),
    "clock, steps that divide the window": ("clock", {"window": 5e-3}, 1e-4, 3000, None, None),
    "clock, steps that pass boundaries": ("clock", {"window": 5e-3}, 3e-4, 2000, None, None),
}


def _side_by_side(built, case) -> dict:
    name, start, h, n, input_, law = CASES[case]
    return run_fmus({"compiled": built["compiled"][name], "python": built["python"][name]}, f'''
        start, h, n, input_ = {start!r}, {h!r}, {n!r}, {input_!r}
        outputs = [v.name for v in fmi.model_description(FMU["compiled"]).modelVariables
                   if v.causality == "output"]
        seen = {{}}
        statuses = {{}}
        for impl in ("compiled", "python"):
            with fmi.instance(FMU[impl], start, echo=keep, initialize=False,
                              instance_name=impl) as inst:
                rows = [fmi.get_values(inst, outputs)]            # initialization mode
                fmi.exit_initialization(inst)
                for k in range(n):
                    t = k * h
                    if input_:
                        fmi.set_value(inst, input_, {law})
                    rows.append(fmi.get_values(inst, outputs))
                    inst.time = t
                    fmi.do_step(inst, h)
                rows.append(fmi.get_values(inst, outputs))
            seen[impl] = rows
        done(seen=seen, outputs=outputs)
    ''')


@pytest.mark.parametrize("case", CASES)
def test_compiled_reproduces_pythonfmu_to_rounding(built, case):
    out = _side_by_side(built, case)
    compiled, python = out["seen"]["compiled"], out["seen"]["python"]
    assert len(compiled) == len(python) == CASES[case][3] + 2
    for name in out["outputs"]:
        c = [row[name] for row in compiled]
        p = [row[name] for row in python]
        if isinstance(p[0], (bool, int)):
            assert c == p, name                       # the clock's outputs: exactly
            continue
        scale = max(abs(x) for x in p) or 1.0
        worst = max(abs(a - b) / max(abs(b), 1e-3 * scale) for a, b in zip(c, p))
        assert worst <= REL, (name, worst)
    if CASES[case][0] == "clock" and CASES[case][2] == 3e-4:
        warnings = [m for s, m in out["logged"] if s == 1 and "without ending on it" in m]
        assert len(warnings) == 2                     # once per implementation
    else:
        assert not [m for s, m in out["logged"] if s >= 1]


# ---- FMU state ----------------------------------------------------------------------------------

def test_fmu_state_round_trips_bit_for_bit(built):
    out = run_fmus(built["compiled"], '''
        cases = {"governor": ("w_meas", 60.0, {}), "fan": ("w", 200.0, {"J": 0.05}),
                 "clock": (None, None, {"window": 2e-3})}
        result = {}
        for name, (input_, value, start) in cases.items():
            outputs = [v.name for v in fmi.model_description(FMU[name]).modelVariables
                       if v.causality == "output"]
            with fmi.instance(FMU[name], start, echo=keep) as a, \\
                    fmi.instance(FMU[name], start, echo=keep, instance_name="b") as b:
                def go(inst, n):
                    seen = []
                    for _ in range(n):
                        if input_:
                            fmi.set_value(inst, input_, value + 1e3 * inst.time)
                        fmi.do_step(inst, 1e-3)
                        seen.append(fmi.get_values(inst, outputs))
                    return seen
                go(a, 25)
                state = fmi.get_state(a)
                data = fmi.serialize_state(a, state)
                first = go(a, 20)
                fmi.set_state(a, state)
                again = go(a, 20)
                copy = fmi.deserialize_state(b, data, state.time)
                fmi.set_state(b, copy)          # another instance of the same build
                other = go(b, 20)
                fmi.set_state(b, copy)
                same_bytes = fmi.serialize_state(b, fmi.get_state(b)) == data
                fmi.free_state(a, state)
                result[name] = [first == again, first == other, same_bytes, len(data)]
        done(result=result)
    ''')
    for name, (same, same_other, same_bytes, size) in out["result"].items():
        assert same and same_other and same_bytes, name
        assert size > 32, name
    assert not [m for s, m in out["logged"] if s >= 1]


# ---- misuse: an error status, a message, and the process goes on ---------------------------------

MISUSE = '''
r = {}
mark = [0]
def seen(key, status):
    """Record a call's status and the messages it logged."""
    r[key] = [status, [m for _, m in LOGGED[mark[0]:]]]
    mark[0] = len(LOGGED)
s = raw(FMU["fan"], "fan")
c = s.component
K, W, TAU = s.vr["K"], s.vr["w"], s.vr["tau"]
value = reals(0.0)

seen("get_in_instantiated", call(s, "fmi2GetReal", c, vrs(K), 1, value))
call(s, "fmi2SetupExperiment", c, 0, 0.0, 0.0, 1, 0.01)
call(s, "fmi2EnterInitializationMode", c)

# no instance, null pointers
seen("null_component", call(s, "fmi2DoStep", None, 0.0, 1e-3, 1))
seen("null_vr", call(s, "fmi2GetReal", c, None, 1, value))
seen("null_value", call(s, "fmi2SetReal", c, vrs(K), 1, None))
seen("null_state_pointer", call(s, "fmi2GetFMUstate", c, None))
seen("null_size", call(s, "fmi2SerializedFMUstateSize", c, None, None))
seen("no_values_is_fine", call(s, "fmi2SetReal", c, None, 0, None))

# values refused in initialization mode; exitInitializationMode refuses until fmi2Reset
seen("unknown_vr", call(s, "fmi2GetReal", c, vrs(9999), 1, value))
r["unknown_vr_value"] = value[0]
seen("wrong_type", call(s, "fmi2GetInteger", c, vrs(K), 1, ints(0)))
seen("set_output", call(s, "fmi2SetReal", c, vrs(TAU), 1, reals(1.0)))
seen("nan", call(s, "fmi2SetReal", c, vrs(K), 1, reals(math.nan)))
seen("inf", call(s, "fmi2SetReal", c, vrs(W), 1, reals(math.inf)))
seen("out_of_range", call(s, "fmi2SetReal", c, vrs(K), 1, reals(-1.0)))
call(s, "fmi2GetReal", c, vrs(K), 1, value)
r["K_kept"] = value[0]
seen("exit_refused", call(s, "fmi2ExitInitializationMode", c))
seen("string", call(s, "fmi2GetString", c, vrs(0), 1, (fmi2String * 1)()))
seen("category", call(s, "fmi2SetDebugLogging", c, 1, 1, (fmi2String * 1)(b"logNothing")))
seen("reset", call(s, "fmi2Reset", c))
call(s, "fmi2SetupExperiment", c, 0, 0.0, 0.0, 1, 0.003)
call(s, "fmi2EnterInitializationMode", c)
seen("exit_after_reset", call(s, "fmi2ExitInitializationMode", c))
state = fmi2FMUstate()
seen("get_state", call(s, "fmi2GetFMUstate", c, byref(state)))

# calls in the wrong mode, steps at the wrong time, too long, not positive
seen("exit_again", call(s, "fmi2ExitInitializationMode", c))
seen("setup_after_init", call(s, "fmi2SetupExperiment", c, 0, 0.0, 0.0, 0, 0.0))
seen("step_zero", call(s, "fmi2DoStep", c, 0.0, 0.0, 1))
seen("step_negative", call(s, "fmi2DoStep", c, 0.0, -1e-3, 1))
seen("step_nan", call(s, "fmi2DoStep", c, 0.0, math.nan, 1))
seen("wrong_time", call(s, "fmi2DoStep", c, 0.5, 1e-3, 1))
seen("steps", [call(s, "fmi2DoStep", c, k * 1e-3, 1e-3, 1) for k in range(3)])
seen("past_stop", call(s, "fmi2DoStep", c, 3e-3, 1e-3, 1))

# refused in step mode: a fixed parameter, an input out of range; a valid state revives it
seen("fixed_parameter", call(s, "fmi2SetReal", c, vrs(K), 1, reals(1e-3)))
seen("step_refused", call(s, "fmi2DoStep", c, 3e-3, 1e-4, 1))
seen("set_state", call(s, "fmi2SetFMUstate", c, state))
seen("step_after_restore", call(s, "fmi2DoStep", c, 0.0, 1e-3, 1))
seen("input_out_of_range", call(s, "fmi2SetReal", c, vrs(W), 1, reals(2e4)))
seen("step_refused_again", call(s, "fmi2DoStep", c, 1e-3, 1e-3, 1))
seen("set_state_again", call(s, "fmi2SetFMUstate", c, state))
seen("terminate", call(s, "fmi2Terminate", c))
seen("step_after_terminate", call(s, "fmi2DoStep", c, 0.0, 1e-3, 1))
seen("terminate_again", call(s, "fmi2Terminate", c))
seen("cancel", call(s, "fmi2CancelStep", c))
seen("directional", call(s, "fmi2GetDirectionalDerivative", c, None, 0, None, 0, None, None))
status = (c_int * 1)()
seen("status", call(s, "fmi2GetStatus", c, 0, status))

# FMU states: corrupt, foreign, not ours, freed twice
size = c_size_t()
call(s, "fmi2SerializedFMUstateSize", c, state, byref(size))
buffer = create_string_buffer(size.value)
call(s, "fmi2SerializeFMUstate", c, state, buffer, size)
data = bytes(buffer.raw)
r["size"] = size.value
def deserialize(slave, blob):
    out = fmi2FMUstate()
    st = call(slave, "fmi2DeSerializeFMUstate", slave.component, blob, len(blob), byref(out))
    return st, out
seen("short", deserialize(s, data[:-1])[0])
seen("magic", deserialize(s, b"X" + data[1:])[0])
seen("version", deserialize(s, data[:4] + struct.pack("<I", 99) + data[8:])[0])
other = raw(FMU["other"], "other")
call(other, "fmi2SetupExperiment", other.component, 0, 0.0, 0.0, 0, 0.0)
call(other, "fmi2EnterInitializationMode", other.component)
call(other, "fmi2ExitInitializationMode", other.component)
foreign, foreign_bytes = serialized_state(other)
seen("foreign_bytes", deserialize(s, foreign_bytes)[0])
seen("foreign_pointer", call(s, "fmi2SetFMUstate", c, foreign))
at = 32 + 8 * K        # the Snapshot: a 32-byte header, then Model.v by value reference
st, bad = deserialize(s, data[:at] + struct.pack("<d", math.nan) + data[at + 8:])
r["bad_value_deserialized"] = st
seen("bad_value_restored", call(s, "fmi2SetFMUstate", c, bad))
seen("garbage_pointer", call(s, "fmi2SetFMUstate", c, c_void_p(id(data))))
seen("free", call(s, "fmi2FreeFMUstate", c, byref(fmi2FMUstate(bad.value))))
seen("free_again", call(s, "fmi2FreeFMUstate", c, byref(fmi2FMUstate(bad.value))))

# the instance goes on: reset, and a whole run
call(s, "fmi2Reset", c)
call(s, "fmi2SetupExperiment", c, 0, 0.0, 0.0, 0, 0.0)
call(s, "fmi2EnterInitializationMode", c)
call(s, "fmi2ExitInitializationMode", c)
seen("alive", [call(s, "fmi2DoStep", c, k * 1e-3, 1e-3, 1) for k in range(100)])

# a start time that is not a number: refused, so is the initialization
u = raw(FMU["fan"], "nan_start")
seen("nan_start", call(u, "fmi2SetupExperiment", u.component, 0, 0.0, math.nan, 0, 0.0))
call(u, "fmi2EnterInitializationMode", u.component)
seen("nan_start_exit", call(u, "fmi2ExitInitializationMode", u.component))

# instantiation refused: wrong GUID, model exchange, no name
fn = s._functions["fmi2Instantiate"]
r["bad_guid"] = fn(b"x", 1, b"{not-the-guid}", b"", byref(s._keep), 0, 0) is None
r["model_exchange"] = fn(b"x", 0, s.md.guid.encode(), b"", byref(s._keep), 0, 0) is None
r["no_name"] = fn(None, 1, s.md.guid.encode(), b"", byref(s._keep), 0, 0) is None
r["no_callbacks"] = fn(b"x", 1, s.md.guid.encode(), b"", None, 0, 0) is None
seen("instantiate", 0)
'''


def test_misuse_returns_an_error_status_and_the_process_goes_on(built):
    out = run_fmus({"fan": built["compiled"]["fan"], "other": built["other"]}, MISUSE
                   + "\ndone(r=r)\n")
    r = out["r"]
    OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3

    def status(key, expected, *texts):
        got, messages = r[key]
        assert got == expected, (key, got, messages)
        for text in texts:
            assert any(text in m for m in messages), (key, text, messages)

    status("null_component", ERROR)
    status("null_vr", ERROR, "fmi2GetReal: vr is NULL")
    status("null_value", ERROR, "fmi2SetReal: value is NULL")
    status("null_state_pointer", ERROR, "fmi2GetFMUstate: FMUstate is NULL")
    status("null_size", ERROR, "size is NULL")
    status("no_values_is_fine", OK)
    status("get_in_instantiated", ERROR, "fmi2GetReal called in instantiated: allowed only in "
                                         "initialization mode, step mode, terminated")
    status("unknown_vr", ERROR, "value reference 9999 is no variable (this FMU's value "
                                "references are 0..10)")
    assert r["unknown_vr_value"] == 0.0
    status("wrong_type", ERROR, "value reference 0 is K, not a Integer")
    status("set_output", ERROR, "tau is an output: it cannot be set (nothing set)")
    status("nan", ERROR, "refused: K = nan: expected a finite number in [0, 1000] N.m.s2/rad2")
    status("inf", ERROR, "refused: w = inf: expected a finite number in [-10000, 10000] rad/s")
    status("out_of_range", ERROR, "refused: K = -1.0 N.m.s2/rad2 is out of range: allowed "
                                  "[0, 1000] N.m.s2/rad2")
    assert r["K_kept"] == 2e-3
    status("exit_refused", ERROR, "not initialized: refused: K = nan")   # the first refusal
    status("string", ERROR, "this FMU has no String variables")
    status("category", ERROR, "no log category logNothing")
    status("reset", OK)
    status("exit_after_reset", OK)
    status("exit_again", ERROR, "fmi2ExitInitializationMode called in step mode")
    status("setup_after_init", ERROR, "fmi2SetupExperiment called in step mode")
    for key in ("step_zero", "step_negative", "step_nan"):
        status(key, ERROR, "communication step size must be positive and finite")
    status("wrong_time", ERROR, "the step starts at t = 0.5 s but the model is at t = 0.0 s")
    status("steps", [OK] * 3)
    status("past_stop", ERROR, "doStep to t = 0.004 s passes the stopTime 0.003 s")
    status("get_state", OK)
    status("fixed_parameter", ERROR, "refused: K is a fixed parameter: it can only be set "
                                     "before initialization")
    status("step_refused", ERROR, "doStep not taken: refused: K is a fixed parameter")
    status("set_state", OK)
    status("step_after_restore", OK)
    status("input_out_of_range", ERROR, "refused: w = 20000.0 rad/s is out of range: allowed "
                                        "[-10000, 10000] rad/s")
    status("step_refused_again", ERROR, "doStep not taken: refused: w = 20000.0")
    status("set_state_again", OK)
    status("terminate", OK)
    status("step_after_terminate", ERROR, "fmi2DoStep called in terminated")
    status("terminate_again", ERROR, "fmi2Terminate called in terminated")
    status("cancel", ERROR, "there is no step to cancel")
    status("directional", ERROR, "providesDirectionalDerivative is false")
    status("status", DISCARD, "doStep never returns fmi2Pending")
    assert r["size"] > 32 + 8 * 11
    status("short", ERROR, f"{r['size'] - 1} bytes are not a FanLoad FMU state")
    status("magic", ERROR, "not a FanLoad FMU state of version 1")
    status("version", ERROR, "not a FanLoad FMU state of version 1: magic 0x43475453, "
                             "version 99")
    status("foreign_bytes", ERROR, "the state was taken from another FMU or build")
    status("foreign_pointer", ERROR, "is not a state of this instance")
    assert r["bad_value_deserialized"] == OK           # the header is right: read, not used
    status("bad_value_restored", ERROR, "setFMUstate: K = nan: expected a finite number",
           "the instance keeps its state")
    status("garbage_pointer", ERROR, "is not a state of this instance")
    status("free", OK)
    status("free_again", ERROR, "fmi2FreeFMUstate: FMUstate")
    status("alive", [OK] * 100)
    status("nan_start", ERROR, "setupExperiment: start time nan is not a finite number")
    status("nan_start_exit", ERROR, "not initialized: setupExperiment: start time nan")
    assert r["bad_guid"] and r["model_exchange"] and r["no_name"] and r["no_callbacks"]
    status("instantiate", OK, "fmuGUID {not-the-guid} is not this build's",
           "is a co-simulation FMU only", "instanceName is NULL or empty")
    statuses = [v[0] for v in r.values() if isinstance(v, list)]
    assert 4 not in statuses and 4 not in sum((x for x in statuses if isinstance(x, list)), [])


def test_physics_refusals_and_warnings_reach_the_master(built):
    out = run_fmus(built["compiled"], '''
        r = {}
        # a fan whose shaft needs too many RK4 substeps for the step: discarded, state kept;
        # the same step made smaller is taken
        f = raw(FMU["fan"], "stiff")
        vr = f.vr
        call(f, "fmi2SetReal", f.component, vrs(vr["J"], vr["k_shaft"]), 2,
             reals(1e-9, 1e12))
        call(f, "fmi2SetupExperiment", f.component, 0, 0.0, 0.0, 0, 0.0)
        call(f, "fmi2EnterInitializationMode", f.component)
        call(f, "fmi2ExitInitializationMode", f.component)
        r["big"] = call(f, "fmi2DoStep", f.component, 0.0, 1e-3, 1)
        r["small"] = call(f, "fmi2DoStep", f.component, 0.0, 1e-6, 1)
        # the clock warns once when a step passes a boundary without ending on it
        k = raw(FMU["clock"], "clock")
        call(k, "fmi2SetupExperiment", k.component, 0, 0.0, 0.0, 0, 0.0)
        call(k, "fmi2EnterInitializationMode", k.component)
        call(k, "fmi2ExitInitializationMode", k.component)
        r["clock"] = [call(k, "fmi2DoStep", k.component, i * 3e-3, 3e-3, 1) for i in range(5)]
        # a governor whose parameters break a rule: refused at exitInitializationMode
        g = raw(FMU["governor"], "governor")
        call(g, "fmi2SetupExperiment", g.component, 0, 0.0, 0.0, 0, 0.0)
        call(g, "fmi2EnterInitializationMode", g.component)
        call(g, "fmi2SetReal", g.component, vrs(g.vr["tau_min"], g.vr["tau_max"]), 2,
             reals(10.0, 5.0))
        out = reals(-1.0)
        r["initial_tau"] = [call(g, "fmi2GetReal", g.component, vrs(g.vr["tau"]), 1, out),
                            out[0]]
        r["n_points"] = call(g, "fmi2SetInteger", g.component, vrs(g.vr["n_points"]), 1,
                             ints(9))
        r["exit"] = call(g, "fmi2ExitInitializationMode", g.component)
        done(r=r, messages=[[st, m] for st, m in LOGGED])
    ''')
    r, messages = out["r"], out["messages"]
    assert r["big"] == 2 and r["small"] == 0
    assert any(st == 2 and "needs 1.01e+08 RK4 substeps" in m and "more than 1000000" in m
               for st, m in messages), messages
    assert r["clock"] == [0, 1, 0, 0, 0]             # the step 3-6 ms passes 5 ms: warned once
    assert sum("without ending on it" in m for _, m in messages) == 1
    assert r["initial_tau"] == [1, 0.0]              # 0 shown, with a warning saying why
    assert any("cannot compute the initial outputs (0 shown): tau_min = 10.0 N.m is above "
               "tau_max = 5.0 N.m" in m for _, m in messages)
    assert r["n_points"] == 3 and any("n_points = 9 is out of range: allowed [1, 8]" in m
                                      for _, m in messages)
    assert r["exit"] == 3


def test_outputs_in_initialization_mode_are_the_pythonfmu_ones(built):
    # the provisional outputs of a model initialized aside, from the values set so far
    body = '''
        seen = {}
        for impl in ("compiled", "python"):
            fmu = FMU[impl]
            with fmi.instance(fmu, {"tau_start": 5.0, "T_filter": 0.0}, echo=keep,
                              initialize=False) as inst:
                a = fmi.get_values(inst, ["tau", "w_set", "w_error"])
                fmi.set_value(inst, "w_meas", 30.0)
                seen[impl] = [a, fmi.get_values(inst, ["tau", "w_error"])]
        done(seen=seen)
    '''
    out = run_fmus({"compiled": built["compiled"]["governor"],
                    "python": built["python"]["governor"]}, body)
    assert out["seen"]["compiled"] == out["seen"]["python"]


FUZZ = '''
import random
OK_STATUSES = {0, 1, 2, 3}
statuses = {}
for name in ("governor", "fan", "clock"):
    n_vars = len(read_model_description(FMU[name]).modelVariables)
    for seed in range(SEQUENCES):
        rng = random.Random(seed)
        print(f"{name} seed {seed}", file=sys.stderr, flush=True)
        s = raw(FMU[name], f"{name}{seed}")
        c, states, freed, data = s.component, [], [], None
        t = 0.0
        if rng.random() < 0.7:          # most sequences start from step mode
            call(s, "fmi2SetupExperiment", c, 0, 0.0, 0.0, 0, 0.0)
            call(s, "fmi2EnterInitializationMode", c)
            call(s, "fmi2ExitInitializationMode", c)
        for _ in range(CALLS):
            x = rng.choice([0.0, 1e-3, -1.0, 2.5, 1e5, 1e300, math.nan, math.inf, -math.inf,
                            rng.uniform(-1e4, 1e4)])
            vr = rng.choice([rng.randrange(n_vars), n_vars, 2**32 - 1])
            call_ = rng.choice(["setup", "enter", "exit", "step", "step_bad", "terminate",
                                "reset", "set_real", "set_int", "set_bool", "get_real",
                                "get_int", "get_bool", "null", "get_state", "set_state",
                                "free_state", "set_freed", "serialize", "garbage_bytes",
                                "corrupt_bytes"])
            if call_ == "setup":
                st = call(s, "fmi2SetupExperiment", c, 0, 0.0, 0.0, rng.random() < 0.5, x)
            elif call_ == "enter":
                st = call(s, "fmi2EnterInitializationMode", c)
            elif call_ == "exit":
                st = call(s, "fmi2ExitInitializationMode", c)
            elif call_ == "step":
                st = call(s, "fmi2DoStep", c, t, 1e-3, 1)
                t += 1e-3 if st <= 1 else 0.0
            elif call_ == "step_bad":
                st = call(s, "fmi2DoStep", c, t + x, x, 1)
            elif call_ == "terminate":
                st = call(s, "fmi2Terminate", c)
            elif call_ == "reset":
                st = call(s, "fmi2Reset", c)
                t = 0.0
            elif call_ == "set_real":
                st = call(s, "fmi2SetReal", c, vrs(vr), 1, reals(x))
            elif call_ == "set_int":
                st = call(s, "fmi2SetInteger", c, vrs(vr), 1,
                          ints(int(x) if math.isfinite(x) and abs(x) < 2**31 else -7))
            elif call_ == "set_bool":
                st = call(s, "fmi2SetBoolean", c, vrs(vr), 1, ints(rng.choice([0, 1, 2, -1])))
            elif call_ == "get_real":
                st = call(s, "fmi2GetReal", c, vrs(vr), 1, reals(0.0))
            elif call_ == "get_int":
                st = call(s, "fmi2GetInteger", c, vrs(vr), 1, ints(0))
            elif call_ == "get_bool":
                st = call(s, "fmi2GetBoolean", c, vrs(vr), 1, ints(0))
            elif call_ == "null":
                st = call(s, rng.choice(["fmi2GetReal", "fmi2SetReal", "fmi2GetInteger"]),
                          rng.choice([c, None]), None, 3, None)
            elif call_ == "get_state":
                state = fmi2FMUstate()
                st = call(s, "fmi2GetFMUstate", c, byref(state))
                if st == 0:
                    states.append(state)
            elif call_ == "set_state":
                st = call(s, "fmi2SetFMUstate", c, states[-1] if states else None)
            elif call_ == "free_state":
                if states:
                    state = states.pop(rng.randrange(len(states)))
                    freed.append(state.value)
                    st = call(s, "fmi2FreeFMUstate", c, byref(state))
                else:
                    st = call(s, "fmi2FreeFMUstate", c, None)
            elif call_ == "set_freed":
                st = call(s, "fmi2SetFMUstate", c, c_void_p(freed[-1]) if freed else None)
            elif call_ == "serialize" and states:
                size = c_size_t()
                st = call(s, "fmi2SerializedFMUstateSize", c, states[-1], byref(size))
                buffer = create_string_buffer(max(size.value, 1))
                st = max(st, call(s, "fmi2SerializeFMUstate", c, states[-1], buffer, size))
                data = bytes(buffer.raw)
            elif call_ in ("garbage_bytes", "corrupt_bytes") and data:
                blob = (bytes(rng.randrange(256) for _ in data) if call_ == "garbage_bytes"
                        else bytearray(data))
                if call_ == "corrupt_bytes":
                    i = rng.randrange(32, len(blob) - 8)
                    blob[i:i + 8] = struct.pack("<d", x)
                state = fmi2FMUstate()
                st = call(s, "fmi2DeSerializeFMUstate", c, bytes(blob), len(blob),
                          byref(state))
                if st == 0:
                    states.append(state)
                    st = call(s, "fmi2SetFMUstate", c, state)
            else:
                st = 0
            assert st in OK_STATUSES, (name, seed, call_, st)
            statuses[st] = statuses.get(st, 0) + 1
        s.freeInstance()
        LOGGED[:] = [m for m in LOGGED if m[0] >= 4]      # keep what the test looks for
done(statuses=statuses)
'''


def test_random_call_sequences_never_crash_or_go_fatal(built):
    # seeded random sequences of good and bad calls (bad values, value references, modes,
    # null pointers, freed, corrupt and random FMU states) on fresh instances of each FMU;
    # a crash ends the subprocess, whose stderr then names the component and seed
    out = run_fmus(built["compiled"], "SEQUENCES, CALLS = 300, 40\n" + FUZZ)
    statuses = {int(k): v for k, v in out["statuses"].items()}
    assert set(statuses) <= {0, 1, 2, 3}
    assert statuses[0] > 1000 and statuses[3] > 1000      # both good and refused calls ran
    assert not [m for s, m in out["logged"] if s >= 4]
