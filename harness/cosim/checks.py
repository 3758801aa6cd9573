"""A co-simulation system checked against its FMUs (harness/cosim/system.py reads the file):
check_system refuses a system whose description does not fit its FMUs, naming the connection
or variable, and returns it with every value typed as the FMU declares it (an integer written
for a Real becomes a float) and every connection's type.
"""
from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Mapping, Optional

from harness.cosim.system import (TYPES, Connection, FixedInput, Parameter, System,
                                  SystemDescriptionError, Value, name_hint)

def _unit(variable) -> Optional[str]:
    if variable.type != "Real":
        return None
    declared = getattr(variable, "declaredType", None)
    return variable.unit or (declared.unit if declared is not None else None) or None


def _what(variable) -> str:
    """'an input (Real, N.m)', 'a parameter (Integer)'."""
    unit = _unit(variable)
    article = "an" if variable.causality[0] in "aeiou" else "a"
    return f"{article} {variable.causality} ({variable.type}{', ' + unit if unit else ''})"


class _Variables:
    """One component's FMU variables by name."""

    def __init__(self, component: str, description):
        self.component = component
        self.by_name = {v.name: v for v in description.modelVariables}

    def get(self, name: str, context: str):
        v = self.by_name.get(name)
        if v is None:
            raise SystemDescriptionError(f"{context}: {self.component} has no variable "
                                         f"{name!r}{name_hint(name, self.by_name)}")
        return v


def check_system(system: System, model_descriptions: Mapping[str, Any]) -> System:
    """`system` with every value and connection typed from its FMUs, or SystemDescriptionError
    naming the connection or variable: an unknown component or variable, a connection that does
    not start at an output or end at an input, types or units that differ, an input connected
    twice, an input neither connected nor given a fixed value, a parameter the FMU does not
    have, or a value of the wrong type."""
    fmus = _Components(system, model_descriptions)
    fed: dict[str, str] = {}                 # "comp.input" -> what feeds it
    connections = tuple(_checked_connection(conn, fmus, fed) for conn in system.connections)
    fixed = tuple(_checked_fixed(f, fmus, fed) for f in system.fixed_inputs)
    for c in system.components:
        for v in fmus.of(c.name).by_name.values():
            if v.causality == "input" and f"{c.name}.{v.name}" not in fed:
                raise SystemDescriptionError(
                    f"input {c.name}.{v.name} ({_what(v)}): neither connected nor given a "
                    f"fixed value; add a connection \"... -> {c.name}.{v.name}\" or "
                    f"\"{c.name}.{v.name}\" under [fixed]")
    components = tuple(replace(c, parameters=tuple(_checked_parameter(c.name, p,
                                                                      fmus.of(c.name), fed)
                                                   for p in c.parameters))
                       for c in system.components)
    return replace(system, components=components, connections=connections,
                   fixed_inputs=fixed)


class _Components:
    """Every component's FMU variables, each component named once."""

    def __init__(self, system: System, model_descriptions: Mapping[str, Any]):
        self.names = [c.name for c in system.components]
        dup = next((n for n in self.names if self.names.count(n) > 1), None)
        if dup is not None:
            raise SystemDescriptionError(f"component {dup!r} appears twice")
        self.variables = {}
        for c in system.components:
            if c.name not in model_descriptions:
                raise SystemDescriptionError(f"component {c.name}: no FMU model description "
                                             "given")
            self.variables[c.name] = _Variables(c.name, model_descriptions[c.name])

    def of(self, component: str, context: str = "") -> _Variables:
        if component not in self.variables:
            raise SystemDescriptionError(f"{context}: no component {component!r}"
                                         f"{name_hint(component, self.variables)} (components: "
                                         f"{', '.join(self.names)})")
        return self.variables[component]


