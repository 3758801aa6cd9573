"""A co-simulation system written once, as data: components, connections, fixed inputs, scenarios.

    system = load_system("models/drivetrain/system.toml", scenario="runup",
                         overrides=["gear.beta_deg=20"], step=1e-4, window=5e-3)
    fmus = build_system(system, "out/fmus")                  # {component: FMU path}
    system = check_system(system, read_model_descriptions(fmus))   # harness/cosim/checks.py
    for c in system.connections: ...                         # file order, typed, with units

A system file (models/drivetrain/system.toml) has `name`, `step` [s], `window` [s], an optional
`description` and `default_scenario`, and the tables

- `[components.NAME]`: `fmu` = "crossgeartrain" (with `model`, a model file relative to the
  system file, built into the FMU's start values) or a component kind of
  `harness.build.build_component` ("governor", "fan", "clock"); `set` = parameter values in
  model-file syntax (SI, or a suffix _rpm/_deg/_mm; an array sets elements [1..n]). The gear's
  values are checked against CrossGearTrain's variable table on loading, the others' against
  their FMU by check_system. A clock's `window` is the system's window.
- `[connections]`: "source.output -> target.input" = unit ("" for a Boolean or an Integer).
- `[fixed]`: "component.input" = value, or { value = ..., unit = "..." }: an input given a value
  instead of a connection.
- `[scenarios.NAME]`: `duration` [s], `description`, and `[scenarios.NAME.set]` with one table
  of values per component, applied over the components' `set`.

Parameters are set by the master (SSP ParameterBindings, OSP InitialValues), so one FMU serves
every component of a kind: build_system builds each distinct FMU once. check_system
(checks.py) refuses a system whose description does not fit its FMUs.
"""
from __future__ import annotations

import difflib
import hashlib
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional, Sequence

from fmu_src import model_file
from fmu_src.crossgear_core import variables

from harness import build

Value = float | int | bool

CROSSGEARTRAIN = "crossgeartrain"
COMPONENT_KINDS = ("governor", "fan", "clock")    # harness.build.build_component names
KINDS = (CROSSGEARTRAIN, *COMPONENT_KINDS)
CLOCK = "clock"
WINDOW_PARAMETER = "window"                       # a clock's window [s]
TYPES = ("Real", "Integer", "Boolean")

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_ENDPOINT = r"([A-Za-z_][A-Za-z0-9_]*)\.([^\s.][^\s]*)"
_CONNECTION = re.compile(rf"^\s*{_ENDPOINT}\s*->\s*{_ENDPOINT}\s*$")
_INDEXED = re.compile(r"^(?P<base>[A-Za-z_][A-Za-z0-9_]*)(\[(?P<index>[0-9]+)\])?$")
_TOP_KEYS = ("name", "description", "step", "window", "default_scenario", "components",
             "connections", "fixed", "scenarios")
_COMPONENT_KEYS = ("fmu", "model", "set")
_SCENARIO_KEYS = ("description", "duration", "set")


class SystemDescriptionError(ValueError):
    """A system file, or a system that does not fit its FMUs; the message names the place."""


@dataclass(frozen=True)
class Parameter:
    """A value the master sets on a component before initialization."""

    name: str                      # FMU variable name, "t_sched[2]"
    type: str                      # "Real" | "Integer" | "Boolean"
    value: Value                   # SI
    unit: Optional[str] = None     # a Real's unit (None: dimensionless, or not known yet)
    # "parameter", or "input": the start value of a connected input, which it holds until
    # the first transfer. A master that transfers once during initialization (ecos) reads
    # each component's outputs from its start values, so for a start at steady state every
    # connected input needs the value its source will give (the scenarios set them).
    causality: str = "parameter"


@dataclass(frozen=True)
class Component:
    name: str
    kind: str                      # "crossgeartrain" | "governor" | "fan" | "clock"
    fmu_spec: Optional[str]        # crossgeartrain: its model file (absolute); others None
    parameters: tuple[Parameter, ...] = ()

    def values(self) -> dict[str, Value]:
        """{variable: value} of the parameters, in their stable order."""
        return {p.name: p.value for p in self.parameters}


