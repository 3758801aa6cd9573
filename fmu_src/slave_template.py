"""The pythonfmu slave of the CrossGearTrain FMU: FMI calls mapped onto crossgear_core's GearTrain.

The exporter copies this file into the FMU as the script ``crossgeartrain_<uid>.py`` (a module
name unique to every build: two FMUs whose scripts share a module name cannot both load in one
process). Everything about gears lives in the core; this class only

- reads resources/crossgear_build.json (the build's start values and uid),
- checks resources/requirements.txt, loads the core through resources/core_loader.py (from the
  content-addressed cache, so numba's compiled cache survives fmpy's fresh unpack folders),
- registers every variable of the core's variable table, in table order (value reference =
  table position), with getters and setters that index the model's arrays,
- maps setupExperiment / exitInitializationMode / doStep / get-set-serialize FMU state.

How pythonfmu 0.7.0 treats Python-side failures (measured under fmpy 0.3.32; its C++ side turns
any exception into cppfmu::FatalError):

- exception in __init__: fmi2Instantiate returns NULL and the exception's repr is passed to the
  logger with fmi2Fatal, but only when the master instantiated with loggingOn; messages queued
  with self.log() in the failing __init__ are lost. So a failed instantiation raises with the
  full message AND prints it to stderr (the one route that always reaches the user).
- exception in any call after instantiation: fmi2Fatal, the logger sees only "unknown error",
  and pythonfmu releases the Python objects right away; fmi2FreeInstance later releases them
  a second time and corrupts the host's heap (a crash at free or at exit). So no call ever
  raises here. A refused value, a failed initialization or a bad FMU state is logged with
  fmi2Error (name, value and allowed range), the instance becomes *refused*, and from then on
  exitInitializationMode does nothing and every doStep returns fmi2Discard repeating the
  reason. The call that was refused still returns fmi2OK: pythonfmu 0.7 offers no way to
  return fmi2Error without raising. Masters that check ranges first (our harness does, from
  the modelDescription's min/max) never get that far.
- do_step returning False gives fmi2Discard: foreseeable failures (integrator gives up, step
  not at the model's time) are logged with fmi2Discard and returned as False, never raised;
  the master can restore an FMU state and retry.

FMI tolerance (setupExperiment): deliberately NOT mapped onto the rtol parameter. rtol and atol
are fixed parameters of the model file, so a result depends on the model file only, never on
which master ran it or what default tolerance that master passes. A tolerance given by the
master is acknowledged in the log and ignored.

Never import this module outside an FMU: it expects the resources folder beside it.
"""
import importlib
import json
import math
import os
import sys
from pathlib import Path

from pythonfmu import Fmi2Slave, Real
from pythonfmu.enums import Fmi2Status

BUILD_FILE = "crossgear_build.json"
REQUIREMENTS_FILE = "requirements.txt"
LOADER_FILE = "core_loader.py"
CORE_DIR = "crossgear_core"
ENV_BUILDING = "CROSSGEAR_FMU_BUILD"   # set by the exporter while pythonfmu builds the FMU
STATE_FORMAT = "crossgeartrain-slave-state"
STATE_VERSION = 1

# Every slave ever instantiated in this process, kept alive on purpose. pythonfmu 0.7.0
# destroys the Python slave inside fmi2FreeInstance, and when that object has run the
# compiled core the host's heap is corrupted ("corrupted double-linked list" at exit, or a
# segfault; cf. NTNU-IHB/PythonFMU#228): seen in 12 of 12 processes here, 0 of 16 with the
# object kept. The cost is the instance's memory until the process ends (measured in
# benchmarks/instance_memory.py).
_ALIVE = []

_glue = importlib.import_module(f"{__name__}_glue")   # the FMI glue both pythonfmu slaves share
# (resources/<this script's module>_glue.py, a name unique to the build: pythonfmu puts
# resources/ on sys.path, pythonfmu's builder the stage)
_keep_thread_state = _glue.keep_thread_state


