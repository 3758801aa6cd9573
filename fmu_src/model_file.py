"""Model files (models/*.toml): FMU parameter and input start values as data.

A model file maps FMU variable names (fmu_src/crossgear_core/variables.py) to values:

    beta_deg = 15.0                    # suffix _deg: degrees, stored as rad
    k_mean = [5e8, 5e8, 5e8, 5e8]      # an array stands for k_mean[1..4]  [N/m]
    "kappa[1]" = 0.3                   # one element of an indexed variable
    w_in_start_rpm = 600.0             # suffix _rpm: rev/min, stored as rad/s
    b_mm = [0.05, 0.05, 0.05, 0.05]    # suffix _mm: millimetres, stored as m
    "ste_um[1]" = 1.0                  # suffix _um: micrometres, stored as m

Values are in the variable's SI unit unless a suffix converts them; a suffix is allowed only on
a variable of the matching unit (_deg on rad, _rpm on rad/s, _mm and _um on m). TOML tables
only group keys ([geometry], [stiffness], ...): the key names are what count, and a name may be
set once.

Checks, each raising ModelFileError whose message starts with the file path and names the key:
unknown name (with the closest names), wrong type, wrong array length, out of range
(Variable.check), and the cross-parameter rules: sum(kappa) < 1 (the stiffness stays
positive) and one base pitch r/z for the three gears (they mesh).

A studies file (models/studies.toml) holds the sweep protocol of docs/model.md §6 and the studies, each
a list of cases written like a model file (see load_studies).

Pure standard library plus the variable table.
"""
from __future__ import annotations

import difflib
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Optional

from fmu_src.crossgear_core import variables

Value = float | int | bool

# suffix -> (the FMU unit it converts to, conversion to that unit)
SUFFIXES = {
    "deg": ("rad", lambda x: x * variables.DEG),
    "rpm": ("rad/s", lambda x: x * variables.RPM),
    "mm": ("m", lambda x: x / 1000.0),
    "um": ("m", lambda x: x / 1e6),        # micrometres: transmission errors (ste_um[1])
}

_SETTABLE = {v.name: v for v in variables.VARIABLES
             if v.causality in (variables.PARAMETER, variables.INPUT)}
_ELEMENT = re.compile(r"^(?P<base>[A-Za-z_][A-Za-z0-9_]*)\[(?P<index>[0-9]+)\]$")


def _arrays() -> dict[str, list[str]]:
    """Indexed base name -> its element names in index order ("k_mean" -> k_mean[1..4])."""
    arrays: dict[str, list[tuple[int, str]]] = {}
    for name in _SETTABLE:
        m = _ELEMENT.match(name)
        if m:
            arrays.setdefault(m["base"], []).append((int(m["index"]), name))
    return {base: [n for _, n in sorted(items)] for base, items in arrays.items()}


_ARRAYS = _arrays()


class ModelFileError(ValueError):
    """A model or studies file is not valid; the message starts with the file's path."""


@dataclass(frozen=True)
class _Key:
    """What a key of a model file refers to."""

    key: str                   # as written in the file
    names: tuple[str, ...]     # FMU element names it sets (one, or a whole array)
    suffix: Optional[str]      # unit suffix, None if the value is already in the SI unit
    array: bool = False        # the key names a whole indexed variable


def _resolve(key: str) -> Optional[_Key]:
    """Interpret `key` as an FMU name, possibly with a unit suffix; None if it is none."""
    m = _ELEMENT.match(key)
    base, index = (m["base"], f"[{m['index']}]") if m else (key, "")
    candidates = [(base, None)]
    stem, sep, suffix = base.rpartition("_")
    if sep and suffix in SUFFIXES:
        candidates.append((stem, suffix))
    for name, suf in candidates:
        if index:
            if name + index in _SETTABLE:
                return _Key(key, (name + index,), suf)
        elif name in _SETTABLE:
            return _Key(key, (name,), suf)
        elif name in _ARRAYS:
            return _Key(key, tuple(_ARRAYS[name]), suf, array=True)
    return None


def array_length(key: str) -> int:
    """How many elements a model-file key sets as a whole array (k_twist, b_mm: 3, 4), or 0
    for a scalar or an element key (beta_deg, "kappa[1]") and for an unknown key."""
    resolved = _resolve(key)
    return len(resolved.names) if resolved is not None and resolved.array else 0


