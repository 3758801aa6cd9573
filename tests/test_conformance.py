"""Misuse of the FMU through raw FMI 2.0 calls, as a compliance tester makes it: each case in a
process of its own under a timeout, so a crash or a hang fails the case instead of the suite.

A case is a script run against the FMU with fmpy's FMU2Slave (logging on, every message kept);
it prints one JSON line of what it saw. The process must end by itself (no signal, no hang),
and the misuse must be answered with a message naming it, the instance going on where it
can.
"""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from fmu_src.crossgear_core.layout import N_S     # the state's length (pure Python)
from harness.build import build_fmu
from tests.example_worker import ExampleWorker

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT = 120            # s: a case takes 1-3 s; far longer is a hang

PRELUDE = '''
import json, os, sys, threading
from ctypes import byref
sys.path.insert(0, {root!r})
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from harness import fmi
FMU = {fmu!r}
md = read_model_description(FMU)
folder = extract(FMU)
vr = {{v.name: v.valueReference for v in md.modelVariables}}
logged = []
def logger(component, name, status, category, message):
    logged.append((int(status), message.decode("utf-8", "replace")))
def make(name="case"):
    slave = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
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
def step(slave, t, h):
    try:
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        return "OK"
    except Exception as exc:
        return type(exc).__name__ + ": " + str(exc)
def done(**result):
    result["errors"] = [m for s, m in logged if s >= 3]
    print("RESULT " + json.dumps(result), flush=True)
    os._exit(0)
'''


def run_case(fmu: Path, body: str, logging_on: bool = True) -> dict:
    script = PRELUDE.format(root=str(ROOT), fmu=str(fmu)) + textwrap.dedent(body)
    if not logging_on:
        script = script.replace("loggingOn=True", "loggingOn=False")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=TIMEOUT)
    assert proc.returncode == 0, f"exit {proc.returncode}: {proc.stderr[-2000:]}"
    line = [x for x in proc.stdout.splitlines() if x.startswith("RESULT ")]
    assert line, proc.stdout[-2000:] + proc.stderr[-2000:]
    return {**json.loads(line[-1][7:]), "stderr": proc.stderr}


def test_unknown_and_wrong_type_value_references_are_refused_by_name(fmu_path):
    out = run_case(fmu_path, '''
        s = ready(make())
        a = s.getReal([9999]); b = s.getReal([9999]); c = s.getReal([vr["mesh_phase_source"]])
        s.setReal([9999], [1.0])
        r = step(s, 0.0, 1e-3)
        done(a=a, b=b, c=c, step=r, w=s.getReal([vr["w_in"]]))
    ''')
    assert out["a"] == out["b"] == [0.0] and out["c"] == [0.0] and out["step"] == "OK"
    assert out["w"][0] > 0
    assert any("value reference 9999 is no variable" in m for m in out["errors"])
    assert any("mesh_phase_source, not a Real" in m for m in out["errors"])


def test_a_refusal_reaches_the_user_with_logging_off(fmu_path):
    # fmpy's default loggingOn=False: pythonfmu forwards no message; the reason is on stderr
    out = run_case(fmu_path, '''
        s = make()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.setReal([vr["zeta_mesh"]], [5.0])
        s.exitInitializationMode()
        done(step=step(s, 0.0, 1e-3))
    ''', logging_on=False)
    assert out["errors"] == [] and "discard" in out["step"]
    assert "error: refused: zeta_mesh = 5.0 is out of range: allowed [0, 1]" in out["stderr"]


def test_torques_without_a_static_equilibrium_are_refused_not_fatal(fmu_path):
    # found by the call-sequence fuzzing: a small negative tau_in against the loads leaves a
    # gear held by no mesh; its start equilibrium does not exist (a singular system)
    out = run_case(fmu_path, '''
        s = make()
        s.setReal([vr["tau_in"]], [-39.0625])
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        done(step=step(s, 0.0, 1e-3))
    ''')
    assert "discard" in out["step"]
    assert any("no static start equilibrium under tau_in = -39.0625" in m
               for m in out["errors"])


def test_unreadable_state_bytes_are_refused_and_the_instance_goes_on(fmu_path):
    out = run_case(fmu_path, '''
        s = ready(make())
        step(s, 0.0, 1e-3)
        results = []
        for data in (b"", b"\\x00\\xff garbage", b"[1, 2, 3]", b'{"format": 1}'):
            state = s.deSerializeFMUstate(data)
            s.setFMUstate(state)
            results.append(step(s, 1e-3 * (len(results) + 1), 1e-3))
        done(results=results)
    ''')
    assert out["results"] == ["OK"] * 4
    assert sum("not a CrossGearTrain FMU state" in m for m in out["errors"]) == 4


