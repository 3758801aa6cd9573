"""Variable tables of the component FMUs: one table per component, read by everything.

The slave registers exactly these variables in table order (value reference = position), the
exporter writes their units, ranges, descriptions and dependencies into modelDescription.xml,
and the physics and the exporter check values against the same ranges.

The fields are those of CrossGearTrain's table (fmu_src/crossgear_core/variables.py), less
its core-array slot (a component keeps its values by name) and plus `start_from`. The class
is written again here rather than imported: this module ships inside each component FMU and
is loaded there under a build-unique package name, so it cannot import fmu_src (the FMU must
not need this project installed in the Python that runs it). The units that both tables
define are tested to be the same (tests/fmu_src/components/test_components.py).

Pure standard library.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict, Iterable, Optional, Tuple

PARAMETER = "parameter"
INPUT = "input"
OUTPUT = "output"

RPM = 2.0 * math.pi / 60.0


class ModelError(ValueError):
    """A refused value, parameter combination, call or state; the message names what and why."""


@dataclass(frozen=True)
class Variable:
    """One scalar FMU variable of a component."""

    name: str                      # FMU name, structured: "t_sched[1]"
    type: str                      # "Real" | "Integer" | "Boolean"
    causality: str                 # parameter | input | output
    variability: str               # fixed | discrete | continuous
    description: str
    unit: Optional[str] = None     # a key of UNITS, None for dimensionless
    display_unit: Optional[str] = None
    start: Any = None              # parameters and inputs only
    min: Optional[float] = None
    max: Optional[float] = None
    depends_on: Tuple[str, ...] = ()   # outputs: the inputs with direct feedthrough
    start_from: Optional[str] = None   # inputs: a parameter whose value is also this start

    def check(self, value) -> None:
        """Raise ModelError naming this variable, the value and the allowed range."""
        if self.type == "Boolean":
            if not (isinstance(value, bool) or (isinstance(value, int) and value in (0, 1))):
                raise ModelError(f"{self.name}: expected a Boolean, got {value!r}")
            return
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ModelError(f"{self.name}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ModelError(f"{self.name} = {value!r}: expected a finite number "
                             f"in {self.range_text()}")
        if self.type == "Integer" and int(value) != value:
            raise ModelError(f"{self.name} = {value!r}: expected an integer in "
                             f"{self.range_text()}")
        lo = -math.inf if self.min is None else self.min
        hi = math.inf if self.max is None else self.max
        if not lo <= value <= hi:
            unit = f" {self.unit}" if self.unit else ""
            raise ModelError(f"{self.name} = {value!r}{unit} is out of range: allowed "
                             f"{self.range_text()}")

    def range_text(self) -> str:
        lo = "-inf" if self.min is None else f"{self.min:g}"
        hi = "inf" if self.max is None else f"{self.max:g}"
        return f"[{lo}, {hi}]" + (f" {self.unit}" if self.unit else "")

    def convert(self, value):
        """A checked value as the Python type the physics uses (float, int or bool)."""
        self.check(value)
        if self.type == "Boolean":
            return bool(value)
        if self.type == "Integer":
            return int(value)
        return float(value)


# Units (FMI 2 UnitDefinitions): name -> (SI base-unit exponents, display units {name: factor}),
# display = value * factor, as in CrossGearTrain's table.
UNITS = {
    "s": ({"s": 1}, {}),
    "rad": ({"rad": 1}, {"deg": 180.0 / math.pi}),
    "rad/s": ({"rad": 1, "s": -1}, {"rpm": 1.0 / RPM}),
    "N.m": ({"kg": 1, "m": 2, "s": -2}, {}),
    "W": ({"kg": 1, "m": 2, "s": -3}, {}),
    "kg.m2": ({"kg": 1, "m": 2}, {}),
    "N.m/rad": ({"kg": 1, "m": 2, "s": -2, "rad": -1}, {}),
    "N.m.s/rad": ({"kg": 1, "m": 2, "s": -1, "rad": -1}, {}),
    "N.m.s2/rad2": ({"kg": 1, "m": 2, "rad": -2}, {}),
}


class Table:
    """Builds a variable table in order: parameters, inputs, outputs as they are added."""

    def __init__(self):
        self.variables: list[Variable] = []

    def _add(self, name, type_, causality, description, **kw) -> None:
        variability = kw.pop("variability", None)
        if variability is None:
            if causality == PARAMETER:
                variability = "fixed"
            else:
                variability = "continuous" if type_ == "Real" else "discrete"
        if unit := kw.get("unit"):
            if unit == "rad/s" and "display_unit" not in kw:
                kw["display_unit"] = "rpm"
        self.variables.append(Variable(name, type_, causality, variability, description, **kw))

    def parameter(self, name, description, start, lo, hi, unit=None, type_="Real", **kw):
        self._add(name, type_, PARAMETER, description, unit=unit, start=start, min=lo, max=hi,
                  **kw)

    def input(self, name, description, start, lo=None, hi=None, unit=None, type_="Real", **kw):
        self._add(name, type_, INPUT, description, unit=unit, start=start, min=lo, max=hi, **kw)

    def output(self, name, description, unit=None, type_="Real", **kw):
        self._add(name, type_, OUTPUT, description, unit=unit, **kw)

    def done(self) -> Tuple[Variable, ...]:
        table = tuple(self.variables)
        check_table(table)
        return table


def check_table(table: Iterable[Variable]) -> None:
    """A table's own consistency; ValueError naming the variable (a programming error)."""
    table = tuple(table)
    names = [v.name for v in table]
    if len(set(names)) != len(names):
        raise ValueError(f"duplicate variable names in {names}")
    inputs = {v.name for v in table if v.causality == INPUT}
    parameters = {v.name for v in table if v.causality == PARAMETER}
    for v in table:
        if v.type not in ("Real", "Integer", "Boolean"):
            raise ValueError(f"{v.name}: type {v.type!r}")
        if v.unit is not None and (v.type != "Real" or v.unit not in UNITS):
            raise ValueError(f"{v.name}: unit {v.unit!r} (only Real variables, units of UNITS)")
        if v.display_unit is not None and v.display_unit not in UNITS[v.unit][1]:
            raise ValueError(f"{v.name}: display unit {v.display_unit!r} of {v.unit!r}")
        if v.causality in (PARAMETER, INPUT):
            v.check(v.start)
        elif v.start is not None:
            raise ValueError(f"{v.name}: an output has no start value (initial=calculated)")
        if v.type == "Boolean" and (v.min is not None or v.max is not None):
            raise ValueError(f"{v.name}: a Boolean has no range")
        if v.causality != OUTPUT and v.depends_on:
            raise ValueError(f"{v.name}: only outputs have dependencies")
        for dep in v.depends_on:
            if dep not in inputs:
                raise ValueError(f"{v.name}: depends on {dep!r}, which is not an input")
        if v.start_from is not None and (v.causality != INPUT or v.start_from not in parameters):
            raise ValueError(f"{v.name}: start_from {v.start_from!r} must name a parameter")