def _spellings() -> list[str]:
    """Every key a model file may use, for suggestions."""
    out = set(_SETTABLE) | set(_ARRAYS)
    for suffix, (unit, _) in SUFFIXES.items():
        for v in _SETTABLE.values():
            if v.unit == unit:
                m = _ELEMENT.match(v.name)
                out.add(f"{m['base']}_{suffix}" if m else f"{v.name}_{suffix}")
                if m:
                    out.add(f"{m['base']}_{suffix}[{m['index']}]")
    return sorted(out)


_SPELLINGS = _spellings()


def _unknown(key: str) -> str:
    var = variables.BY_NAME.get(key)
    if var is not None:
        return f"{key}: is an {var.causality}; a model file sets parameters and inputs only"
    close = difflib.get_close_matches(key, _SPELLINGS, n=3, cutoff=0.6)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    return f"{key}: no FMU parameter or input of this name{hint}"


def _convert(key: str, var: variables.Variable, raw: Any, suffix: Optional[str]) -> Value:
    """Type-check one scalar, apply the suffix, range-check it; return the SI value."""
    if var.type == "Boolean":
        if not isinstance(raw, bool):
            raise ValueError(f"{key}: expected a Boolean (true or false), got {raw!r}")
        return raw
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        what = "an integer (Integer)" if var.type == "Integer" else "a number (Real)"
        got = "an array" if isinstance(raw, list) else f"{raw!r} ({type(raw).__name__})"
        raise ValueError(f"{key}: expected {what}, got {got}")
    if var.type == "Integer":
        if isinstance(raw, float) and not (math.isfinite(raw) and raw == int(raw)):
            raise ValueError(f"{key}: expected an integer (Integer), got {raw!r}")
        value: Value = int(raw)
    else:
        value = float(raw)
    if suffix is not None:
        unit, to_si = SUFFIXES[suffix]
        if var.unit != unit:
            raise ValueError(f"{key}: suffix _{suffix} converts to {unit}, but {var.name} is in "
                             f"{var.unit or 'no unit'}; drop the suffix _{suffix}")
        value = to_si(value)
    try:
        var.check(value)
    except ValueError as e:
        detail = str(e)
        if suffix is not None:
            lo = -math.inf if var.min is None else var.min
            hi = math.inf if var.max is None else var.max
            factor = SUFFIXES[suffix][1](1.0)
            detail += f" (in {suffix}: [{lo / factor:g}, {hi / factor:g}])"
        raise ValueError(f"{key}: {detail}") from None
    return value


def _flatten(table: Mapping[str, Any]) -> dict[str, Any]:
    """Tables are only grouping: lift every key to the top; a key may appear once."""
    flat: dict[str, Any] = {}
    seen: dict[str, str] = {}

    def walk(t: Mapping[str, Any], where: str) -> None:
        for key, value in t.items():
            if isinstance(value, dict):
                walk(value, f"{where}[{key}]" if not where else f"{where[:-1]}.{key}]")
            elif key in flat:
                raise ValueError(f"{key}: set twice ({seen[key]} and {where or 'top level'})")
            else:
                flat[key], seen[key] = value, where or "top level"

    walk(table, "")
    return flat


def _expand(mapping: Mapping[str, Any], base: Optional[Mapping[str, Value]]) -> dict[str, Value]:
    """expand() without the path prefix: raises plain ValueError."""
    out: dict[str, Value] = {}
    written_as: dict[str, str] = {}
    for key, raw in _flatten(mapping).items():
        resolved = _resolve(key)
        if resolved is None:
            raise ValueError(_unknown(key))
        names = resolved.names
        if resolved.array:
            # the key names a whole indexed variable: it takes an array of all its elements
            stem = _ELEMENT.match(names[0])["base"]
            if not isinstance(raw, list):
                raise ValueError(
                    f"{key}: {stem} is indexed: expected an array of {len(names)} values "
                    f"({stem}[1..{len(names)}]), got {raw!r}; set one element as "
                    f"\"{stem}[1]\"")
            if len(raw) != len(names):
                raise ValueError(
                    f"{key}: expected an array of {len(names)} values "
                    f"({stem}[1..{len(names)}]), got {len(raw)}")
            values = raw
        else:
            if isinstance(raw, list):
                raise ValueError(f"{key}: {names[0]} is a scalar, got an array")
            values = [raw]
        for name, item in zip(names, values):
            elem_key = f"{key}[{_ELEMENT.match(name)['index']}]" if resolved.array else key
            if name in written_as:
                raise ValueError(f"{key}: sets {name}, already set by {written_as[name]}")
            out[name] = _convert(elem_key, _SETTABLE[name], item, resolved.suffix)
            written_as[name] = key
    _check_rules({**variables.default_parameters(), **variables.default_inputs(),
                  **(base or {}), **out}, written_as)
    return out


