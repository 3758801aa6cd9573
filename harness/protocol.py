"""The sweep protocol and the model's names: the defaults every experiment shares, once.

    grid, plans, protocol_set = load_protocol(studies=DEFAULT_STUDIES, model=DEFAULT_MODEL)
    frequencies(grid.f_min, grid.f_max, grid.df)           # the sweep grid, ascending
    parse_settings(["beta_deg=20", "w_in_start_rpm=600"])  # {FMU name: SI value}

docs/model.md §6 defines the protocol: mesh frequencies 200..3000 Hz in 10 Hz steps, 200 mesh
periods settled and 100 recorded per point, x = δ/b_c with b_c = 0.05 mm, the mesh phase
prescribed by f_mesh. models/studies.toml holds the same values as data ([protocol], and
[protocol.set] for the FMU values every sweep uses); load_protocol reads it with the project's
model-file reader (fmu_src/model_file.py, which the harness may use: it knows the variable
table and the file format, nothing of the FMU's internals).
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional, Sequence

from fmu_src import model_file

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_MODEL = ROOT / "models" / "baseline.toml"
DEFAULT_STUDIES = ROOT / "models" / "studies.toml"

# docs/model.md §6 defaults (models/studies.toml [protocol] holds the same values as data)
F_MIN = 200.0          # Hz
F_MAX = 3000.0         # Hz
DF = 10.0              # Hz
SETTLE = 200           # mesh periods before recording, per point
RECORD = 100           # mesh periods recorded, per point
B_C = 5e-5             # m, x = delta / b_c, fixed across studies
POINCARE = 20          # mesh periods sampled on the Poincaré section at the end of a point:
                       # enough to see a period up to poincare.P_MAX = 8 repeat twice
# studies.toml [protocol.set]: f_mesh prescribed, the paper's start (mean-stiffness equilibrium)
PROTOCOL_SET = {"mesh_phase_source": 0, "start_state": 0}
DRIVEN = ("f_mesh", "stats_reset")        # set by a sweep at every point, never a case value

DIRECTIONS = ("forward", "backward")
STUDY_ALIASES = {"load": "torque"}        # the paper calls the torque study "load"

# The FMU's outputs the harness reads (docs/model.md §5)
N_U, N_MESH, N_MODE = 7, 4, 6
# the sweep rows' (and CSVs') names of the FMU's sep_frac[i] and back_frac[i], mesh i
SEP_COLUMN, BACK_COLUMN = "sep{}", "back{}"
U_NAMES = [f"u[{i}]" for i in range(1, N_U + 1)]
V_NAMES = [f"v[{i}]" for i in range(1, N_U + 1)]
F_NAMES = [f"F_mesh[{i}]" for i in range(1, N_MESH + 1)]
CONTACT_NAMES = [f"contact[{i}]" for i in range(1, N_MESH + 1)]
OMEGA_N_NAMES = ["k_mean[1]", "J_a1", "J_b1", "r_a", "r_b"]


class ProtocolError(ValueError):
    """A studies or model file, or a setting, that cannot be used; the message says why."""


@dataclass(frozen=True)
class Grid:
    """The sweep protocol: frequencies [Hz] and windows [mesh periods] per point."""

    f_min: float = F_MIN
    f_max: float = F_MAX
    df: float = DF
    settle: int = SETTLE
    record: int = RECORD

    def frequencies(self) -> list[float]:
        return frequencies(self.f_min, self.f_max, self.df)


@dataclass(frozen=True)
class StudyPlan:
    """What to sweep: a study's cases as FMU start values, with their legend values."""

    name: str
    label: str                                  # studied quantity and unit, for legends
    values: tuple[float, ...]                   # per case, in the label's unit
    cases: tuple[Mapping[str, Any], ...]        # per case {FMU name: SI value}

    def __post_init__(self):
        if not self.cases:
            raise ValueError(f"study {self.name!r}: no cases")
        if self.values and len(self.values) != len(self.cases):
            raise ValueError(f"study {self.name!r}: {len(self.values)} values for "
                             f"{len(self.cases)} cases")

    def value(self, index: int) -> Optional[float]:
        return self.values[index] if self.values else None


