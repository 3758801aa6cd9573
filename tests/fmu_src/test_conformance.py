"""Misuse of the FMU through raw FMI 2.0 calls, as a compliance tester makes it, on both builds
(the native FMU and the pythonfmu one): each case in a process of its own under a timeout, so
a crash or a hang fails the case instead of the suite.

A case is a script run against the FMU with fmpy's FMU2Slave (logging on, every message kept);
it prints one JSON line of what it saw. The process must end by itself (no signal, no hang),
and the misuse must be answered with a message naming it, the instance going on where it
can. What each wrong call returns is checked against ANSWERS: for the native build the
standard's status (fmi2Error from the call itself); for the pythonfmu build what pythonfmu 0.7
lets a slave return (fmi2OK or fmi2Discard, the error logged; docs/fmi.md, "FMI calls").
"""
from __future__ import annotations

import json
import struct
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from fmu_src.crossgear_core import layout as L      # the state's layout (pure Python)
from fmu_src.crossgear_core import variables as V
from fmu_src.native import fmu_header
from harness.build import build_fmu
from tests.example_worker import ExampleWorker
from tests.paths import ROOT

TIMEOUT = 120            # s: a case takes 1-3 s; far longer is a hang
BACKENDS = ("native", "pythonfmu")

# What each build answers to each wrong call: "ok", "discard" or "error" (fmpy raises for the
# last two). The native build answers as FMI 2.0 asks; pythonfmu 0.7 frees the slave on any
# exception, so its slave logs the error and answers the nearest safe status. docs/fmi.md's table
# "FMI calls: what the FMU answers when a call is wrong" has these two columns.
ANSWERS = {
    "getReal of an unknown value reference": {"native": "error", "pythonfmu": "ok"},
    "getReal of an Integer": {"native": "error", "pythonfmu": "ok"},
    "setReal of an unknown value reference": {"native": "error", "pythonfmu": "ok"},
    "getString / setString": {"native": "error", "pythonfmu": "ok"},
    "setReal out of range": {"native": "error", "pythonfmu": "ok"},
    # after fmi2Error the standard lets an instance go on only from fmi2Reset or a restored
    # state: the native build holds a refused value's error until then
    "exitInitializationMode after a refused value": {"native": "error", "pythonfmu": "ok"},
    "doStep after a refused value": {"native": "error", "pythonfmu": "discard"},
    "exitInitializationMode without a start equilibrium": {"native": "error",
                                                           "pythonfmu": "ok"},
    "doStep without a start equilibrium": {"native": "error", "pythonfmu": "discard"},
    "restoring unreadable state bytes": {"native": "error", "pythonfmu": "ok"},
    "restoring a corrupt state": {"native": "error", "pythonfmu": "ok"},
    "restoring a state of another build": {"native": "error", "pythonfmu": "ok"},
    "exitInitializationMode a second time": {"native": "error", "pythonfmu": "ok"},
    "doStep after terminate": {"native": "error", "pythonfmu": "discard"},
    "doStep past the stopTime": {"native": "error", "pythonfmu": "discard"},
    "doStep at a wrong communication point": {"native": "error", "pythonfmu": "discard"},
}

# The native FMU state's bytes (fmu_src/components/c/cosimulation.c, Snapshot): a 24-byte
# header (magic, version, component id, size), the mode (int32, padded to 8), then Model: the
# values v by value reference, the model's own numbers x (gear.c: S, then C, ...), t and the
# start time, all doubles.
NATIVE_STATE = {
    "v": 32, "x": 32 + 8 * len(V.VARIABLES), "n_x": fmu_header.STATE_SIZE,
    "size": 32 + 8 * (len(V.VARIABLES) + fmu_header.STATE_SIZE + 2),
    "N_S": L.N_S, "N_C": L.N_C,
    "parameter_vr": [V.VARIABLES.index(v) for v in sorted(V.of(V.PARAMETER),
                                                           key=lambda v: v.slot)],
}

