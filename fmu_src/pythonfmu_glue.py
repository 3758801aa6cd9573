"""The FMI glue both pythonfmu slaves share (CrossGearTrain's fmu_src/slave_template.py and the
components' fmu_src/components/slave_template.py), shipped beside each slave script in the
FMU's resources, as pythonfmu_fixes.py is.

- load_fixes(resources), keep_thread_state(): resources/pythonfmu_fixes.py (pythonfmu 0.7.0
  releases its Python state twice at process exit, and makes and deletes a thread state on
  every call from a foreign thread), installed once per process;
- ValueAccess, a mixin of the slave: get/set by value reference for every type (pythonfmu's
  own raise on a bad reference is fatal, so a wrong reference or type is logged and answered
  with a safe value), and emit(): a message to the master's logger and to stderr, because
  pythonfmu 0.7 forwards nothing when the master instantiated with loggingOn false (fmpy's
  default) and the slave cannot tell. A broken stderr never takes the host down.

- load_by_path(), read_build(), instantiation_failed(): loading what resources/ ships under
  a build's own names, reading its build description, and the one clean failure of
  fmi2Instantiate;
- ValueAccess also registers the slave's variables (_register, with the slave's _reader(var)
  and _writer(var)), says why a doStep cannot be taken (_step_refused, _past_stop: the native
  glue's words) and reads a serialized FMU state back (_fmu_state_from_bytes).

The exporters ship this file as resources/<slave's module>_glue.py, a name unique to the build
(FMUs of different builds in one process keep their own), and the slave imports it by that
name (pythonfmu puts resources/ on sys.path). The slave defines `label` (the model's name in
messages), `_by_type = {}`, `_reader(var)`, `_writer(var)`, `_misuse(message)`, `_refuse(message)` and
the attributes `_refusal`, `_terminated`, `stop_time`; pythonfmu gives `vars`.
Never import this module outside an FMU.
"""
import importlib.util
import json
import sys
import threading
from pathlib import Path

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

FIXES_FILE = "pythonfmu_fixes.py"
FIXES_MODULE = "crossgear_pythonfmu_fixes"    # every FMU of this project ships the same file
LABEL = {Fmi2Status.warning: "warning", Fmi2Status.discard: "discard",
         Fmi2Status.error: "error", Fmi2Status.fatal: "fatal"}
TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean}


def _no_op() -> None:
    pass


_keep_thread_state = _no_op        # resources/pythonfmu_fixes.py's, once it is loaded


def keep_thread_state() -> None:
    _keep_thread_state()


def load_fixes(resources: Path) -> None:
    """resources/pythonfmu_fixes.py: its exit hook installed, its keep_thread_state used by
    every call that keep_thread_state() starts. The ways around are a nicety, never a
    failure."""
    global _keep_thread_state
    try:
        module = load_by_path(FIXES_MODULE, Path(resources) / FIXES_FILE)
        module.install()
        _keep_thread_state = module.keep_thread_state
    except Exception:
        pass


_LOAD_LOCK = threading.Lock()     # two threads instantiating at once must not both load one


def load_by_path(name: str, path: Path, package: bool = False):
    """The module (or, with `package`, the package whose __init__.py is `path`) at `path`,
    loaded once a process under `name` (a name unique to the build: FMUs of different builds
    keep their own); a failed load leaves nothing behind to be found half-made."""
    with _LOAD_LOCK:
        module = sys.modules.get(name)
        if module is None:
            spec = importlib.util.spec_from_file_location(
                name, path, submodule_search_locations=[str(Path(path).parent)] if package
                else None)
            if spec is None or spec.loader is None:
                raise RuntimeError(f"{path}: cannot load {name}")
            module = importlib.util.module_from_spec(spec)
            sys.modules[name] = module
            try:
                spec.loader.exec_module(module)
            except BaseException:
                del sys.modules[name]
                raise
    return module