def frequencies(f_min: float = F_MIN, f_max: float = F_MAX, df: float = DF) -> list[float]:
    """The ascending points f_min, f_min + df, ..., f_max (f_max included if on the grid)."""
    if not (math.isfinite(f_min) and f_min > 0):
        raise ValueError(f"f_min = {f_min!r} Hz: must be a positive number")
    if not (math.isfinite(f_max) and f_max >= f_min):
        raise ValueError(f"f_max = {f_max!r} Hz: must be >= f_min = {f_min!r} Hz")
    if not (math.isfinite(df) and df > 0):
        raise ValueError(f"df = {df!r} Hz: must be positive")
    n = int(math.floor((f_max - f_min) / df + 1e-9))
    return [round(f_min + i * df, 9) for i in range(n + 1)]


def ordered(freqs: Iterable[float], direction: str) -> list[float]:
    """`freqs` ascending for 'forward', descending for 'backward'."""
    check_direction(direction)
    return sorted((float(f) for f in freqs), reverse=(direction == "backward"))


def check_direction(direction: str) -> str:
    if direction not in DIRECTIONS:
        raise ValueError(f"direction {direction!r}: expected one of {', '.join(DIRECTIONS)}")
    return direction


def omega_n(values: Mapping[str, float]) -> float:
    """ω_n = sqrt(k_mean[1] / m_e1) [rad/s], m_e1 = m_a1·m_b1/(m_a1 + m_b1), m = J/r²."""
    m_a1 = values["J_a1"] / values["r_a"] ** 2
    m_b1 = values["J_b1"] / values["r_b"] ** 2
    return math.sqrt(values["k_mean[1]"] / (m_a1 * m_b1 / (m_a1 + m_b1)))


# ---- the files --------------------------------------------------------------------------------

def _read(studies: str | Path, model: str | Path):
    try:
        base = model_file.load_model(model)
        return model_file.load_studies(studies, base=base)
    except model_file.ModelFileError as exc:
        raise ProtocolError(str(exc)) from None
    except OSError as exc:
        raise ProtocolError(f"{exc.filename}: {exc.strerror}") from None


def model_values(model: str | Path = DEFAULT_MODEL) -> dict:
    """{FMU name: SI value} of every parameter and input of a model file."""
    try:
        return model_file.load_model(model)
    except model_file.ModelFileError as exc:
        raise ProtocolError(str(exc)) from None


def protocol_set(studies: str | Path = DEFAULT_STUDIES,
                 model: Optional[str | Path] = None) -> dict:
    """The FMU values every sweep uses (studies file [protocol.set]), checked over the model."""
    protocol, _ = _read(studies, model or DEFAULT_MODEL)
    return dict(protocol.overrides)


def load_protocol(studies: str | Path = DEFAULT_STUDIES, model: str | Path = DEFAULT_MODEL,
                  names: Optional[Sequence[str]] = None, f_min: Optional[float] = None,
                  f_max: Optional[float] = None, df: Optional[float] = None,
                  settle: Optional[int] = None, record: Optional[int] = None
                  ) -> tuple[Grid, list[StudyPlan], dict]:
    """(grid, study plans, protocol values) from the studies and model files.

    `names`: the studies to plan (default all; "load" is the torque study); the grid values
    given override the file's protocol. Each case is the protocol's values under the case's.
    """
    protocol, studies_read = _read(studies, model)
    if abs(protocol.b_c - B_C) > 1e-12 * B_C:
        raise ProtocolError(f"{studies}: protocol.b_c = {protocol.b_c:g} m, but the harness "
                            f"normalizes by b_c = {B_C:g} m (docs/model.md §6)")
    grid = Grid(f_min=protocol.f_min if f_min is None else f_min,
                f_max=protocol.f_max if f_max is None else f_max,
                df=protocol.df if df is None else df,
                settle=protocol.settle_periods if settle is None else settle,
                record=protocol.record_periods if record is None else record)
    _check_grid(grid)
    chosen = _chosen(studies_read, names, studies)
    plans = [StudyPlan(s.name, s.label, tuple(s.values),
                       tuple(_case(s.name, n, case, protocol.overrides, studies)
                             for n, case in enumerate(s.cases, 1)))
             for s in chosen]
    return grid, plans, dict(protocol.overrides)


