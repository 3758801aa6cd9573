"""Running FMU calls in a fresh interpreter, for the component tests: a script made of a
prelude (imports and helpers, with {root} and {fmus} filled in) and a test's body, which ends
with done(...) printing "RESULT <json>". A fresh process per script, because a crash must fail
the test and not the test run, and because the process ends with os._exit (pythonfmu 0.7's
teardown)."""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_script(prelude: str, fmus: dict, body: str, timeout: float) -> dict:
    """Run prelude + body; the RESULT line as a dict, with the process's stderr."""
    script = (prelude.format(root=str(ROOT), fmus={k: str(v) for k, v in fmus.items()})
              + "try:\n" + textwrap.indent(textwrap.dedent(body), "    ")
              + "\nexcept BaseException:\n    traceback.print_exc()\n    sys.stderr.flush()\n"
              "    os._exit(1)\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)
    assert proc.returncode == 0, f"exit {proc.returncode}: {proc.stderr[-3000:]}"
    line = [x for x in proc.stdout.splitlines() if x.startswith("RESULT ")]
    assert line, proc.stdout[-2000:] + proc.stderr[-2000:]
    return {**json.loads(line[-1][7:]), "stderr": proc.stderr}


def comparable(element: ET.Element, attributes=()) -> tuple:
    """An XML element as comparable data, leaving out `attributes` of its own."""
    attrib = {k: v for k, v in element.attrib.items() if k not in attributes}
    return element.tag, attrib, tuple(comparable(child) for child in element)


def assert_like_the_pythonfmu_build(built: ET.Element, python: ET.Element, tool: str,
                                    kind: str) -> ET.Element:
    """A compiled build's modelDescription is its pythonfmu build's but for what must differ:
    guid, date, generationTool (starting with `tool`), the description's last words
    (", pythonfmu)" -> `kind`), needsExecutionTool (false) and SourceFiles. Returns the
    compiled build's CoSimulation element."""
    for part in ("ModelVariables", "UnitDefinitions", "ModelStructure", "DefaultExperiment",
                 "LogCategories"):
        assert comparable(built.find(part)) == comparable(python.find(part)), part
    differ = ("guid", "generationTool", "generationDateAndTime", "description")
    assert comparable(built, differ)[1] == comparable(python, differ)[1]
    assert built.get("generationTool").startswith(tool)
    assert built.get("description") == python.get("description").replace(", pythonfmu)",
                                                                          kind)
    cosim, python_cosim = built.find("CoSimulation"), python.find("CoSimulation")
    assert cosim.get("needsExecutionTool") == "false"
    assert comparable(cosim, ["needsExecutionTool"])[1] == \
        comparable(python_cosim, ["needsExecutionTool"])[1]
    return cosim


def model_description_xml(path: Path) -> ET.Element:
    """The modelDescription.xml of an FMU, parsed."""
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


# A prelude for raw FMI calls: raw(path) instantiates an FMU2Slave that keeps every logged
# message in LOGGED; call(slave, "fmi2...", ...) reaches its C functions and returns the status.
RAW_PRELUDE = '''
import json, math, os, struct, sys, traceback
from ctypes import byref, c_int, c_size_t, c_void_p, create_string_buffer
sys.path.insert(0, {root!r})
from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Slave, fmi2Boolean, fmi2FMUstate, fmi2Integer, fmi2Real,
                       fmi2String, fmi2ValueReference)
from harness import fmi
FMU = {fmus!r}
LOGGED = []
EXTRACTED = {{}}
def keep(status, text):
    LOGGED.append((int(status), text))
def done(**result):
    result["logged"] = LOGGED
    print("RESULT " + json.dumps(result), flush=True)
    os._exit(0)
def raw(path, name="raw", logging_on=False):
    """An instantiated FMU2Slave, every message kept in LOGGED; call(...) reaches its raw C
    functions, which return their status instead of raising. (pythonfmu 0.7 forwards no
    message with logging_on False; a C FMU forwards every one that explains a status.)"""
    if path not in EXTRACTED:                 # each FMU read and extracted once
        EXTRACTED[path] = read_model_description(path), extract(path)
    md, folder = EXTRACTED[path]
    slave = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    callbacks = fmi._callbacks([], keep)
    slave.instantiate(callbacks=callbacks, loggingOn=logging_on)
    slave._keep = callbacks
    slave.vr = {{v.name: v.valueReference for v in md.modelVariables}}
    slave.md = md
    return slave
def call(slave, function, *args):
    return int(slave._functions[function](*args))
def serialized_state(slave):
    """(a new FMU state of the slave's present state, its serialized bytes), by raw calls."""
    state = fmi2FMUstate()
    call(slave, "fmi2GetFMUstate", slave.component, byref(state))
    size = c_size_t()
    call(slave, "fmi2SerializedFMUstateSize", slave.component, state, byref(size))
    buffer = create_string_buffer(size.value)
    call(slave, "fmi2SerializeFMUstate", slave.component, state, buffer, size)
    return state, buffer.raw
def vrs(*x):
    return (fmi2ValueReference * len(x))(*x)
def reals(*x):
    return (fmi2Real * len(x))(*x)
def ints(*x):
    return (fmi2Integer * len(x))(*x)
'''