PRELUDE = '''
import json, os, struct, sys, threading
from ctypes import byref
sys.path.insert(0, {root!r})
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from harness import fmi
FMU, BACKEND, NATIVE_STATE = {fmu!r}, {backend!r}, {native_state!r}
md = read_model_description(FMU)
folder = extract(FMU)
vr = {{v.name: v.valueReference for v in md.modelVariables}}
logged = []
def logger(component, name, status, category, message):
    logged.append((int(status), message.decode("utf-8", "replace")))
def make(name="case", fmu=None):
    m, f = (md, folder) if fmu is None else (read_model_description(fmu), extract(fmu))
    slave = FMU2Slave(guid=m.guid, unzipDirectory=f,
                      modelIdentifier=m.coSimulation.modelIdentifier, instanceName=name)
    callbacks = fmi._callbacks([], None)
    callbacks.logger = fmi.fmi2CallbackLoggerTYPE(logger)
    slave.instantiate(callbacks=callbacks, loggingOn=True)
    slave._keep = callbacks
    return slave
def ready(slave, stop=None):
    slave.setupExperiment(startTime=0.0, stopTime=stop)
    slave.setInteger([vr["mesh_phase_source"]], [0])
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave
def answer(exc):
    status = getattr(exc, "status", None)
    if status in (2, 3, 4):
        return ["discard", "error", "fatal"][status - 2]
    return type(exc).__name__ + ": " + str(exc)
def attempt(function, *args):
    """[the status, what the call gave]: "ok" or the status fmpy raised for."""
    try:
        return ["ok", function(*args)]
    except Exception as exc:
        return [answer(exc), None]
def step(slave, t, h):
    return attempt(slave.doStep, t, h)[0]
def restore(slave, data):
    """Deserialize and set a state: "ok", or the status of the call that refused it."""
    got = attempt(slave.deSerializeFMUstate, bytes(data))
    return got[0] if got[0] != "ok" else attempt(slave.setFMUstate, got[1])[0]
def unpack(data):
    """(P, C, S) of a state's bytes, as lists."""
    if BACKEND == "pythonfmu":
        model = json.loads(bytes(data).decode())["model"]
        return model["P"], model["C"], model["S"]
    k, n = NATIVE_STATE, NATIVE_STATE["N_S"]
    assert len(data) == k["size"], ("the native state's layout changed", len(data), k["size"])
    v = struct.unpack_from("<%dd" % len(md.modelVariables), data, k["v"])
    x = struct.unpack_from("<%dd" % k["n_x"], data, k["x"])
    return [v[i] for i in k["parameter_vr"]], list(x[n:n + k["N_C"]]), list(x[:n])
def pack(data, P, C, S):
    """The state's bytes with P, C and S replaced (S may be cut short: so are the bytes)."""
    if BACKEND == "pythonfmu":
        doc = json.loads(bytes(data).decode())
        doc["model"].update(P=P, C=C, S=S)
        return json.dumps(doc).encode()
    k, data = NATIVE_STATE, bytearray(data)
    for p, i in zip(P, k["parameter_vr"]):
        struct.pack_into("<d", data, k["v"] + 8 * i, p)
    x = k["x"]
    tail = data[x + 8 * (k["N_S"] + len(C)):]
    return bytes(data[:x]) + struct.pack("<%dd" % (len(S) + len(C)), *S, *C) + bytes(tail)
def done(**result):
    result["errors"] = [m for s, m in logged if s >= 3]
    print("RESULT " + json.dumps(result), flush=True)
    os._exit(0)
'''


@pytest.fixture(scope="module", params=BACKENDS)
def gear(request) -> tuple[str, Path]:
    """(backend, the baseline FMU of that build): every case runs on both."""
    fixture = "native_fmu_path" if request.param == "native" else "fmu_path"
    return request.param, request.getfixturevalue(fixture)


def prelude(gear) -> str:
    backend, fmu = gear
    return PRELUDE.format(root=str(ROOT), fmu=str(fmu), backend=backend,
                          native_state=NATIVE_STATE)


def run_case(gear, body: str, logging_on: bool = True) -> dict:
    script = prelude(gear) + textwrap.dedent(body)
    if not logging_on:
        script = script.replace("loggingOn=True", "loggingOn=False")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=TIMEOUT)
    assert proc.returncode == 0, f"exit {proc.returncode}: {proc.stderr[-2000:]}"
    line = [x for x in proc.stdout.splitlines() if x.startswith("RESULT ")]
    assert line, proc.stdout[-2000:] + proc.stderr[-2000:]
    return {**json.loads(line[-1][7:]), "stderr": proc.stderr}