@dataclass(frozen=True)
class Connection:
    """An output of one component feeding an input of another."""

    source_component: str
    source_variable: str
    target_component: str
    target_variable: str
    unit: Optional[str] = None     # None for a Boolean or an Integer
    type: Optional[str] = None     # from the FMUs (check_system); None until checked

    @property
    def source(self) -> str:
        return f"{self.source_component}.{self.source_variable}"

    @property
    def target(self) -> str:
        return f"{self.target_component}.{self.target_variable}"

    def __str__(self) -> str:
        return f"{self.source} -> {self.target}"


@dataclass(frozen=True)
class FixedInput:
    """An input given a constant value instead of a connection."""

    component: str
    variable: str
    type: str
    value: Value
    unit: Optional[str] = None

    @property
    def target(self) -> str:
        return f"{self.component}.{self.variable}"


@dataclass(frozen=True)
class System:
    name: str
    description: str
    components: tuple[Component, ...]
    connections: tuple[Connection, ...]      # in file order
    fixed_inputs: tuple[FixedInput, ...]     # by component, then in file order
    step: float                              # s, communication step
    window: float                            # s, statistics window
    scenario: str                            # the scenario applied
    duration: float                          # s, the scenario's
    scenarios: tuple[str, ...]               # every scenario of the file

    def component(self, name: str) -> Component:
        for c in self.components:
            if c.name == name:
                return c
        raise KeyError(name)

    @property
    def steps(self) -> int:
        """Communication steps in the duration."""
        return int(round(self.duration / self.step))


# ---- loading ----------------------------------------------------------------------------------

def load_system(path: str | Path, scenario: Optional[str] = None,
                overrides: Optional[Mapping[str, Any] | Iterable[str]] = None, *,
                step: Optional[float] = None, window: Optional[float] = None) -> System:
    """The system of a system file with `scenario` applied (default: the file's
    default_scenario, else its first), then `overrides`: {"component.key": value} or
    "component.key=VALUE" texts, keys and values written as in the file's `set`. `step` and
    `window` [s] replace the file's (a clock's window follows the system's)."""
    path = Path(path)
    data = _read_toml(path)
    where = str(path)
    _known(data, _TOP_KEYS, where, "key")
    name = _string(data, "name", where, required=True)
    given = "load_system argument"
    step = _positive({"step": step} if step is not None else data, "step",
                     given if step is not None else where)
    window = _positive({"window": window} if window is not None else data, "window",
                       given if window is not None else where)
    ratio = window / step
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise SystemDescriptionError(f"{where}: window = {window:g} s is not a whole number of "
                                     f"steps of {step:g} s")
    scenarios = _table(data, "scenarios", where)
    if not scenarios:
        raise SystemDescriptionError(f"{where}: no [scenarios.NAME] table")
    chosen = scenario or _string(data, "default_scenario", where) or next(iter(scenarios))
    if chosen not in scenarios:
        raise SystemDescriptionError(f"{where}: scenario {chosen!r}: not in the file "
                                     f"(scenarios: {', '.join(scenarios)})")
    components_raw = _table(data, "components", where)
    if not components_raw:
        raise SystemDescriptionError(f"{where}: no [components.NAME] table")
    for s_name, s_table in scenarios.items():      # every scenario, not only the one applied
        s_where = f"{where}: scenarios.{s_name}"
        if not isinstance(s_table, dict):
            raise SystemDescriptionError(f"{s_where}: expected a table")
        _known(s_table, _SCENARIO_KEYS, s_where, "key")
        _positive(s_table, "duration", s_where)
        for c_name, mapping in _table(s_table, "set", s_where).items():
            if c_name not in components_raw:
                raise SystemDescriptionError(f"{s_where}.set.{c_name}: no component "
                                             f"{c_name!r}{name_hint(c_name, components_raw)}")
            if not isinstance(mapping, dict):
                raise SystemDescriptionError(f"{s_where}.set.{c_name}: expected a table of "
                                             "values")
    applied = scenarios[chosen]
    duration = _positive(applied, "duration", f"{where}: scenarios.{chosen}")
    layers = {c: [] for c in components_raw}        # component -> [(mapping, source)]
    for c_name, table in components_raw.items():
        if not isinstance(table, dict):
            raise SystemDescriptionError(f"{where}: components.{c_name}: expected a table")
        layers[c_name].append((_table(table, "set", f"{where}: components.{c_name}"),
                               f"{where}: components.{c_name}.set"))
    scenario_set = _table(applied, "set", f"{where}: scenarios.{chosen}")
    for c_name, mapping in scenario_set.items():
        layers[c_name].append((mapping, f"{where}: scenarios.{chosen}.set.{c_name}"))
    for c_name, mapping in _overrides(overrides).items():
        if c_name not in layers:
            raise SystemDescriptionError(f"override {c_name}.*: no component {c_name!r}"
                                         f"{name_hint(c_name, layers)}")
        layers[c_name].append((mapping, "override"))

    components = tuple(_component(c_name, table, layers[c_name], path, window)
                       for c_name, table in components_raw.items())
    connections = tuple(_connection(key, unit, where)
                        for key, unit in _table(data, "connections", where).items())
    order = {c.name: i for i, c in enumerate(components)}
    fixed = tuple(sorted((_fixed(key, value, where)
                          for key, value in _table(data, "fixed", where).items()),
                         key=lambda f: order.get(f.component, len(order))))
    return System(name=name, description=_string(data, "description", where) or "",
                  components=components, connections=connections, fixed_inputs=fixed,
                  step=step, window=window, scenario=chosen, duration=duration,
                  scenarios=tuple(scenarios))