@pytest.mark.parametrize("damage, message", [
    ("S[17] = 1e300", "mesh phase 1e+300 rad is outside [0, 2 pi)"),
    ("S[1:13] = [float('nan')] * 12", "are not finite"),
    ("S[4] = 1e9", "more than a pitch"),
    ("S[13] = 7.0", "contact modes"),
    ("P[0] = -5.0", None),                       # a parameter outside its range
    ("C[:] = [1e9] * len(C)", "RESTORED"),       # constants are derived, never trusted
    ("S = S[:10]", f"expected a list of {N_S} numbers"),
])
def test_a_corrupt_state_is_refused_or_repaired_never_crashes(fmu_path, damage, message):
    out = run_case(fmu_path, f'''
        s = ready(make())
        step(s, 0.0, 2e-3)
        good = s.getFMUstate()
        doc = json.loads(bytes(s.serializeFMUstate(good)).decode())
        P, C, S = doc["model"]["P"], doc["model"]["C"], doc["model"]["S"]
        {damage}
        doc["model"].update(P=P, C=C, S=S)
        bad = s.deSerializeFMUstate(json.dumps(doc).encode())
        s.setFMUstate(bad)
        after = step(s, 2e-3, 1e-3)
        s.setFMUstate(good)
        again = step(s, 2e-3, 1e-3)
        done(after=after, again=again, F=s.getReal([vr["F_mesh[1]"]]))
    ''')
    assert out["after"] == "OK" and out["again"] == "OK" and out["F"][0] > 0
    if message == "RESTORED":
        assert not out["errors"]                 # restored, with the constants rebuilt
    else:
        assert len(out["errors"]) == 1 and "cannot restore the FMU state" in out["errors"][0]
        assert message is None or message in out["errors"][0]


def test_bit_flipped_and_truncated_states_never_crash(fmu_path):
    # 200 damaged copies of a real state (bits flipped, or cut short), each restored; then
    # the good state again: the instance must still step
    out = run_case(fmu_path, '''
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
            s.setFMUstate(s.deSerializeFMUstate(bytes(bad)))
            s.setFMUstate(good)
        done(ok=step(s, 1e-3, 1e-3))
    ''')
    assert out["ok"] == "OK"


def test_another_builds_state_is_refused(fmu_path, tmp_path):
    other = build_fmu(ROOT / "models" / "baseline.toml", tmp_path, backend="pythonfmu")
    out = run_case(fmu_path, f'''
        s = ready(make())
        step(s, 0.0, 1e-3)
        md_other = read_model_description({str(other)!r})
        o = FMU2Slave(guid=md_other.guid, unzipDirectory=extract({str(other)!r}),
                      modelIdentifier=md_other.coSimulation.modelIdentifier, instanceName="o")
        cb = fmi._callbacks([], None); cb.logger = fmi.fmi2CallbackLoggerTYPE(logger)
        o.instantiate(callbacks=cb, loggingOn=True)
        ready(o)
        data = bytes(o.serializeFMUstate(o.getFMUstate()))
        s.setFMUstate(s.deSerializeFMUstate(data))
        done(step=step(s, 1e-3, 1e-3))
    ''')
    assert out["step"] == "OK"
    assert any("another build of the FMU" in m for m in out["errors"])


def test_calls_out_of_sequence_are_refused_with_a_message(fmu_path):
    out = run_case(fmu_path, '''
        s = ready(make())
        for k in range(20):
            step(s, k * 1e-3, 1e-3)
        t_before = s.getReal([vr["phi_in"]])[0]
        s.exitInitializationMode()                  # a second time: refused, state kept
        after_second = step(s, 20e-3, 1e-3)
        t_after = s.getReal([vr["phi_in"]])[0]
        s.terminate()
        after_terminate = step(s, 21e-3, 1e-3)
        t = make("stop")
        ready(t, stop=2e-3)
        within = step(t, 0.0, 2e-3)
        beyond = step(t, 2e-3, 1e-3)
        done(after_second=after_second, moved=t_after > t_before,
             after_terminate=after_terminate, within=within, beyond=beyond)
    ''')
    assert out["after_second"] == "OK" and out["moved"]
    assert out["after_terminate"].startswith("FMICallException") and out["within"] == "OK"
    assert out["beyond"].startswith("FMICallException")
    text = " | ".join(out["errors"])
    assert "exitInitializationMode called again" in text
    assert "doStep after fmi2Terminate" in text and "passes the stopTime" in text


def test_two_threads_instantiate_and_step_at_once(fmu_path):
    out = run_case(fmu_path, '''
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
def examples(fmu_path):
    """One interpreter for every hypothesis example of this module (tests/example_worker.py):
    a crash or a hang still fails the example that caused it."""
    worker = ExampleWorker(PRELUDE.format(root=str(ROOT), fmu=str(fmu_path)))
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
    # refused must be named in an error message
    cases = [(SETTABLE[i].name, SETTABLE[i].type, value, early)
             for i, value, early in settings_]
    out = run_example(examples, f'''
        cases = json.loads({json.dumps(cases)!r})
        def put(s, name, kind, value):
            ref = [vr[name]]
            if kind == "Real":
                s.setReal(ref, [value])
            elif kind == "Integer":
                s.setInteger(ref, [int(max(min(value, 2**31 - 1), -2**31)) if value == value
                                   else 0])
            else:
                s.setBoolean(ref, [bool(value)])
        s = make()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        for name, kind, value, early in cases:
            if early:
                put(s, name, kind, value)
        s.exitInitializationMode()
        for name, kind, value, early in cases:
            if not early:
                put(s, name, kind, value)
        steps = [step(s, k * 1e-4, 1e-4) for k in range(3)]
        outputs = s.getReal([v.valueReference for v in md.modelVariables
                             if v.causality == "output" and v.type == "Real"])
        done(steps=steps, finite=all(x == x and abs(x) != float("inf") for x in outputs))
    ''')
    if all(r == "OK" for r in out["steps"]):
        assert out["finite"] or out["errors"]
    else:
        assert out["errors"], out          # a refused step always says why


def test_results_do_not_depend_on_the_process_or_its_hash_seed(fmu_path, tmp_path):
    import os
    outs = []
    for seed in ("0", "4242"):
        out = tmp_path / f"sweep-{seed}.csv"
        subprocess.run([sys.executable, "-m", "harness.cli", "sweep", "--fmu", str(fmu_path),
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