_WARM = set()                     # cores whose kernels this process has run (warm_up)


def _load_loader(path: Path):
    """core_loader.py by file location, under a module name unique to this FMU's script."""
    return _glue.load_by_path(f"{__name__}_core_loader", path)


class CrossGearTrain(_glue.ValueAccess, Fmi2Slave):
    """FMI 2.0 co-simulation slave of the cross-connected double helical gear train."""

    label = "CrossGearTrain"         # in messages (pythonfmu_glue.ValueAccess.emit)

    description = "Nonlinear dynamics of a cross-connected double helical gear train"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._by_type = {}         # type -> {value reference: variable} (_typed)
        self._read_plans = {}      # tuple of value references -> where they are (_read_outputs)
        self._slot_of = {}         # Real variable name -> (array, slot) in the model (_read_plan)
        _ALIVE.append(self)
        _glue.load_fixes(Path(self.resources))
        self.start_time = 0.0
        self._provisional = None   # outputs computed for getters in initialization mode
        self._load_report = ""
        self._refusal = None       # first refused call: the instance will not step
        self.stop_time = None      # setupExperiment's stopTime when it is defined
        self._terminated = False
        self._check_start_inputs = False   # at the first doStep after initialization
        try:
            self._setup(Path(self.resources))
        except Exception as exc:
            raise _glue.instantiation_failed(self, "CrossGearTrain", exc) from None

    # ---- instantiation ----
    def _setup(self, resources: Path) -> None:
        build = _glue.read_build(resources / BUILD_FILE)
        self.uid = build.get("uid")
        loader = _load_loader(resources / LOADER_FILE)
        missing = loader.check_requirements(resources / REQUIREMENTS_FILE)
        if missing:
            text = "missing Python package(s): " + "; ".join(missing)
            if not os.environ.get(ENV_BUILDING):
                raise RuntimeError(f"{text} (install them in the Python that runs the FMU)")
            print(f"CrossGearTrain build: warning: {text}", file=sys.stderr, flush=True)
        # not logged from __init__: pythonfmu leaves a message queued there until the next
        # call, and a message still queued at fmi2FreeInstance is part of the teardown fault
        # described at _ALIVE; it is logged at exitInitializationMode instead
        reports = []
        core = loader.load_core(resources / CORE_DIR, report=reports.append)
        self._load_report = "; ".join(reports)
        model = importlib.import_module(f"{core.__name__}.model")
        variables = importlib.import_module(f"{core.__name__}.variables")
        self.ModelError = model.ModelError
        self.model = model.GearTrain(build.get("parameters"), build.get("inputs"))
        if not os.environ.get(ENV_BUILDING) and core.__name__ not in _WARM:
            # numba compiles (or loads its cache) here, not in the master's first doStep;
            # the line before a compile goes to stderr at once (a 20-50 s wait should say so).
            # Once per core and process: fmi2Reset and later instances find it compiled.
            _WARM.add(core.__name__)
            def first_compile(message):
                if message.startswith("compiling"):
                    print(f"CrossGearTrain {self.instance_name}: {message}", file=sys.stderr,
                          flush=True)
                else:
                    reports.append(message)
            model.warm_up(first_compile)
            self._load_report = "; ".join(reports)
        for var in variables.VARIABLES:
            if var.type == "Real":      # where each Real is in the model (_read_plan)
                array = {"output": 0, "input": 1, "parameter": 2}[var.causality]
                self._slot_of[var.name] = (array, var.slot)
            self._register(var)

    def _reader(self, var):
        """The getter of a variable (pythonfmu_glue registers it): the model's arrays."""
        model, slot = self.model, var.slot
        if var.causality == "parameter":
            return lambda: model.P[slot]
        if var.causality == "input":
            return lambda: model.U[slot]
        return lambda: self._outputs()[slot]

    def _writer(self, var):
        """The setter of a parameter or an input: the model checks the value."""
        method = self.model.set_parameter if var.causality == "parameter" else \
            self.model.set_input
        return lambda value: self._apply(method, var.name, value)

    # ---- values by value reference: pythonfmu's own raise on a bad reference (fatal) ----
    def get_real(self, vrs):
        _keep_thread_state()
        fast = self._read_outputs(vrs)
        if fast is not None:
            return fast
        return self._get(vrs, Real, float, 0.0, "getReal")

    def _read_outputs(self, vrs):
        """The values of a list of Real variables read at once from the model's arrays
        (outputs, inputs, parameters), once initialized; None for a list holding anything
        else (the general path then checks each reference). A master asks for the same
        lists every step (libcosim for every variable it exposes, 18 of the gear's in the
        drivetrain), and reading each value through its own getter cost 0.65 us a value. The
        same values either way: the getters read the same arrays."""
        if not self.model.initialized:
            return None
        key = tuple(vrs)
        plan = self._read_plans.get(key)
        if plan is None:
            plan = self._read_plan(key)
            if len(self._read_plans) < 64:      # a master's lists are few; others not kept
                self._read_plans[key] = plan
        if plan is False:
            return None
        model = self.model
        arrays = (model.outputs() if plan[0] else None, model.U, model.P)
        return [float(arrays[a][k]) for a, k in plan[1]]

    def _read_plan(self, key):
        """(any output?, [(array, slot)]) for a tuple of value references, False if one of
        them is not a Real variable (array 0 outputs, 1 inputs, 2 parameters)."""
        reals = self._typed(Real)
        where = []
        for vr in key:
            var = reals.get(vr) if isinstance(vr, int) else None
            if var is None or var.name not in self._slot_of:
                return False
            where.append(self._slot_of[var.name])
        return any(a == 0 for a, _ in where), where

    def _misuse(self, message: str) -> None:
        """A call the standard answers with fmi2Error but pythonfmu 0.7 cannot without the
        fatal path: logged with fmi2Error and answered with a safe value; the instance goes
        on (what it computed is still right)."""
        self._error(message)

    def _error(self, message: str) -> None:
        """An fmi2Error message, to the master's logger and to stderr (pythonfmu_glue)."""
        self.emit(message, Fmi2Status.error)

    # ---- values ----
    def _apply(self, method, name, value) -> None:
        try:
            method(name, value)
        except self.ModelError as exc:
            self._refuse(f"refused: {exc}")
        self._provisional = None

    def _refuse(self, message: str) -> None:
        """Log, and mark the instance refused (see the module doc: never raise)."""
        self._error(message)
        if self._refusal is None:
            self._refusal = message

    def _outputs(self):
        """The outputs; in initialization mode computed from the present start values."""
        if self.model.initialized:
            return self.model.outputs()
        if self._refusal is not None:
            return self.model.O             # zeros: there is no consistent state to show
        if self._provisional is None:
            saved = self.model.snapshot()
            try:
                self.model.initialize(self.start_time)
                self._provisional = self.model.outputs().copy()
            except Exception as exc:        # ModelError names it; anything else: no escape
                # Not a refusal: a master passing connections during initialization sets the
                # inputs one at a time, and the torques may be briefly inconsistent (a load
                # without its drive). If they still are at exitInitializationMode, that call
                # refuses with the same reason.
                self.log(f"the outputs cannot be computed from the present inputs yet "
                         f"({exc}); they read 0 until the inputs allow a start state",
                         Fmi2Status.warning)
                return [0.0] * len(self.model.O)
            finally:
                self.model.restore(saved)
        return self._provisional

    # ---- life cycle ----
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        if not (isinstance(start_time, (int, float)) and math.isfinite(start_time)):
            self._refuse(f"setupExperiment: start time {start_time!r} is not a finite number")
            return
        self.start_time = float(start_time)
        self.stop_time = float(stop_time) if stop_time is not None else None
        self._provisional = None
        if tolerance is not None:
            self.log(f"tolerance {tolerance:g} from setupExperiment is ignored: the integrator "
                     "uses the parameters rtol and atol of the model file", Fmi2Status.ok)

    def exit_initialization_mode(self):
        if self.model.initialized:
            self._misuse("exitInitializationMode called again: the instance is already "
                         "initialized (its state is kept; call fmi2Reset to start over)")
            return
        if self._load_report:
            self.log(self._load_report, Fmi2Status.ok)
        if self._refusal is not None:
            self._error(f"not initialized: {self._refusal}")
            return
        try:
            self.model.initialize(self.start_time)
            self._check_start_inputs = True
        except Exception as exc:            # ModelError names it; anything else: no escape
            self._refuse(f"initialization failed: {exc}")
        self._provisional = None

    def terminate(self):
        self._terminated = True

    def do_step(self, current_time, step_size):
        _keep_thread_state()
        if self._step_refused() or self._past_stop(current_time, step_size):
            return False
        if self._check_start_inputs:
            self._check_start_inputs = False
            changed = self.model.inputs_changed_since_start()
            if changed:
                text = (f"{', '.join(changed)} changed between exitInitializationMode and the "
                        "first doStep: the start state was computed for the earlier values, so "
                        "the train starts out of equilibrium (an impact); set these inputs "
                        "before exitInitializationMode")
                self.emit(text, Fmi2Status.warning)
        try:
            ok, message = self.model.do_step(current_time, step_size)
        except Exception as exc:  # a bug, not a foreseeable failure: still no escape
            ok, message = False, f"unexpected {type(exc).__name__}: {exc}"
        if not ok:
            self.log(f"doStep from t = {current_time!r} s by {step_size!r} s failed: {message}",
                     Fmi2Status.discard)
        return ok

    # ---- FMU state: versioned plain data (json round-trips floats exactly), never pickle ----
    def _get_fmu_state(self):
        # the model's part in memory (GearTrain.snapshot): restored as it is by
        # _set_fmu_state, made into plain data only when the master serializes it
        return {"format": STATE_FORMAT, "version": STATE_VERSION, "uid": self.uid,
                "start_time": self.start_time, "model": self.model.snapshot()}

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        model = state.get("model")
        if hasattr(model, "as_state"):
            state = {**state, "model": model.as_state()}
        return json.dumps(state).encode("utf-8")

    def _set_fmu_state(self, state):
        if not isinstance(state, dict) or state.get("format") != STATE_FORMAT \
                or state.get("version") != STATE_VERSION:
            got = (state.get("unreadable") or (state.get("format"), state.get("version"))
                   if isinstance(state, dict) else type(state).__name__)
            self._misuse(f"setFMUstate: not a CrossGearTrain FMU state of version "
                         f"{STATE_VERSION}: {got}; the instance keeps its state")
            return
        if state.get("uid") != self.uid:
            self._misuse(f"setFMUstate: the state was taken from another build of the FMU "
                         f"(build {state.get('uid')!r}, this is {self.uid!r}): its parameters "
                         "would replace this build's; the instance keeps its state")
            return
        start = state.get("start_time")
        if not (isinstance(start, (int, float)) and math.isfinite(start)):
            self._misuse(f"setFMUstate: start time {start!r} is not a finite number")
            return
        try:
            # a state of this process's getFMUstate is taken back as it is, a deserialized
            # one only after every check (GearTrain.restore / set_state)
            self.model.restore(state.get("model"))
        except Exception as exc:                # ModelError names what is wrong
            self._misuse(f"setFMUstate: cannot restore the FMU state: {exc}; the instance "
                         "keeps its state")
            return
        self.start_time = float(start)
        self._terminated = False
        self._check_start_inputs = False   # a restored state is not a start
        self._refusal = None       # the restored state is consistent: the instance may step
        self._provisional = None