def _read_toml(path: Path) -> dict:
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except OSError as exc:
        raise SystemDescriptionError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise SystemDescriptionError(f"{path}: not valid TOML: {exc}") from None


def name_hint(name: str, known: Iterable[str]) -> str:
    close = difflib.get_close_matches(name, list(known), n=3, cutoff=0.6)
    return f"; did you mean {', '.join(close)}?" if close else ""


def _known(table: Mapping, allowed: Sequence[str], where: str, what: str) -> None:
    for key in table:
        if key not in allowed:
            raise SystemDescriptionError(f"{where}: {key}: unknown {what}{name_hint(key, allowed)} "
                                         f"(allowed: {', '.join(allowed)})")


def _table(data: Mapping, key: str, where: str) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise SystemDescriptionError(f"{where}: {key}: expected a table")
    return value


def _string(data: Mapping, key: str, where: str, required: bool = False) -> Optional[str]:
    value = data.get(key)
    if value is None and not required:
        return None
    if not isinstance(value, str) or not value:
        raise SystemDescriptionError(f"{where}: {key}: expected a non-empty string")
    return value


def _positive(data: Mapping, key: str, where: str) -> float:
    value = data.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            math.isfinite(value) and value > 0):
        raise SystemDescriptionError(f"{where}: {key}: expected a positive number of seconds, "
                                     f"got {value!r}")
    return float(value)


def _overrides(overrides) -> dict[str, dict]:
    """{"comp.key": value} or ["comp.key=VALUE", ...] -> {comp: {key: value}}."""
    if overrides is None:
        return {}
    items = overrides.items() if isinstance(overrides, Mapping) else map(_override_text,
                                                                          overrides)
    out: dict[str, dict] = {}
    for key, value in items:
        c_name, dot, name = str(key).partition(".")
        if not dot or not c_name or not name:
            raise SystemDescriptionError(f"override {key!r}: expected component.NAME")
        out.setdefault(c_name, {})[name] = value
    return out


def _override_text(item: str) -> tuple[str, Any]:
    key, sep, text = item.partition("=")
    if not sep or not key.strip() or not text.strip():
        raise SystemDescriptionError(f"override {item!r}: expected component.NAME=VALUE")
    try:
        return key.strip(), tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        raise SystemDescriptionError(f"override {item!r}: {text.strip()!r} is not a TOML value "
                                     "(a number, true/false or an array)") from None


