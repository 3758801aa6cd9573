"""FMI-side helpers on fmpy: read the model description, run one instance, get/set by name.

A plain functional layer in fmpy's manner over fmpy's FMU2Slave. It knows the FMU only through
its modelDescription.xml (never imports fmu_src), so it drives any build of CrossGearTrain:

    with fmi.instance("out/CrossGearTrain.fmu", {"tau_in": 200.0}) as inst:
        for _ in range(100):
            fmi.do_step(inst, 1e-3)
        print(fmi.get_value(inst, "w_in"), fmi.get_values(inst, ["F_mesh[1]", "Kd[1]"]))

instance() extracts the FMU (unless given an extracted folder), instantiates, sets start values
by name, runs setupExperiment and initialization, and in `finally` always frees the instance
and removes the folder it extracted. Failures raise FMUError with the FMU's own log messages.
"""
from __future__ import annotations

import difflib
import hashlib
import math
import shutil
import sys
import tempfile
import zipfile
from contextlib import contextmanager
from ctypes import byref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Optional, Sequence

from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.logging import addLoggerProxy
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

STATUS = ("OK", "WARNING", "DISCARD", "ERROR", "FATAL", "PENDING")


WARNING = 1

Value = float | int | bool


class FMUError(RuntimeError):
    """An FMU could not be loaded, set, stepped or restored; carries the FMU's messages."""


class UnknownVariable(FMUError):
    """A variable name the FMU does not have; the message lists close names."""


@dataclass
class Instance:
    """One running FMU instance and what the helpers need to address it by name."""

    slave: FMU2Slave
    model_description: Any
    variables: dict                       # name -> fmpy ScalarVariable
    time: float = 0.0
    messages: list = field(default_factory=list)   # (status, text) logged by the FMU
    initialized: bool = False
    broken: bool = False   # a call returned fmi2Error/fmi2Fatal: only freeInstance is allowed
    read_plans: dict = field(default_factory=dict, repr=False)   # get_values: names -> plan


@dataclass
class State:
    """An FMU state held by the FMU (fmi2GetFMUstate) and the time it was taken at."""

    handle: Any
    time: float


# ---- model description -----------------------------------------------------------------

def model_description(fmu: str | Path, validate: bool = True):
    """fmpy's ModelDescription of an FMU file or extracted folder; FMUError if unreadable."""
    try:
        return read_model_description(str(fmu), validate=validate)
    except FileNotFoundError:
        raise FMUError(f"{fmu}: no such FMU") from None
    except Exception as exc:  # fmpy raises bare Exception for invalid descriptions
        raise FMUError(f"{fmu}: cannot read the model description: {exc}") from None


def variables_by_name(md) -> dict:
    return {v.name: v for v in md.modelVariables}


def lookup(variables: Mapping[str, Any], name: str):
    """The variable `name`; UnknownVariable listing close names if there is none."""
    try:
        return variables[name]
    except KeyError:
        close = difflib.get_close_matches(name, list(variables), n=5, cutoff=0.5)
        hint = f"; close names: {', '.join(close)}" if close else ""
        raise UnknownVariable(f"no FMU variable named {name!r}{hint}") from None


def check_value(var, value) -> Value:
    """`value` converted to the variable's type and checked against its min/max."""
    if var.type == "Boolean":
        if isinstance(value, str):
            text = value.strip().lower()
            if text not in ("true", "false", "1", "0"):
                raise FMUError(f"{var.name}: expected true or false, got {value!r}")
            return text in ("true", "1")
        if value not in (0, 1, True, False):
            raise FMUError(f"{var.name}: expected a Boolean, got {value!r}")
        return bool(value)
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise FMUError(f"{var.name}: expected a number, got {value!r}") from None
    if var.type == "Integer":
        if not number.is_integer():
            raise FMUError(f"{var.name}: expected an integer, got {value!r}")
        number = int(number)
    elif not math.isfinite(number):
        raise FMUError(f"{var.name}: expected a finite number, got {value!r}")
    lo = -math.inf if var.min is None else float(var.min)
    hi = math.inf if var.max is None else float(var.max)
    if not lo <= number <= hi:
        unit = f" {var.unit}" if getattr(var, "unit", None) else ""
        raise FMUError(f"{var.name} = {value!r}{unit} is out of range: allowed "
                       f"[{lo:g}, {hi:g}]{unit}")
    return number