def answers(gear, call: str) -> str:
    return ANSWERS[call][gear[0]]


def test_unknown_and_wrong_type_value_references_are_refused_by_name(gear):
    out = run_case(gear, '''
        s = ready(make())
        a = attempt(s.getReal, [9999]); b = attempt(s.getReal, [9999])
        c = attempt(s.getReal, [vr["mesh_phase_source"]])
        d = attempt(s.setReal, [9999], [1.0])[0]
        done(a=a, b=b, c=c, d=d, step=step(s, 0.0, 1e-3), w=s.getReal([vr["w_in"]]))
    ''')
    unknown = answers(gear, "getReal of an unknown value reference")
    assert out["a"][0] == out["b"][0] == unknown
    assert out["c"][0] == answers(gear, "getReal of an Integer")
    assert out["d"] == answers(gear, "setReal of an unknown value reference")
    if unknown == "ok":                                    # what the slave gives instead
        assert out["a"][1] == out["b"][1] == out["c"][1] == [0.0]
    assert out["step"] == "ok" and out["w"][0] > 0         # the instance goes on
    assert sum("value reference 9999 is no variable" in m for m in out["errors"]) == 3
    assert any("mesh_phase_source, not a Real" in m for m in out["errors"])


def test_a_refused_value_reaches_the_user_with_logging_off(gear):
    # fmpy's default loggingOn=False. pythonfmu forwards no message then, so the slave writes
    # the reason to stderr and repeats it with every doStep's fmi2Discard; the native build
    # refuses the set itself, always logs what explains a status (say, glue_messages.h) and
    # repeats the refusal at exitInitializationMode
    out = run_case(gear, '''
        s = make()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        set_ = attempt(s.setReal, [vr["zeta_mesh"]], [5.0])[0]
        exit_ = attempt(s.exitInitializationMode)[0]
        done(set=set_, exit=exit_, step=step(s, 0.0, 1e-3), zeta=s.getReal([vr["zeta_mesh"]]))
    ''', logging_on=False)
    refusal = "refused: zeta_mesh = 5.0 is out of range: allowed [0, 1]"
    assert out["set"] == answers(gear, "setReal out of range")
    assert out["exit"] == answers(gear, "exitInitializationMode after a refused value")
    assert out["step"] == answers(gear, "doStep after a refused value")
    if gear[0] == "native":
        assert refusal in out["errors"][0] and f"not initialized: {refusal}" in out["errors"][1]
        assert out["zeta"] == [0.02]                       # not set: the model file's value
    else:
        assert out["errors"] == [] and f"error: {refusal}" in out["stderr"]


def test_torques_without_a_static_equilibrium_are_refused_not_fatal(gear):
    # found by the call-sequence fuzzing: a small negative tau_in against the loads leaves a
    # gear held by no mesh; its start equilibrium does not exist (a singular system)
    out = run_case(gear, '''
        s = make()
        s.setReal([vr["tau_in"]], [-39.0625])
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        done(exit=attempt(s.exitInitializationMode)[0], step=step(s, 0.0, 1e-3))
    ''')
    assert out["exit"] == answers(gear, "exitInitializationMode without a start equilibrium")
    assert out["step"] == answers(gear, "doStep without a start equilibrium")
    assert any("no static start equilibrium under tau_in = -39.0625" in m
               for m in out["errors"])


def test_unreadable_state_bytes_are_refused_and_the_instance_goes_on(gear):
    out = run_case(gear, '''
        s = ready(make())
        step(s, 0.0, 1e-3)
        results, steps = [], []
        for data in (b"", b"\\x00\\xff garbage", b"[1, 2, 3]", b'{"format": 1}'):
            results.append(restore(s, data))
            steps.append(step(s, 1e-3 * (len(steps) + 1), 1e-3))
        done(results=results, steps=steps)
    ''')
    assert out["results"] == [answers(gear, "restoring unreadable state bytes")] * 4
    assert out["steps"] == ["ok"] * 4
    assert sum("not a CrossGearTrain FMU state" in m for m in out["errors"]) == 4


