"""The generic pythonfmu slave of the component FMUs (PIGovernor, FanLoad, WindowClock).

The exporter (fmu_src/components/exporter.py) copies this file into each FMU as the script
``<model>_<uid>.py``, a module name unique to every build: two FMUs whose scripts share a
module name cannot both load in one process, and a drivetrain co-simulation loads all three
components (and two instances of FanLoad) beside CrossGearTrain. This file knows nothing of any
component. It

- reads resources/component_build.json (uid, component module, parameter and input start
  values of the build),
- loads the physics package shipped in resources/components/ under a package name unique to
  this script (``<script module>_components``) and takes the component's module from it,
- registers every variable of the module's table, in table order (value reference = table
  position), with getters and setters by name,
- maps setupExperiment / exitInitializationMode / doStep / get-set-serialize FMU state onto
  the module's MODEL class (initialize, set_inputs, outputs, do_step, get_state, set_state;
  its attribute t is the model's time).

Outputs are valid in initialization mode: computed from the present parameters and inputs by a
fresh model initialized aside (the instance itself initializes at exitInitializationMode).
After initialization they are recomputed lazily (a dirty flag set by setters and steps), from
the present inputs: a getReal after a setReal reflects the new input (direct feedthrough).

How pythonfmu 0.7.0 treats Python-side failures (as CrossGearTrain's slave_template.py
documents; measured there): an exception in __init__ makes fmi2Instantiate fail cleanly, so
a failed instantiation raises, with the message also printed to stderr; an exception in any
later call becomes fmi2Fatal and pythonfmu then frees objects it still uses, which corrupts
the host's heap two calls later. So no call raises here:

- a refused value (out of range, not finite, wrong type, a fixed parameter after
  initialization) is logged with fmi2Error naming the variable, the value and the allowed
  range; the instance becomes *refused*: exitInitializationMode does nothing and every doStep
  returns fmi2Discard repeating the reason, until a valid FMU state is restored or fmi2Reset.
  The refused call itself returns fmi2OK: pythonfmu 0.7 cannot return fmi2Error without the
  fatal path.
- a call that is merely wrong (unknown value reference, wrong type, String access, setting an
  output, a second exitInitializationMode, doStep after terminate or past stopTime, an
  unreadable or foreign FMU state) is logged with fmi2Error and answered with a safe value;
  nothing changes and the instance goes on (refusing the step where a step was asked).
- a step the model cannot take (not at the model's time, h <= 0, the model's own refusal)
  returns False, which pythonfmu answers with fmi2Discard; the reason is logged with
  fmi2Discard.

Every message of status warning and above also goes to stderr ("<Model> <instance>: error:
..."): pythonfmu 0.7 forwards nothing when the master instantiated with loggingOn false
(fmpy's default), and the slave cannot tell.

Never import this module outside an FMU: it expects the resources folder beside it.
"""
import importlib
import math
from pathlib import Path

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status

BUILD_FILE = "component_build.json"
PACKAGE_DIR = "components"
STATE_FORMAT = "component-slave-state"
STATE_VERSION = 1

_ZERO = {"Real": 0.0, "Integer": 0, "Boolean": False}

# Every slave ever instantiated in this process, kept alive on purpose, as CrossGearTrain's
# slave does: pythonfmu 0.7.0 destroys the Python slave inside fmi2FreeInstance (and at
# fmi2Reset), and destroying it has been seen to corrupt the host's heap.
_ALIVE = []


_glue = importlib.import_module(f"{__name__}_glue")   # the FMI glue both pythonfmu slaves share
# (resources/<this script's module>_glue.py, a name unique to the build: pythonfmu puts
# resources/ on sys.path, pythonfmu's builder the stage)
_keep_thread_state = _glue.keep_thread_state


def _load_package(resources: Path):
    """resources/components/ as a package named after this script (unique to the build)."""
    return _glue.load_by_path(f"{__name__}_components", resources / PACKAGE_DIR / "__init__.py",
                              package=True)