def _component(name: str, table: dict, layers: list, system_file: Path,
               window: float) -> Component:
    where = f"{system_file}: components.{name}"
    if not _NAME.match(name):
        raise SystemDescriptionError(f"{where}: a component name is a letter or _ followed by "
                                     "letters, digits or _")
    _known(table, _COMPONENT_KEYS, where, "key")
    kind = table.get("fmu")
    if kind not in KINDS:
        raise SystemDescriptionError(f"{where}: fmu = {kind!r}: expected one of "
                                     f"{', '.join(KINDS)}")
    if kind == CROSSGEARTRAIN:
        model = table.get("model")
        if not isinstance(model, str) or not model:
            raise SystemDescriptionError(f"{where}: fmu = {CROSSGEARTRAIN!r} needs model = "
                                         "\"MODEL.toml\" (relative to the system file)")
        model_path = (system_file.parent / model).resolve()
        if not model_path.is_file():
            raise SystemDescriptionError(f"{where}: model = {model!r}: no file {model_path}")
        return Component(name, kind, str(model_path), _gear_parameters(model_path, layers))
    if "model" in table:
        raise SystemDescriptionError(f"{where}: model: only a {CROSSGEARTRAIN!r} component is "
                                     "built from a model file")
    parameters = _component_parameters(layers)
    if kind == CLOCK:
        given = next((p for p in parameters if p.name == WINDOW_PARAMETER), None)
        if given is not None and not math.isclose(float(given.value), window, rel_tol=1e-12):
            raise SystemDescriptionError(f"{where}: {WINDOW_PARAMETER} = {given.value!r} s "
                                         f"differs from the system's window = {window!r} s "
                                         "(a clock takes the system's window)")
        parameters = [p for p in parameters if p.name != WINDOW_PARAMETER]
        parameters.insert(0, Parameter(WINDOW_PARAMETER, "Real", window, "s"))
    return Component(name, kind, None, tuple(parameters))


def _gear_parameters(model_path: Path, layers: list) -> tuple[Parameter, ...]:
    """The gear's values over its model file, each layer checked by the model-file reader."""
    try:
        base = model_file.load_model(model_path)
    except model_file.ModelFileError as exc:
        raise SystemDescriptionError(str(exc)) from None
    values: dict[str, Value] = {}
    for mapping, source in layers:
        try:
            given = model_file.expand(mapping, base={**base, **values}, source=source)
        except model_file.ModelFileError as exc:
            raise SystemDescriptionError(str(exc)) from None
        values.update(given)
    return tuple(Parameter(n, variables.BY_NAME[n].type, v, variables.BY_NAME[n].unit,
                           variables.BY_NAME[n].causality)
                 for n, v in values.items())


def _component_parameters(layers: list) -> list[Parameter]:
    """A component's values (no variable table before its FMU: types from the TOML values, a
    unit where a suffix gave one; check_system settles both against the FMU)."""
    values: dict[str, Parameter] = {}
    for mapping, source in layers:
        for key, raw in mapping.items():
            for p in _expand_key(key, raw, source):
                values[p.name] = p
    return list(values.values())


def _expand_key(key: str, raw: Any, source: str) -> list[Parameter]:
    m = _INDEXED.match(key)
    if m is None:
        raise SystemDescriptionError(f"{source}: {key!r}: not a variable name (NAME or "
                                     "\"NAME[i]\")")
    base, index = m["base"], m["index"]
    unit, to_si = None, None
    stem, sep, suffix = base.rpartition("_")
    if sep and stem and suffix in model_file.SUFFIXES:
        base = stem
        unit, to_si = model_file.SUFFIXES[suffix]
    if isinstance(raw, list):
        if index is not None:
            raise SystemDescriptionError(f"{source}: {key}: an element takes one value, got an "
                                         "array")
        if not raw:
            raise SystemDescriptionError(f"{source}: {key}: empty array")
        items = [(f"{base}[{i}]", v) for i, v in enumerate(raw, 1)]
    else:
        items = [(base if index is None else f"{base}[{index}]", raw)]
    out = []
    for name, value in items:
        if isinstance(value, bool):
            if to_si is not None:
                raise SystemDescriptionError(f"{source}: {key}: a unit suffix needs a number, "
                                             f"got {value!r}")
            out.append(Parameter(name, "Boolean", value))
        elif isinstance(value, int):
            out.append(Parameter(name, "Integer", value) if to_si is None
                       else Parameter(name, "Real", to_si(float(value)), unit))
        elif isinstance(value, float):
            if not math.isfinite(value):
                raise SystemDescriptionError(f"{source}: {key}: expected a finite number, got "
                                             f"{value!r}")
            out.append(Parameter(name, "Real", value if to_si is None else to_si(value), unit))
        else:
            raise SystemDescriptionError(f"{source}: {key}: expected a number, true/false or "
                                         f"an array of them, got {value!r}")
    return out


def _connection(key: str, unit: Any, where: str) -> Connection:
    m = _CONNECTION.match(key)
    if m is None:
        raise SystemDescriptionError(f"{where}: connection {key!r}: expected "
                                     "\"source.output -> target.input\"")
    if not isinstance(unit, str):
        raise SystemDescriptionError(f"{where}: connection {key!r}: the value is its unit, a "
                                     f"string (\"\" for a Boolean or an Integer), got {unit!r}")
    return Connection(m[1], m[2], m[3], m[4], unit or None)