def by_name(table: Iterable[Variable]) -> Dict[str, Variable]:
    return {v.name: v for v in table}


def of(table: Iterable[Variable], causality: str) -> Tuple[Variable, ...]:
    return tuple(v for v in table if v.causality == causality)


def start_values(table: Iterable[Variable], causality: str) -> Dict[str, Any]:
    """{name: start} of the parameters or inputs, as the physics' Python types."""
    return {v.name: v.convert(v.start) for v in of(table, causality)}


def checked(table: Iterable[Variable], causality: str, values: Dict[str, Any]) -> Dict[str, Any]:
    """`values` complete and checked for every variable of `causality`: ModelError names a
    missing, unknown or out-of-range one."""
    group = of(table, causality)
    if not isinstance(values, dict):
        raise ModelError(f"{causality} values: expected a mapping, got {type(values).__name__}")
    known = {v.name for v in group}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ModelError(f"no {causality} named {unknown[0]!r}")
    missing = [v.name for v in group if v.name not in values]
    if missing:
        raise ModelError(f"{causality} {missing[0]} has no value")
    return {v.name: v.convert(values[v.name]) for v in group}


def finite(value, what: str) -> float:
    """A state number: ModelError naming `what` unless a finite int or float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ModelError(f"state field {what} = {value!r} is not a finite number")
    return float(value)


def check_state_header(state, fmt: str, version: int) -> None:
    if not isinstance(state, dict) or state.get("format") != fmt \
            or state.get("version") != version:
        got = ((state.get("format"), state.get("version")) if isinstance(state, dict)
               else type(state).__name__)
        raise ModelError(f"not a {fmt} state of version {version}: {got}")
