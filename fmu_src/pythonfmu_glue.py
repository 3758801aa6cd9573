"""The FMI glue both pythonfmu slaves share (CrossGearTrain's fmu_src/slave_template.py and the
components' fmu_src/components/slave_template.py), shipped beside each slave script in the
FMU's resources and loaded by it from there, as pythonfmu_fixes.py is.

- load_fixes(resources), keep_thread_state(): resources/pythonfmu_fixes.py (pythonfmu 0.7.0
  releases its Python state twice at process exit, and makes and deletes a thread state on
  every call from a foreign thread), installed once per process;
- ValueAccess, a mixin of the slave: get/set by value reference for every type (pythonfmu's
  own raise on a bad reference is fatal, so a wrong reference or type is logged and answered
  with a safe value), and emit(): a message to the master's logger and to stderr, because
  pythonfmu 0.7 forwards nothing when the master instantiated with loggingOn false (fmpy's
  default) and the slave cannot tell. A broken stderr never takes the host down.

The slave loads this file from beside its script, under a name unique to the script (FMUs of
different builds in one process keep their own), and defines `label` (the model's name in
messages), `_by_type = {}`, `_misuse(message)` and `_refuse(message)`; pythonfmu gives `vars`.
Never import this module outside an FMU.
"""
import importlib.util
import sys
from pathlib import Path

from pythonfmu import Boolean, Integer, Real
from pythonfmu.enums import Fmi2Status

FIXES_FILE = "pythonfmu_fixes.py"
FIXES_MODULE = "crossgear_pythonfmu_fixes"    # every FMU of this project ships the same file
LABEL = {Fmi2Status.warning: "warning", Fmi2Status.discard: "discard",
         Fmi2Status.error: "error", Fmi2Status.fatal: "fatal"}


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
        module = sys.modules.get(FIXES_MODULE)
        if module is None:
            spec = importlib.util.spec_from_file_location(FIXES_MODULE,
                                                          Path(resources) / FIXES_FILE)
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            sys.modules[FIXES_MODULE] = module
        module.install()
        _keep_thread_state = module.keep_thread_state
    except Exception:
        pass


class ValueAccess:
    """Values by value reference for a pythonfmu slave; see the module doc."""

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