@pytest.mark.parametrize("damage, message", [
    ("S[17] = 1e300", "mesh phase 1e+300 rad is outside [0, 2 pi)"),
    ("S[1:13] = [float('nan')] * 12", {"pythonfmu": "S: 12 values are not finite",
                                       "native": "state field S[1] = nan is not a finite"}),
    ("S[4] = 1e9", "more than a pitch"),
    ("S[13] = 7.0", "contact modes"),
    ("P[0] = -5.0", "out of range"),               # a parameter outside its range
    # constants are derived, never trusted: pythonfmu derives them again from the
    # parameters, the native build refuses a state whose constants are not its parameters'
    ("C[:] = [1e9] * len(C)", {"pythonfmu": "RESTORED",
                               "native": "its derived constants are not those of its"}),
    ("S = S[:10]", {"pythonfmu": f"expected a list of {L.N_S} numbers",
                    "native": "are not a CrossGearTrain FMU state"}),
])
def test_a_corrupt_state_is_refused_or_repaired_never_crashes(gear, damage, message):
    out = run_case(gear, f'''
        s = ready(make())
        step(s, 0.0, 2e-3)
        good = s.getFMUstate()
        data = bytes(s.serializeFMUstate(good))
        P, C, S = unpack(data)
        {damage}
        after_restore = restore(s, pack(data, P, C, S))
        after = step(s, 2e-3, 1e-3)
        F_after = s.getReal([vr["F_mesh[1]"]])
        s.setFMUstate(good)
        again = step(s, 2e-3, 1e-3)
        done(restored=after_restore, after=after, again=again, F_after=F_after,
             F=s.getReal([vr["F_mesh[1]"]]))
    ''')
    assert out["after"] == "ok" and out["again"] == "ok" and out["F"][0] > 0
    message = message.get(gear[0]) if isinstance(message, dict) else message
    if message == "RESTORED":
        assert out["restored"] == "ok" and not out["errors"]
        assert out["F_after"] == out["F"]        # restored, with the constants rebuilt
    else:
        assert out["restored"] == answers(gear, "restoring a corrupt state")
        assert len(out["errors"]) == 1, out["errors"]
        assert message in out["errors"][0], out["errors"]
        if gear[0] == "pythonfmu":
            assert "cannot restore the FMU state" in out["errors"][0]


def test_bit_flipped_and_truncated_states_never_crash(gear):
    # 200 damaged copies of a real state (bits flipped, or cut short), each restored; then
    # the good state again: the instance must still step
    out = run_case(gear, '''
        import random
        rng = random.Random(20261215)
        s = ready(make())
        step(s, 0.0, 1e-3)
        good = s.getFMUstate()
        data = bytearray(s.serializeFMUstate(good))
        for k in range(200):
            bad = bytearray(data)
            if k % 2:
                for _ in range(1 + k % 5):
                    i = rng.randrange(len(bad))
                    bad[i] ^= 1 << rng.randrange(8)
            else:
                bad = bad[:rng.randrange(len(bad))]
            restore(s, bad)
            s.setFMUstate(good)
        done(ok=step(s, 1e-3, 1e-3))
    ''')
    assert out["ok"] == "ok"


def test_another_builds_state_is_refused(gear, tmp_path):
    other = build_fmu(ROOT / "models" / "baseline.toml", tmp_path, backend=gear[0])
    out = run_case(gear, f'''
        s = ready(make())
        step(s, 0.0, 1e-3)
        o = ready(make("other", {str(other)!r}))
        data = bytes(o.serializeFMUstate(o.getFMUstate()))
        done(restored=restore(s, data), step=step(s, 1e-3, 1e-3))
    ''')
    assert out["restored"] == answers(gear, "restoring a state of another build")
    assert out["step"] == "ok"
    assert any("another FMU or build" in m if gear[0] == "native" else
               "another build of the FMU" in m for m in out["errors"])