def _checked_connection(conn: Connection, fmus: _Components, fed: dict) -> Connection:
    context = f"connection {conn}"
    source = fmus.of(conn.source_component, context).get(conn.source_variable, context)
    target = fmus.of(conn.target_component, context).get(conn.target_variable, context)
    if source.causality != "output":
        raise SystemDescriptionError(f"{context}: the source {conn.source} is "
                                     f"{_what(source)}; a connection starts at an output")
    if target.causality != "input":
        raise SystemDescriptionError(f"{context}: the target {conn.target} is "
                                     f"{_what(target)}; a connection ends at an input")
    if source.type != target.type:
        raise SystemDescriptionError(f"{context}: type mismatch: {conn.source} is "
                                     f"{source.type}, {conn.target} is {target.type}")
    s_unit, t_unit = _unit(source), _unit(target)
    if s_unit != t_unit:
        raise SystemDescriptionError(f"{context}: unit mismatch: {conn.source} is in "
                                     f"{s_unit or 'no unit'}, {conn.target} in "
                                     f"{t_unit or 'no unit'}")
    if conn.unit != s_unit:
        raise SystemDescriptionError(f"{context}: the connection is declared in "
                                     f"{conn.unit or 'no unit'}, but {conn.source} and "
                                     f"{conn.target} are in {s_unit or 'no unit'}")
    if conn.target in fed:
        raise SystemDescriptionError(f"{context}: {conn.target} is connected twice "
                                     f"({fed[conn.target]} and {conn})")
    fed[conn.target] = f"connection {conn}"
    return replace(conn, type=source.type)


def _checked_fixed(f: FixedInput, fmus: _Components, fed: dict) -> FixedInput:
    context = f"fixed input {f.target}"
    var = fmus.of(f.component, context).get(f.variable, context)
    if var.causality != "input":
        raise SystemDescriptionError(f"{context}: is {_what(var)}; [fixed] gives inputs a "
                                     "value (parameters go in the component's set)")
    if f.target in fed:
        raise SystemDescriptionError(f"{context}: also fed by {fed[f.target]}; an input is "
                                     "either connected or fixed")
    value = _typed(f.type, f.value, var, context)
    if f.unit is not None and f.unit != _unit(var):
        raise SystemDescriptionError(f"{context}: given in {f.unit}, but {f.target} is in "
                                     f"{_unit(var) or 'no unit'}")
    fed[f.target] = context
    return FixedInput(f.component, f.variable, var.type, value, _unit(var))


def _checked_parameter(component: str, p: Parameter, fmu: _Variables,
                       fed: Mapping[str, str]) -> Parameter:
    context = f"parameter {component}.{p.name}"
    var = fmu.get(p.name, context)
    target = f"{component}.{p.name}"
    if var.causality == "input":
        # the start value of an input: allowed for a connected one (what it holds until the
        # first transfer); a fixed input has its value under [fixed] only
        if not fed.get(target, "").startswith("connection"):
            where = fed.get(target) or "nothing"
            raise SystemDescriptionError(
                f"start value {target}: {target} is an input fed by {where}; a start value is "
                "for a connected input (give a fixed input its value under [fixed] only)")
        value = _typed(p.type, p.value, var, f"start value {target}")
        return Parameter(p.name, var.type, value, _unit(var), "input")
    if var.causality != "parameter" or var.variability not in ("fixed", "tunable"):
        raise SystemDescriptionError(f"{context}: is {_what(var)}, {var.variability}; only a "
                                     f"fixed or tunable parameter, or the start value of a "
                                     f"connected input, is set")
    value = _typed(p.type, p.value, var, context)
    unit = _unit(var)
    if p.unit is not None and p.unit != unit:
        raise SystemDescriptionError(f"{context}: the value was given in {p.unit} (a unit "
                                     f"suffix), but the variable is in {unit or 'no unit'}")
    return Parameter(p.name, var.type, value, unit)


def _typed(given: str, value: Value, var, context: str) -> Value:
    """The value as the FMU's type: an Integer written for a Real becomes a float; anything
    else that differs is refused."""
    if var.type not in TYPES:
        raise SystemDescriptionError(f"{context}: a {var.type} variable (only Real, Integer and "
                                     "Boolean are supported)")
    if var.type == given:
        typed = value
    elif var.type == "Real" and given == "Integer":
        typed = float(value)
    else:
        raise SystemDescriptionError(f"{context}: type mismatch: the value {value!r} is "
                                     f"{given}, the variable is {var.type}")
    _in_range(typed, var, context)
    return typed


def _in_range(value: Value, var, context: str) -> None:
    """The FMU's declared min/max, checked when the system is checked: a value out of range
    is a mistake in the system file, refused before any FMU runs."""
    if var.type == "Boolean":
        return
    low = float(var.min) if getattr(var, "min", None) not in (None, "") else -math.inf
    high = float(var.max) if getattr(var, "max", None) not in (None, "") else math.inf
    if not low <= value <= high:
        unit = f" {_unit(var)}" if _unit(var) else ""
        raise SystemDescriptionError(f"{context} = {value!r}{unit} is out of range: allowed "
                                     f"[{low:g}, {high:g}]{unit}")