def _check_rules(values: Mapping[str, Value], written_as: Mapping[str, str]) -> None:
    """Rules across parameters that a single variable's range cannot express."""
    kappa = _ARRAYS["kappa"]
    total = sum(values[n] for n in kappa)
    if not total < 1.0:
        keys = sorted({written_as[n] for n in kappa if n in written_as}) or ["kappa"]
        raise ValueError(
            f"{', '.join(keys)}: sum(kappa[1..{len(kappa)}]) = {total:g} must stay below 1 "
            "(the mesh stiffness must stay positive)")
    pitch = variables.base_pitch_mismatch(*(values[n] for n in ("z_a", "z_b", "z_c", "r_a",
                                                                "r_b", "r_c")))
    if pitch:
        raise ValueError(pitch)


def expand(mapping: Mapping[str, Any], *, base: Optional[Mapping[str, Value]] = None,
           source: str = "<mapping>") -> dict[str, Value]:
    """Apply the suffix convention and array expansion to `mapping`, validating every value.

    Returns {FMU element name: SI value} for exactly the names `mapping` sets (Real as float,
    Integer as int, Boolean as bool). Cross-parameter rules are checked on the values of
    `mapping` over `base` over the variable table's start values. Errors raise ModelFileError
    with a message starting with `source`.
    """
    try:
        return _expand(mapping, base)
    except ValueError as e:
        raise ModelFileError(f"{source}: {e}") from None


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except OSError as e:
        raise ModelFileError(f"{path}: cannot read: {e.strerror or e}") from None
    except tomllib.TOMLDecodeError as e:
        raise ModelFileError(f"{path}: not valid TOML: {e}") from None


def load_model(path: str | Path) -> dict[str, Value]:
    """Read a model file: {FMU name: SI value} for every parameter and input.

    Names the file does not set keep the variable table's start values, so the result is
    always complete; use expand() on the raw TOML to see only what a file sets.
    """
    path = Path(path)
    given = expand(_read_toml(path), source=str(path))
    return {**variables.default_parameters(), **variables.default_inputs(), **given}


def dump_model(values: Mapping[str, Value], comment: str = "") -> str:
    """A model file that load_model reads back as `values` ({FMU name: SI value}, as load_model
    gives them): one quoted key per name, no suffix, the value's own type; `comment` first."""
    lines = [f"# {line}".rstrip() for line in comment.splitlines()]
    for name, value in values.items():
        if name not in _SETTABLE:
            raise ModelFileError(f"dump_model: {name!r} is no parameter or input")
        if isinstance(value, bool):
            text = "true" if value else "false"
        elif isinstance(value, int):
            text = str(value)
        else:
            text = repr(float(value))           # the shortest repr reads back as the same bits
        lines.append(f'"{name}" = {text}')
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# Studies (docs/model.md §6)

@dataclass(frozen=True)
class Protocol:
    """The sweep protocol: frequencies and windows shared by every study."""

    f_min: float            # Hz, lowest mesh frequency of the sweep
    f_max: float            # Hz, highest
    df: float               # Hz, step between sweep points
    settle_periods: int     # mesh periods run before recording, at each point
    record_periods: int     # mesh periods recorded (statistics window), at each point
    b_c: float              # m, normalizing displacement x = delta / b_c
    overrides: dict = field(default_factory=dict)  # FMU values set for every sweep

    def frequencies(self) -> list[float]:
        """The ascending sweep points f_min, f_min + df, ..., f_max."""
        n = int(round((self.f_max - self.f_min) / self.df))
        return [self.f_min + i * self.df for i in range(n + 1)]


@dataclass(frozen=True)
class Study:
    """One parameter study: cases swept in the same protocol, shown in one plot."""

    name: str
    label: str                       # the studied quantity and its unit, for plots
    cases: tuple[dict, ...]          # each {FMU name: SI value}, applied over the model
    values: tuple[float, ...] = ()   # the studied quantity per case in the label's unit


_PROTOCOL = {  # key -> (type, unit for messages)
    "f_min": (float, "Hz"), "f_max": (float, "Hz"), "df": (float, "Hz"),
    "settle_periods": (int, "mesh periods"), "record_periods": (int, "mesh periods"),
    "b_c": (float, "m"),
}
_STUDY_KEYS = ("name", "label", "cases", "values")