def test_calls_out_of_sequence_are_refused_with_a_message(gear):
    out = run_case(gear, '''
        s = ready(make())
        for k in range(20):
            step(s, k * 1e-3, 1e-3)
        t_before = s.getReal([vr["phi_in"]])[0]
        second = attempt(s.exitInitializationMode)[0]   # refused, state kept
        after_second = step(s, 20e-3, 1e-3)
        t_after = s.getReal([vr["phi_in"]])[0]
        s.terminate()
        after_terminate = step(s, 21e-3, 1e-3)
        t = make("stop")
        ready(t, stop=2e-3)
        within = step(t, 0.0, 2e-3)
        beyond = step(t, 2e-3, 1e-3)
        done(second=second, after_second=after_second, moved=t_after > t_before,
             after_terminate=after_terminate, within=within, beyond=beyond)
    ''')
    assert out["second"] == answers(gear, "exitInitializationMode a second time")
    assert out["after_second"] == "ok" and out["moved"]
    assert out["after_terminate"] == answers(gear, "doStep after terminate")
    assert out["within"] == "ok"
    assert out["beyond"] == answers(gear, "doStep past the stopTime")
    text = " | ".join(out["errors"])
    if gear[0] == "native":
        assert "fmi2ExitInitializationMode called in step mode" in text
        assert "fmi2DoStep called in terminated" in text
    else:
        assert "exitInitializationMode called again" in text
        assert "doStep after fmi2Terminate" in text
    assert "stopTime" in text


def test_strings_and_the_last_successful_time_after_a_refused_step(gear):
    # the FMU has no String variables; after a step at the wrong communication point the
    # native build says where the model is, pythonfmu 0.7 repeats the master's wrong time
    out = run_case(gear, '''
        s = ready(make())
        get, set_ = attempt(s.getString, [0])[0], attempt(s.setString, [0], ["x"])[0]
        first, wrong = step(s, 0.0, 1e-3), step(s, 0.7, 1e-3)
        last = attempt(s.getRealStatus, 2)           # fmi2LastSuccessfulTime
        done(get=get, set=set_, first=first, wrong=wrong, last=last, then=step(s, 1e-3, 1e-3))
    ''')
    assert out["get"] == out["set"] == answers(gear, "getString / setString")
    assert out["first"] == "ok" and out["then"] == "ok"       # the instance goes on
    assert out["wrong"] == answers(gear, "doStep at a wrong communication point")
    assert out["last"] == ["ok", 1e-3 if gear[0] == "native" else 0.7]
    assert sum("no String variables" in m for m in out["errors"]) == 2


def test_two_threads_instantiate_and_step_at_once(gear):
    out = run_case(gear, '''
        results = {}
        def work(name):
            try:
                s = ready(make(name))
                for k in range(50):
                    step(s, k * 1e-4, 1e-4)
                results[name] = s.getReal([vr["w_in"]])[0]
            except Exception as exc:
                results[name] = repr(exc)
        threads = [threading.Thread(target=work, args=(f"t{i}",)) for i in range(2)]
        for th in threads: th.start()
        for th in threads: th.join()
        done(results=results)
    ''')
    a, b = out["results"]["t0"], out["results"]["t1"]
    assert isinstance(a, float) and a == b, out["results"]


# ---- fuzzing values: hypothesis draws what a careless master sets --------------------------

from hypothesis import HealthCheck, given, settings           # noqa: E402
from hypothesis import strategies as st                        # noqa: E402

from fmu_src.crossgear_core.variables import VARIABLES       # noqa: E402  (the variable table)

SETTABLE = [v for v in VARIABLES if v.causality in ("parameter", "input")]
NASTY = st.one_of(st.sampled_from([float("nan"), float("inf"), -float("inf"), 0.0, -1.0,
                                   1e300, -1e300, 5e-324]),
                  st.floats(allow_nan=False, allow_infinity=False, width=64))


@pytest.fixture(scope="module")
def examples(gear):
    """One interpreter for every hypothesis example of this module, a build (tests/
    example_worker.py): a crash or a hang still fails the example that caused it."""
    worker = ExampleWorker(prelude(gear))
    yield worker
    worker.close()


def run_example(worker: ExampleWorker, body: str) -> dict:
    out = worker.run(body, TIMEOUT)
    assert "exception" not in out, out["exception"]
    return out


@pytest.mark.slow
@settings(max_examples=30, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.lists(st.tuples(st.sampled_from(range(len(SETTABLE))), NASTY, st.booleans()),
                min_size=1, max_size=12))