def read_build(build_file: Path) -> dict:
    """The build description the exporter wrote into resources/ (uid, start values, ...)."""
    try:
        return json.loads(Path(build_file).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise RuntimeError(f"{build_file}: cannot read the build description: {exc}") from None


def instantiation_failed(slave, model: str, exc: Exception) -> RuntimeError:
    """The error that makes fmi2Instantiate fail cleanly (pythonfmu 0.7: an exception in
    __init__ is the one clean failure), its message logged and printed: the log is lost by
    pythonfmu 0.7 at this point, so stderr is the only place it reaches."""
    message = f"{model} instance {slave.instance_name!r} cannot be instantiated: {exc}"
    slave.log(message, Fmi2Status.fatal)
    print(message, file=sys.stderr, flush=True)
    return RuntimeError(message)


class ValueAccess:
    """Values by value reference for a pythonfmu slave; see the module doc."""

    def _register(self, var) -> None:
        """Register a variable of the slave's table: its getter the slave's _reader(var), its
        setter the slave's _writer(var); an output cannot be set, answered as the native glue
        answers it (fmi2Error logged, nothing set, the instance goes on)."""
        getter = self._reader(var)
        if var.causality == "output":
            def setter(value, name=var.name):
                self._misuse(f"{name} is an output: it cannot be set (nothing set)")
        else:
            setter = self._writer(var)
        if var.causality == "parameter":
            initial = Fmi2Initial.exact
        elif var.causality == "input":
            initial = None
        else:
            initial = Fmi2Initial.calculated
        self.register_variable(TYPES[var.type](
            var.name, causality=Fmi2Causality[var.causality], description=var.description,
            initial=initial, variability=Fmi2Variability[var.variability],
            getter=getter, setter=setter))

    def _step_refused(self) -> bool:
        """True, and said, when no doStep may be taken: a value was refused (the reason is
        repeated with fmi2Discard) or the instance was terminated."""
        if self._refusal is not None:
            self.emit(f"doStep not taken: {self._refusal}", Fmi2Status.discard)
            return True
        if self._terminated:
            self._misuse("doStep after fmi2Terminate: the simulation has ended (fmi2Reset to "
                         "start over)")
            return True
        return False

    def _past_stop(self, t: float, h: float) -> bool:
        """True, and said, when the step passes setupExperiment's stopTime (to round-off)."""
        if self.stop_time is not None and t + h > self.stop_time * (1.0 + 1e-12) + 1e-12:
            self._misuse(f"doStep to t = {t + h!r} s passes the stopTime {self.stop_time!r} s "
                         "given to setupExperiment")
            return True
        return False

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        # bytes from the master: anything that is not the slave's JSON becomes a refusable
        # value for its _set_fmu_state
        try:
            return json.loads(bytes(state).decode("utf-8"))
        except Exception as exc:
            return {"format": None, "unreadable": f"{type(exc).__name__}: {exc}"}

    def get_real(self, vrs):
        keep_thread_state()
        return self._get(vrs, Real, float, 0.0, "getReal")

    def get_integer(self, vrs):
        return self._get(vrs, Integer, int, 0, "getInteger")

    def get_boolean(self, vrs):
        return self._get(vrs, Boolean, bool, False, "getBoolean")

    def get_string(self, vrs):
        self._misuse(f"getString: this FMU has no String variables (value references "
                     f"{list(vrs)})")
        return ["" for _ in vrs]

    def set_real(self, vrs, values):
        keep_thread_state()
        self._set(vrs, values, Real, "setReal")

    def set_integer(self, vrs, values):
        self._set(vrs, values, Integer, "setInteger")

    def set_boolean(self, vrs, values):
        self._set(vrs, values, Boolean, "setBoolean")

    def set_string(self, vrs, values):
        self._misuse(f"setString: this FMU has no String variables (value references "
                     f"{list(vrs)})")

    def _variable(self, vr, kind, call: str):
        var = self.vars.get(vr) if isinstance(vr, int) else None
        if var is None or not isinstance(var, kind):
            what = "no variable" if var is None else f"{var.name}, not a {kind.__name__}"
            self._misuse(f"{call}: value reference {vr!r} is {what} (this FMU's value "
                         f"references are 0..{len(self.vars) - 1})")
            return None
        return var

    def _typed(self, kind) -> dict:
        """{value reference: variable} of one type, built once: the per-call lookup of a
        co-simulation's every-step getReal/setReal (half their cost was finding the
        variable)."""
        table = self._by_type.get(kind)
        if table is None:
            table = {vr: v for vr, v in self.vars.items() if isinstance(v, kind)}
            self._by_type[kind] = table
        return table

    def _get(self, vrs, kind, convert, missing, call: str) -> list:
        table = self._typed(kind)
        out = []
        for vr in vrs:
            var = table.get(vr) if isinstance(vr, int) else None
            if var is None:
                self._variable(vr, kind, call)          # logs what is wrong with it
                out.append(missing)
                continue
            try:
                out.append(convert(var.getter()))
            except Exception as exc:          # a getter must never take the host down
                self._misuse(f"{call}: {var.name}: {type(exc).__name__}: {exc}")
                out.append(missing)
        return out

    def _set(self, vrs, values, kind, call: str) -> None:
        table = self._typed(kind)
        for vr, value in zip(vrs, values):
            var = table.get(vr) if isinstance(vr, int) else None
            if var is None:
                self._variable(vr, kind, call)          # logs what is wrong with it
                continue
            try:
                var.setter(value)
            except Exception as exc:
                self._refuse(f"{call}: {var.name} = {value!r}: {type(exc).__name__}: {exc}")

    def emit(self, message: str, status) -> None:
        """To the master's logger, and to stderr as well (see the module doc)."""
        self.log(message, status)
        try:
            print(f"{self.label} {self.instance_name}: {LABEL.get(status, 'info')}: "
                  f"{message}", file=sys.stderr, flush=True)
        except Exception:            # a closed or broken stderr must not take the host down
            pass