def _protocol(table: Any, base: Optional[Mapping[str, Value]], source: str) -> Protocol:
    if not isinstance(table, dict):
        raise ModelFileError(f"{source}: [protocol]: expected a table")
    values: dict[str, Any] = {}
    for key, raw in table.items():
        if key == "set":
            continue
        if key not in _PROTOCOL:
            close = difflib.get_close_matches(key, list(_PROTOCOL) + ["set"], n=3, cutoff=0.6)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise ModelFileError(f"{source}: protocol.{key}: unknown protocol key{hint}")
        kind, unit = _PROTOCOL[key]
        if isinstance(raw, bool) or not isinstance(raw, (int, float)) or (
                kind is int and not isinstance(raw, int)):
            what = "an integer" if kind is int else "a number"
            raise ModelFileError(f"{source}: protocol.{key}: expected {what} [{unit}], "
                                 f"got {raw!r}")
        if not (math.isfinite(raw) and raw > 0):
            raise ModelFileError(f"{source}: protocol.{key} = {raw!r} {unit}: must be positive")
        values[key] = kind(raw)
    missing = [k for k in _PROTOCOL if k not in values]
    if missing:
        raise ModelFileError(f"{source}: [protocol]: missing {', '.join(missing)}")
    if not values["f_max"] > values["f_min"]:
        raise ModelFileError(f"{source}: protocol.f_max = {values['f_max']:g} Hz must exceed "
                             f"f_min = {values['f_min']:g} Hz")
    if not isinstance(table.get("set", {}), dict):
        raise ModelFileError(f"{source}: protocol.set: expected a table of FMU values")
    overrides = expand(table.get("set", {}), base=base, source=f"{source}: protocol.set")
    return Protocol(**values, overrides=overrides)


def _study(n: int, table: Any, base: Optional[Mapping[str, Value]], source: str) -> Study:
    where = f"{source}: study {n}"
    if not isinstance(table, dict):
        raise ModelFileError(f"{where}: expected a table")
    unknown = [k for k in table if k not in _STUDY_KEYS]
    if unknown:
        raise ModelFileError(f"{where}: unknown key {unknown[0]} (allowed: "
                             f"{', '.join(_STUDY_KEYS)})")
    for key in ("name", "label"):
        if not isinstance(table.get(key), str) or not table[key]:
            raise ModelFileError(f"{where}: {key}: expected a non-empty string")
    where = f"{source}: study {table['name']!r}"
    cases = table.get("cases")
    if not isinstance(cases, list) or not cases or not all(isinstance(c, dict) for c in cases):
        raise ModelFileError(f"{where}: cases: expected a non-empty array of tables")
    values = table.get("values", [])
    if not isinstance(values, list) or any(
            isinstance(x, bool) or not isinstance(x, (int, float)) for x in values):
        raise ModelFileError(f"{where}: values: expected an array of numbers")
    if values and len(values) != len(cases):
        raise ModelFileError(f"{where}: values: {len(values)} values for {len(cases)} cases")
    expanded = tuple(expand(case, base=base, source=f"{where} case {i}")
                     for i, case in enumerate(cases, 1))
    return Study(table["name"], table["label"], expanded, tuple(float(x) for x in values))


def load_studies(path: str | Path, base: Optional[Mapping[str, Value]] = None
                 ) -> tuple[Protocol, tuple[Study, ...]]:
    """Read a studies file: the sweep protocol and the studies, every case validated.

    Layout: a [protocol] table (f_min, f_max, df [Hz], settle_periods, record_periods,
    b_c [m], and an optional [protocol.set] of FMU values for every sweep), then one [[study]]
    table per study with name, label, cases (an array of model-file mappings: the values that
    differ from the model) and optional values (per case, for legends). Cross-parameter rules
    are checked for each case over `base` (e.g. load_model's result; default: the start values).
    """
    path = Path(path)
    source = str(path)
    data = _read_toml(path)
    unknown = [k for k in data if k not in ("protocol", "study")]
    if unknown:
        raise ModelFileError(f"{source}: {unknown[0]}: unknown top-level key "
                             "(allowed: protocol, study)")
    if "protocol" not in data:
        raise ModelFileError(f"{source}: missing [protocol] table")
    protocol = _protocol(data["protocol"], base, source)
    studies = data.get("study", [])
    if not isinstance(studies, list) or not studies:
        raise ModelFileError(f"{source}: expected at least one [[study]] table")
    result = tuple(_study(n, t, base, source) for n, t in enumerate(studies, 1))
    names = [s.name for s in result]
    dup = next((x for x in names if names.count(x) > 1), None)
    if dup is not None:
        raise ModelFileError(f"{source}: study name {dup!r} used twice")
    return protocol, result