def _fixed(key: str, value: Any, where: str) -> FixedInput:
    m = re.match(rf"^\s*{_ENDPOINT}\s*$", key)
    if m is None:
        raise SystemDescriptionError(f"{where}: fixed {key!r}: expected \"component.input\"")
    unit = None
    if isinstance(value, dict):
        _known(value, ("value", "unit"), f"{where}: fixed {key!r}", "key")
        unit = value.get("unit") or None
        value = value.get("value")
    if isinstance(value, bool):
        kind = "Boolean"
    elif isinstance(value, int):
        kind = "Integer"
    elif isinstance(value, float) and math.isfinite(value):
        kind = "Real"
    else:
        raise SystemDescriptionError(f"{where}: fixed {key!r}: expected a number or true/false, "
                                     f"got {value!r}")
    return FixedInput(m[1], m[2], kind, value, unit)


# ---- building ---------------------------------------------------------------------------------

def build_system(system: System, out_dir: str | Path,
                 implementation: str = build.DEFAULT_IMPLEMENTATION,
                 backend: Optional[str] = None) -> dict[str, Path]:
    """{component: FMU path}, each distinct FMU built once into OUT_DIR/<first component>/.

    CrossGearTrain is built from its model file (harness.build.build_fmu; two gears whose model
    files have the same content share one FMU), every other kind by
    harness.build.build_component with its default start values: the parameters are the
    master's to set (SSP ParameterBindings, OSP InitialValues), so the two fans share one FMU.
    `implementation` is the components' ("compiled" or "python", harness.build): both have the
    same model description, so the system, its checks and its SSP/OSP files do not change;
    `backend` is CrossGearTrain's ("native" or "pythonfmu", harness.build.build_fmu; None:
    its default), likewise.
    """
    out_dir = Path(out_dir)
    built: dict[tuple, Path] = {}
    fmus: dict[str, Path] = {}
    for c in system.components:
        key = _build_key(c)
        if key not in built:
            target = out_dir / c.name
            built[key] = (build.build_fmu(c.fmu_spec, target, backend=backend,
                                          this_machine=True)
                          if c.kind == CROSSGEARTRAIN
                          else build.build_component(c.kind, target,
                                                     implementation=implementation))
        fmus[c.name] = built[key]
    return fmus


def _build_key(c: Component) -> tuple:
    if c.kind == CROSSGEARTRAIN:
        return c.kind, hashlib.sha256(Path(c.fmu_spec).read_bytes()).hexdigest()
    return (c.kind,)


def read_model_descriptions(fmus: Mapping[str, str | Path]) -> dict:
    """{component: fmpy ModelDescription}, each FMU file read once."""
    from fmpy import read_model_description
    read: dict[Path, Any] = {}
    out = {}
    for name, path in fmus.items():
        path = Path(path).resolve()
        if path not in read:
            read[path] = read_model_description(str(path))
        out[name] = read[path]
    return out


def fmu_file_names(fmus: Mapping[str, str | Path]) -> dict[str, str]:
    """{component: file name} for packing the FMUs into one folder: one file per distinct FMU,
    its own name, made unique (Name_2.fmu) where two distinct FMUs share a name."""
    names: dict[Path, str] = {}
    out = {}
    for component, path in fmus.items():
        path = Path(path).resolve()
        if path not in names:
            name, n = path.name, 1
            while name in names.values():
                n += 1
                name = f"{path.stem}_{n}{path.suffix}"
            names[path] = name
        out[component] = names[path]
    return out


def format_value(type_: str, value: Value) -> str:
    """A value as written in SSP and OSP files (xs:double, xs:int, xs:boolean)."""
    if type_ == "Boolean":
        return "true" if value else "false"
    if type_ == "Integer":
        return str(int(value))
    return repr(float(value))


def parse_value(type_: str, text: str) -> Value:
    if type_ == "Boolean":
        if text not in ("true", "false", "1", "0"):
            raise SystemDescriptionError(f"{text!r}: not a Boolean")
        return text in ("true", "1")
    if type_ == "Integer":
        return int(text)
    return float(text)