class ComponentSlave(_glue.ValueAccess, Fmi2Slave):
    """FMI 2.0 co-simulation slave of one component; its model name comes from the build."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._by_type = {}         # type -> {value reference: variable} (_typed)
        _ALIVE.append(self)
        _glue.load_fixes(Path(self.resources))
        self.name = "component"
        self.start_time = 0.0
        self.stop_time = None        # setupExperiment's stopTime when it is defined
        self.initialized = False
        self._terminated = False
        self._refusal = None         # first refused value: the instance will not step
        self._out = None             # outputs of the initialized model, None when stale
        self._provisional = None     # outputs shown in initialization mode, None when stale
        try:
            self._setup(Path(self.resources))
        except Exception as exc:
            raise _glue.instantiation_failed(self, self.name, exc) from None

    # ---- instantiation ----
    def _setup(self, resources: Path) -> None:
        build = _glue.read_build(resources / BUILD_FILE)
        self.uid = build.get("uid")
        package = _load_package(resources)
        physics = importlib.import_module(f"{package.__name__}.{build.get('component')}")
        table = importlib.import_module(f"{package.__name__}.table")
        self.name = physics.NAME
        self.modelName = physics.NAME          # pythonfmu's modelIdentifier at build time
        self.description = physics.DESCRIPTION
        self.physics, self.table = physics, table
        self.ModelError = table.ModelError
        self.variables = physics.VARIABLES
        self.by_name = table.by_name(self.variables)
        self.parameters = table.checked(self.variables, table.PARAMETER, build.get("parameters"))
        self.inputs = table.checked(self.variables, table.INPUT, build.get("inputs"))
        self.model = physics.MODEL()
        for var in self.variables:
            self._register(var)

    def _reader(self, var):
        """The getter of a variable (pythonfmu_glue registers it): by name."""
        name = var.name
        if var.causality == "output":
            return lambda: self._outputs()[name]
        # looked up at each call: a restored FMU state replaces the dicts
        values = "parameters" if var.causality == "parameter" else "inputs"
        return lambda: getattr(self, values)[name]

    def _writer(self, var):
        """The setter of a parameter or an input: the table converts and checks it."""
        method = self._set_parameter if var.causality == "parameter" else self._set_input
        return lambda value: method(var, value)

    # values by value reference: pythonfmu_glue.ValueAccess (pythonfmu's own raise on a bad
    # reference is fatal)

    # ---- messages ----
    @property
    def label(self) -> str:
        """The component's model name, in messages (pythonfmu_glue.ValueAccess.emit)."""
        return self.name

    def _misuse(self, message: str) -> None:
        """A wrong call answered with a safe value: fmi2Error logged, the instance goes on."""
        self.emit(message, Fmi2Status.error)

    def _refuse(self, message: str) -> None:
        """A refused value: fmi2Error logged, and the instance will not initialize or step."""
        self.emit(message, Fmi2Status.error)
        if self._refusal is None:
            self._refusal = message

    # ---- values ----
    def _set_parameter(self, var, value) -> None:
        if self.initialized:
            self._refuse(f"refused: {var.name} is a fixed parameter: it can only be set before "
                         "initialization")
            return
        try:
            self.parameters[var.name] = var.convert(value)
        except self.ModelError as exc:
            self._refuse(f"refused: {exc}")
        self._provisional = None

    def _set_input(self, var, value) -> None:
        try:
            converted = var.convert(value)
        except self.ModelError as exc:
            self._refuse(f"refused: {exc}")
            return
        self.inputs[var.name] = converted
        if self.initialized:
            try:
                self.model.set_inputs(self.inputs)
            except Exception as exc:
                self._refuse(f"refused: {var.name} = {value!r}: {exc}")
        self._out = None
        self._provisional = None

    def _zeros(self) -> dict:
        return {v.name: _ZERO[v.type] for v in self.variables if v.causality == "output"}

    def _outputs(self) -> dict:
        """The outputs; in initialization mode those of a model initialized aside."""
        if self.initialized:
            if self._out is None:
                self._out = self.model.outputs()
            return self._out
        if self._refusal is not None:
            return self._zeros()                # there is no consistent state to show
        if self._provisional is None:
            try:
                trial = self.physics.MODEL()
                trial.initialize(self.parameters, self.inputs, self.start_time)
                self._provisional = trial.outputs()
            except Exception as exc:            # ModelError names it; anything else: no escape
                self._misuse(f"cannot compute the initial outputs (0 shown): {exc}")
                self._provisional = self._zeros()
        return self._provisional

    # ---- life cycle ----
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        if self.initialized:
            self._misuse("setupExperiment after initialization: ignored (the instance keeps "
                         f"its start time {self.start_time!r} s)")
            return
        for what, value in (("start time", start_time), ("stop time", stop_time)):
            if value is not None and not (isinstance(value, (int, float))
                                          and math.isfinite(value)):
                self._refuse(f"setupExperiment: {what} {value!r} is not a finite number")
                return
        self.start_time = float(start_time)
        self.stop_time = float(stop_time) if stop_time is not None else None
        self._provisional = None

    def exit_initialization_mode(self):
        if self.initialized:
            self._misuse("exitInitializationMode called again: the instance is already "
                         "initialized (its state is kept; call fmi2Reset to start over)")
            return
        if self._refusal is not None:
            self.emit(f"not initialized: {self._refusal}", Fmi2Status.error)
            return
        try:
            self.model.initialize(self.parameters, self.inputs, self.start_time)
        except Exception as exc:                # ModelError names it; anything else: no escape
            self._refuse(f"initialization failed: {exc}")
            return
        self.initialized = True
        self._out = None
        self._provisional = None

    def terminate(self):
        self._terminated = True

    def do_step(self, current_time, step_size):
        _keep_thread_state()
        if self._step_refused():
            return False
        if not self.initialized:
            self._misuse("doStep before exitInitializationMode: the instance is not "
                         "initialized")
            return False
        try:
            return self._step(current_time, step_size)
        except Exception as exc:  # a bug, not a foreseeable failure: still no escape
            self.emit(f"doStep from t = {current_time!r} s by {step_size!r} s failed: "
                       f"unexpected {type(exc).__name__}: {exc}", Fmi2Status.discard)
            self._out = None
            return False

    def _step(self, t, h) -> bool:
        now = self.model.t
        if not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0.0):
            return self._discard(t, h, f"communication step size must be positive and "
                                 f"finite, got {h!r}")
        if not (isinstance(t, (int, float)) and math.isfinite(t)) or \
                abs(t - now) > 1e-9 * max(1.0, abs(now)) + 1e-3 * h:
            return self._discard(t, h, f"the step starts at t = {t!r} s but the model is at "
                                 f"t = {now!r} s")
        if self._past_stop(t, h):
            return False
        # the master's t, not the model's: the model's time then follows the master's
        # communication points exactly, with no drift from accumulated round-off
        ok, message = self.model.do_step(float(t), float(h), self.inputs)
        self._out = None
        for warning in self._drain_warnings():
            self.emit(warning, Fmi2Status.warning)
        if not ok:
            return self._discard(t, h, message)
        return True

    def _discard(self, t, h, message: str) -> bool:
        self.emit(f"doStep from t = {t!r} s by {h!r} s refused: {message}", Fmi2Status.discard)
        return False

    def _drain_warnings(self) -> list:
        warnings = getattr(self.model, "warnings", None)
        if not warnings:
            return []
        drained = list(warnings)
        warnings.clear()
        return drained

    # ---- FMU state: versioned plain data (json round-trips floats exactly), never pickle ----
    def _get_fmu_state(self):
        return {"format": STATE_FORMAT, "version": STATE_VERSION, "uid": self.uid,
                "model_name": self.name, "start_time": self.start_time,
                "initialized": self.initialized, "parameters": dict(self.parameters),
                "inputs": dict(self.inputs),
                "model": self.model.get_state() if self.initialized else None}

    def _set_fmu_state(self, state):
        try:
            restored = self._restore(state)
        except Exception as exc:                # ModelError names what is wrong
            self._misuse(f"setFMUstate: {exc}; the instance keeps its state")
            return
        (self.parameters, self.inputs, self.model, self.start_time,
         self.initialized) = restored
        self._terminated = False
        self._refusal = None       # the restored state is consistent: the instance may step
        self._out = None
        self._provisional = None

    def _restore(self, state):
        """The parts of a state, each checked; raises naming the first fault."""
        if not isinstance(state, dict) or state.get("format") != STATE_FORMAT \
                or state.get("version") != STATE_VERSION:
            got = ((state.get("unreadable") or (state.get("format"), state.get("version")))
                   if isinstance(state, dict) else type(state).__name__)
            raise self.ModelError(f"not a {self.name} FMU state of version {STATE_VERSION}: "
                                  f"{got}")
        if state.get("uid") != self.uid or state.get("model_name") != self.name:
            raise self.ModelError(
                f"the state was taken from another FMU or build ({state.get('model_name')!r} "
                f"build {state.get('uid')!r}; this is {self.name!r} build {self.uid!r}): its "
                "parameters would replace this build's")
        start = state.get("start_time")
        if isinstance(start, bool) or not (isinstance(start, (int, float))
                                           and math.isfinite(start)):
            raise self.ModelError(f"start time {start!r} is not a finite number")
        initialized = state.get("initialized")
        if not isinstance(initialized, bool):
            raise self.ModelError(f"state field initialized is {initialized!r}, not true or "
                                  "false")
        table = self.table
        parameters = table.checked(self.variables, table.PARAMETER, state.get("parameters"))
        inputs = table.checked(self.variables, table.INPUT, state.get("inputs"))
        model = self.physics.MODEL()
        if initialized:
            # constants and schedules derived again from the parameters, never read from the
            # state; then the model's own numbers, checked by the model
            model.initialize(parameters, inputs, float(start))
            model.set_state(state.get("model"))
        return parameters, inputs, model, float(start), initialized
