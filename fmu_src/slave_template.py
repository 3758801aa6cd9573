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
import importlib.util
import json
import os
import sys
from pathlib import Path

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

BUILD_FILE = "crossgear_build.json"
REQUIREMENTS_FILE = "requirements.txt"
LOADER_FILE = "core_loader.py"
CORE_DIR = "crossgear_core"
ENV_BUILDING = "CROSSGEAR_FMU_BUILD"   # set by the exporter while pythonfmu builds the FMU
STATE_FORMAT = "crossgeartrain-slave-state"
STATE_VERSION = 1

_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean}

# Every slave ever instantiated in this process, kept alive on purpose. pythonfmu 0.7.0
# destroys the Python slave inside fmi2FreeInstance, and when that object has run the
# compiled core the host's heap is corrupted ("corrupted double-linked list" at exit, or a
# segfault; cf. NTNU-IHB/PythonFMU#228): seen in 12 of 12 processes here, 0 of 16 with the
# object kept. The cost is the instance's memory until the process ends (measured in
# benchmarks/instance_memory.py).
_ALIVE = []


def _load_loader(path: Path):
    """core_loader.py by file location, under a module name unique to this FMU's script."""
    name = f"{__name__}_core_loader"
    module = sys.modules.get(name)
    if module is None:
        spec = importlib.util.spec_from_file_location(name, path)
        if spec is None or spec.loader is None:
            raise RuntimeError(f"{path}: cannot load the core loader")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise
    return module


class CrossGearTrain(Fmi2Slave):
    """FMI 2.0 co-simulation slave of the cross-connected double helical gear train."""

    description = "Nonlinear dynamics of a cross-connected double helical gear train"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        _ALIVE.append(self)
        self.start_time = 0.0
        self._provisional = None   # outputs computed for getters in initialization mode
        self._load_report = ""
        self._refusal = None       # first refused call: the instance will not step
        try:
            self._setup(Path(self.resources))
        except Exception as exc:
            message = (f"CrossGearTrain instance {self.instance_name!r} cannot be instantiated: "
                       f"{exc}")
            self.log(message, Fmi2Status.fatal)     # lost by pythonfmu 0.7 (see module doc)
            print(message, file=sys.stderr, flush=True)
            raise RuntimeError(message) from None

    # ---- instantiation ----
    def _setup(self, resources: Path) -> None:
        build_file = resources / BUILD_FILE
        try:
            build = json.loads(build_file.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise RuntimeError(f"{build_file}: cannot read the build description: {exc}") from None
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
        for var in variables.VARIABLES:
            self._register(var)

    def _register(self, var) -> None:
        getter, setter = self._accessors(var)
        if var.causality == "parameter":
            initial = Fmi2Initial.exact
        elif var.causality == "input":
            initial = None
        else:
            initial = Fmi2Initial.calculated
        self.register_variable(_TYPES[var.type](
            var.name, causality=Fmi2Causality[var.causality], description=var.description,
            initial=initial, variability=Fmi2Variability[var.variability],
            getter=getter, setter=setter))

    def _accessors(self, var):
        model, name, slot = self.model, var.name, var.slot
        if var.causality == "parameter":
            def get():
                return model.P[slot]

            def set_(value):
                self._apply(model.set_parameter, name, value)
        elif var.causality == "input":
            def get():
                return model.U[slot]

            def set_(value):
                self._apply(model.set_input, name, value)
        else:
            def get():
                return self._outputs()[slot]

            def set_(value):
                self._refuse(f"{name} is an output: it cannot be set")
        return get, set_

    # ---- values ----
    def _apply(self, method, name, value) -> None:
        try:
            method(name, value)
        except self.ModelError as exc:
            self._refuse(f"refused: {exc}")
        self._provisional = None

    def _refuse(self, message: str) -> None:
        """Log, and mark the instance refused (see the module doc: never raise)."""
        self.log(message, Fmi2Status.error)
        if self._refusal is None:
            self._refusal = message

    def _outputs(self):
        """The outputs; in initialization mode computed from the present start values."""
        if self.model.initialized:
            return self.model.outputs()
        if self._refusal is not None:
            return self.model.O             # zeros: there is no consistent state to show
        if self._provisional is None:
            saved = self.model.get_state()
            try:
                self.model.initialize(self.start_time)
                self._provisional = self.model.outputs().copy()
            except self.ModelError as exc:
                self._refuse(f"cannot compute the initial outputs: {exc}")
                return self.model.O
            finally:
                self.model.set_state(saved)
        return self._provisional

    # ---- life cycle ----
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.start_time = float(start_time)
        self._provisional = None
        if tolerance is not None:
            self.log(f"tolerance {tolerance:g} from setupExperiment is ignored: the integrator "
                     "uses the parameters rtol and atol of the model file", Fmi2Status.ok)

    def exit_initialization_mode(self):
        if self._load_report:
            self.log(self._load_report, Fmi2Status.ok)
        if self._refusal is not None:
            self.log(f"not initialized: {self._refusal}", Fmi2Status.error)
            return
        try:
            self.model.initialize(self.start_time)
        except self.ModelError as exc:
            self._refuse(f"initialization failed: {exc}")
        self._provisional = None

    def do_step(self, current_time, step_size):
        if self._refusal is not None:
            self.log(f"doStep refused: {self._refusal}", Fmi2Status.discard)
            return False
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
        return {"format": STATE_FORMAT, "version": STATE_VERSION, "uid": self.uid,
                "start_time": self.start_time, "model": self.model.get_state()}

    def _set_fmu_state(self, state):
        if not isinstance(state, dict) or state.get("format") != STATE_FORMAT \
                or state.get("version") != STATE_VERSION:
            got = (state.get("format"), state.get("version")) if isinstance(state, dict) \
                else type(state).__name__
            self._refuse(f"not a CrossGearTrain FMU state of version {STATE_VERSION}: {got}")
            return
        try:
            self.model.set_state(state["model"])
            self.start_time = float(state["start_time"])
        except (self.ModelError, KeyError, TypeError, ValueError) as exc:
            self._refuse(f"cannot restore the FMU state: {exc}")
        self._provisional = None