def test_any_values_before_and_after_initialization_never_crash(examples, settings_):
    # each setting is (variable, value, before initialization?); Integers and Booleans get
    # the value's nearest int / its truth; the instance must end by itself, and whatever it
    # refused (a set, exitInitializationMode, a step: any status but ok) must be named in an
    # error message
    cases = [(SETTABLE[i].name, SETTABLE[i].type, value, early)
             for i, value, early in settings_]
    out = run_example(examples, f'''
        cases = json.loads({json.dumps(cases)!r})
        def put(s, name, kind, value):
            ref = [vr[name]]
            if kind == "Real":
                return attempt(s.setReal, ref, [value])[0]
            elif kind == "Integer":
                return attempt(s.setInteger, ref,
                               [int(max(min(value, 2**31 - 1), -2**31)) if value == value
                                else 0])[0]
            return attempt(s.setBoolean, ref, [bool(value)])[0]
        s = make()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        calls = [put(s, name, kind, value) for name, kind, value, early in cases if early]
        calls.append(attempt(s.exitInitializationMode)[0])
        calls += [put(s, name, kind, value) for name, kind, value, early in cases
                  if not early]
        steps = [step(s, k * 1e-4, 1e-4) for k in range(3)]
        outputs = attempt(s.getReal, [v.valueReference for v in md.modelVariables
                                      if v.causality == "output" and v.type == "Real"])
        done(calls=calls, steps=steps, outputs=outputs[0],
             finite=all(x == x and abs(x) != float("inf") for x in outputs[1] or []))
    ''')
    refused = [r for r in out["calls"] + out["steps"] if r != "ok"]
    assert set(refused) <= {"discard", "error"}, out          # never fatal, never a crash
    if not refused:
        assert out["outputs"] == "ok" and (out["finite"] or out["errors"])
    else:
        assert out["errors"], out          # a refusal always says why


def test_results_do_not_depend_on_the_process_or_its_hash_seed(gear, tmp_path):
    import os
    outs = []
    for seed in ("0", "4242"):
        out = tmp_path / f"sweep-{seed}.csv"
        subprocess.run([sys.executable, "-m", "harness.cli", "sweep", "--fmu", str(gear[1]),
                        "--fmin", "1600", "--fmax", "1800", "--df", "100", "--settle", "30",
                        "--record", "20", "--no-progress", "-o", str(out)], cwd=ROOT,
                       env={**os.environ, "PYTHONHASHSEED": seed}, check=True,
                       capture_output=True, timeout=TIMEOUT)
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]


CALLS = st.sampled_from(["setup", "enter", "exit", "step", "step_bad", "get_state",
                         "set_state", "terminate", "reset", "set_input", "get"])


@pytest.mark.slow
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.lists(st.tuples(CALLS, st.floats(-1.0, 1.0)), min_size=1, max_size=25))
def test_any_call_sequence_never_crashes_or_hangs(examples, calls):
    # FMI calls in any order, with step sizes good and bad: the process must end by itself
    out = run_example(examples, f'''
        calls = json.loads({json.dumps(calls)!r})
        s = make()
        t, states, seen = 0.0, [], []
        for call, x in calls:
            try:
                if call == "setup":
                    s.setupExperiment(startTime=0.0)
                elif call == "enter":
                    s.enterInitializationMode()
                elif call == "exit":
                    s.exitInitializationMode()
                elif call == "step":
                    s.doStep(currentCommunicationPoint=t, communicationStepSize=1e-4)
                    t += 1e-4
                elif call == "step_bad":
                    s.doStep(currentCommunicationPoint=t + x, communicationStepSize=x * 1e-3)
                elif call == "get_state":
                    states.append(s.getFMUstate())
                elif call == "set_state" and states:
                    s.setFMUstate(states[-1])
                elif call == "terminate":
                    s.terminate()
                elif call == "reset":
                    s.reset()
                    t = 0.0
                elif call == "set_input":
                    s.setReal([vr["tau_in"]], [x * 1e4])
                elif call == "get":
                    s.getReal([vr["F_mesh[1]"], vr["Kd[1]"]])
                seen.append(call + ": OK")
            except Exception as exc:
                seen.append(call + ": " + type(exc).__name__ + " " + str(exc)[:80])
        done(seen=seen)
    ''')
    assert len(out["seen"]) == len(calls)
    assert not any("fatal" in s for s in out["seen"]), out["seen"]