def settable(var) -> bool:
    return var.causality in ("parameter", "input")


def build_identity(fmu: str | Path) -> str:
    """A digest of what an FMU computes with, the same for two builds of one model by the
    same code: its resources' contents (the slave and its Python packages; the build's own
    identifiers left out) and every declared start value. Builds get a new GUID each time, so
    the GUID cannot say whether results made with one FMU hold for another."""
    digest = hashlib.sha256()
    with zipfile.ZipFile(fmu) as archive:
        for name in sorted(archive.namelist()):
            if name.startswith("resources/") and not name.endswith(
                    ("crossgear_build.json", "slavemodule.txt", "/")):   # these name the build
                digest.update(archive.read(name))
    md = model_description(fmu, validate=False)
    digest.update(repr(sorted((v.name, v.start) for v in md.modelVariables)).encode())
    return digest.hexdigest()


# ---- extraction and instances ------------------------------------------------------------

@contextmanager
def extracted(fmu: str | Path) -> Iterator[Path]:
    """Extract `fmu` to a temporary folder for the block; the folder is always removed."""
    fmu = Path(fmu)
    if not fmu.is_file():
        raise FMUError(f"{fmu}: no such FMU file")
    folder = Path(tempfile.mkdtemp(prefix="crossgear-fmu-"))
    try:
        extract(str(fmu), unzipdir=str(folder))
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _callbacks(messages: list, echo: Optional[Callable[[int, str], None]]):
    def log(component, instance_name, status, category, message):
        text = message.decode("utf-8", "replace") if message else ""
        messages.append((status, text))
        if echo is not None:
            echo(status, text)

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    try:
        addLoggerProxy(byref(callbacks))
    except Exception:  # without the proxy messages still arrive, unformatted
        pass
    return callbacks


def print_warnings(status: int, text: str) -> None:
    """Default echo: messages of status warning and above to stderr."""
    if status >= WARNING:
        print(f"[{STATUS[status] if status < len(STATUS) else status}] {text}",
              file=sys.stderr)


def _failure(inst_or_messages, what: str, exc: Exception) -> FMUError:
    if isinstance(inst_or_messages, Instance):
        messages = inst_or_messages.messages
        if getattr(exc, "status", 0) >= 3:   # after fmi2Error/fmi2Fatal pythonfmu's instance
            inst_or_messages.broken = True   # is gone: terminate() would crash the process
    else:
        messages = inst_or_messages
    logged = [f"[{STATUS[s] if s < len(STATUS) else s}] {t}" for s, t in messages if s >= WARNING]
    detail = ("; FMU log: " + " | ".join(logged[-5:])) if logged else ""
    return FMUError(f"{what}: {exc}{detail}")


@contextmanager
def instance(fmu: str | Path, start_values: Optional[Mapping[str, Any]] = None, *,
             start_time: float = 0.0, stop_time: Optional[float] = None,
             tolerance: Optional[float] = None, instance_name: str = "crossgear",
             echo: Optional[Callable[[int, str], None]] = print_warnings,
             initialize: bool = True, model_description_=None) -> Iterator[Instance]:
    """A ready FMU instance: instantiated, start values set by name, initialized.

    `fmu` is an .fmu file (extracted to a temporary folder removed afterwards) or an extracted
    folder (left as is: extract once with extracted() to run many instances). `echo` receives
    every message the FMU logs (default: warnings and above to stderr); all are also kept in
    Instance.messages. With initialize=False the instance is left in initialization mode for
    the caller to set more values and call exit_initialization().
    """
    path = Path(fmu)
    if path.is_dir():
        with _instance_in(path, start_values, start_time, stop_time, tolerance, instance_name,
                          echo, initialize, model_description_) as inst:
            yield inst
    else:
        with extracted(path) as folder, \
                _instance_in(folder, start_values, start_time, stop_time, tolerance,
                             instance_name, echo, initialize, model_description_) as inst:
            yield inst