def _check_grid(grid: Grid) -> None:
    if int(grid.settle) != grid.settle or grid.settle < 0:
        raise ProtocolError(f"settle = {grid.settle}: must be an integer >= 0 mesh periods")
    if int(grid.record) != grid.record or grid.record < 1:
        raise ProtocolError(f"record = {grid.record}: must be an integer >= 1 mesh periods")
    try:
        grid.frequencies()
    except ValueError as exc:
        raise ProtocolError(f"fmin/fmax/df: {exc}") from None


def _chosen(studies, names, source) -> list:
    known = [s.name for s in studies]
    if names is None or list(names) == ["all"]:
        return list(studies)
    out = []
    for wanted in names:
        name = wanted if wanted in known else STUDY_ALIASES.get(wanted, wanted)
        if name not in known:
            raise ProtocolError(f"study {wanted!r}: not in {source} (studies: "
                                f"{', '.join(known)}, all; load = torque)")
        out += [s for s in studies if s.name == name]
    return out


def _case(study: str, n: int, case: Mapping, overrides: Mapping, source) -> dict:
    driven = sorted(set(DRIVEN) & set(case))
    if driven:
        raise ProtocolError(f"{source}: study {study!r} case {n}: {driven[0]} is driven by "
                            "the sweep and cannot be a case value")
    return {**overrides, **case}


# ---- settings written as in a model file ------------------------------------------------------

def parse_settings(items: Sequence[str], source: str = "--set") -> dict:
    """NAME=VALUE texts as a model file would write them: {FMU name: SI value}.

    NAME is an FMU parameter or input, an element ("k_mean[1]"), or a name with a model-file
    unit suffix (beta_deg, w_in_start_rpm, b_mm: converted to rad, rad/s, m); VALUE a TOML
    value (a number, true/false, an array for a whole indexed variable). Each value is checked
    against the variable table's type and range.
    """
    raw: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name, text = name.strip(), text.strip()
        if not sep or not name or not text:
            raise ProtocolError(f"{source} {item!r}: expected NAME=VALUE")
        raw[name] = _value(item, text, source)
    try:
        return model_file.expand(raw, source=source)
    except model_file.ModelFileError as exc:
        raise ProtocolError(str(exc)) from None


def _value(item: str, text: str, source: str) -> Any:
    """A TOML value, or a number TOML does not spell (".5", "5.")."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        pass
    try:
        return float(text)
    except ValueError:
        raise ProtocolError(f"{source} {item!r}: {text!r} is not a number, true/false or an "
                            "array of numbers") from None


def study_case(spec: str, studies: str | Path = DEFAULT_STUDIES,
               model: str | Path = DEFAULT_MODEL) -> dict:
    """The values of a study case written STUDY:N (1-based), e.g. "backlash:3"."""
    _, studies_read = _read(studies, model)
    name, _, number = spec.partition(":")
    name = STUDY_ALIASES.get(name, name)
    by_name = {s.name: s for s in studies_read}
    if name not in by_name or not number.isdigit() or \
            not 1 <= int(number) <= len(by_name[name].cases):
        cases = "; ".join(f"{s.name}:1..{len(s.cases)}" for s in studies_read)
        raise ProtocolError(f"{spec!r}: expected STUDY:N, one of {cases}")
    return dict(by_name[name].cases[int(number) - 1])