@contextmanager
def _instance_in(folder: Path, start_values, start_time, stop_time, tolerance, instance_name,
                 echo, initialize, md) -> Iterator[Instance]:
    md = md or model_description(folder)
    variables = variables_by_name(md)
    values = {}
    for name, value in (start_values or {}).items():
        var = lookup(variables, name)
        if not settable(var):
            raise FMUError(f"{name} is an {var.causality}: only parameters and inputs can be set")
        values[name] = check_value(var, value)
    messages: list = []
    callbacks = _callbacks(messages, echo)
    try:
        slave = FMU2Slave(guid=md.guid, unzipDirectory=str(folder),
                          modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName=instance_name)
    except Exception as exc:
        raise _failure(messages, f"{folder}: cannot load the FMU's binary", exc) from None
    inst = Instance(slave, md, variables, float(start_time), messages)
    instantiated = False
    try:
        try:
            slave.instantiate(callbacks=callbacks, loggingOn=True)
            instantiated = True
        except Exception as exc:
            raise _failure(inst, f"{md.modelName}: instantiation failed", exc) from None
        try:
            slave.setupExperiment(tolerance=tolerance, startTime=start_time, stopTime=stop_time)
            set_values(inst, values)
            slave.enterInitializationMode()
        except FMUError:
            raise
        except FMICallException as exc:
            raise _failure(inst, f"{md.modelName}: setup failed", exc) from None
        if initialize:
            exit_initialization(inst)
        yield inst
    finally:
        try:
            if instantiated:
                if inst.initialized and not inst.broken:
                    try:
                        slave.terminate()
                    except FMICallException:
                        pass
                slave.freeInstance()     # also unloads the library
            else:
                slave.freeLibrary()
        except Exception:
            pass


def reset(inst: Instance, start_time: float = 0.0) -> None:
    """fmi2Reset, then setupExperiment and enterInitializationMode: the instance is back in
    initialization mode with its start values, ready for values and exit_initialization().
    (Under pythonfmu 0.7 fmi2Reset builds a new Python slave: ~9 ms, and CrossGearTrain's
    slave keeps every one alive, ~190 KiB each; experiments/orbits/ measures it.)"""
    try:
        inst.slave.reset()
        inst.slave.setupExperiment(startTime=start_time)
        inst.slave.enterInitializationMode()
    except FMICallException as exc:
        raise _failure(inst, "fmi2Reset", exc) from None
    inst.time = float(start_time)


def exit_initialization(inst: Instance) -> None:
    try:
        inst.slave.exitInitializationMode()
    except FMICallException as exc:
        raise _failure(inst, "initialization failed", exc) from None
    inst.initialized = True


# ---- values by name -----------------------------------------------------------------------

def _by_type(inst: Instance, names: Iterable[str]):
    groups: dict = {"Real": [], "Integer": [], "Boolean": []}
    for name in names:
        var = lookup(inst.variables, name)
        if var.type not in groups:
            raise FMUError(f"{name}: type {var.type} is not supported")
        groups[var.type].append(var)
    return groups


def _read_plan(inst: Instance, names: Sequence[str]) -> list:
    """[(type, names, value references)] of a list of names, made once per list and
    instance: a shooting method reads the same lists thousands of times."""
    key = tuple(names)
    plan = inst.read_plans.get(key)
    if plan is None:
        plan = [(type_, [v.name for v in vars_], [v.valueReference for v in vars_])
                for type_, vars_ in _by_type(inst, names).items() if vars_]
        if len(inst.read_plans) < 256:
            inst.read_plans[key] = plan
    return plan


def get_values(inst: Instance, names: Sequence[str]) -> dict:
    """{name: value} for `names` (Real as float, Integer as int, Boolean as bool)."""
    out = {}
    getters = {"Real": inst.slave.getReal, "Integer": inst.slave.getInteger,
               "Boolean": inst.slave.getBoolean}
    try:
        for type_, group, refs in _read_plan(inst, names):
            values = getters[type_](refs)
            if type_ == "Boolean":
                values = [bool(v) for v in values]
            out.update(zip(group, values))
    except FMICallException as exc:
        raise _failure(inst, f"get {', '.join(names)}", exc) from None
    return {name: out[name] for name in names}


def get_value(inst: Instance, name: str) -> Value:
    return get_values(inst, [name])[name]


def set_values(inst: Instance, values: Mapping[str, Any]) -> None:
    """Set parameters and inputs by name, each checked against its type and min/max first."""
    checked = {}
    for name, value in values.items():
        var = lookup(inst.variables, name)
        if not settable(var):
            raise FMUError(f"{name} is an {var.causality}: only parameters and inputs can be set")
        checked[name] = check_value(var, value)
    setters = {"Real": inst.slave.setReal, "Integer": inst.slave.setInteger,
               "Boolean": inst.slave.setBoolean}
    try:
        for type_, vars_ in _by_type(inst, checked).items():
            if vars_:
                setters[type_]([v.valueReference for v in vars_], [checked[v.name] for v in vars_])
    except FMICallException as exc:
        raise _failure(inst, f"set {', '.join(checked)}", exc) from None


def set_value(inst: Instance, name: str, value) -> None:
    set_values(inst, {name: value})


# ---- stepping and state -------------------------------------------------------------------

def do_step(inst: Instance, h: float) -> None:
    """One communication step of size h from the instance's time; FMUError if refused."""
    try:
        inst.slave.doStep(currentCommunicationPoint=inst.time, communicationStepSize=h)
    except FMICallException as exc:
        raise _failure(inst, f"doStep at t = {inst.time!r} s, h = {h!r} s", exc) from None
    inst.time += h


def do_steps(inst: Instance, n: int, h: float) -> None:
    """n steps of h; time is start + k*h (no accumulation of rounding over the steps)."""
    start = inst.time
    for k in range(n):
        inst.time = start + k * h
        do_step(inst, h)
    inst.time = start + n * h


def get_state(inst: Instance) -> State:
    try:
        return State(inst.slave.getFMUstate(), inst.time)
    except FMICallException as exc:
        raise _failure(inst, "getFMUstate", exc) from None


def set_state(inst: Instance, state: State) -> None:
    try:
        inst.slave.setFMUstate(state.handle)
    except FMICallException as exc:
        raise _failure(inst, "setFMUstate", exc) from None
    inst.time = state.time


def free_state(inst: Instance, state: State) -> None:
    try:
        inst.slave.freeFMUstate(state.handle)
    except FMICallException as exc:
        raise _failure(inst, "freeFMUstate", exc) from None


def serialize_state(inst: Instance, state: State) -> bytes:
    """The FMU's own serialization of `state` (fmi2SerializeFMUstate), as bytes."""
    try:
        return bytes(inst.slave.serializeFMUstate(state.handle))
    except FMICallException as exc:
        raise _failure(inst, "serializeFMUstate", exc) from None


def deserialize_state(inst: Instance, data: bytes, time: float) -> State:
    """A state of this FMU from serialized bytes; `time` is the time it was taken at."""
    try:
        return State(inst.slave.deSerializeFMUstate(bytes(data)), float(time))
    except FMICallException as exc:
        raise _failure(inst, "deSerializeFMUstate", exc) from None
