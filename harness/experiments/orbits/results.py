"""What an orbit computation finds: OrbitPoint, Bifurcation, Branch (with its Origin),
OrbitsResult (with its Derivation when mapped): frozen, built once a computation is done
(continuation.py traces in BranchTrace).

Part of harness.experiments.orbits; the method is docs/orbits.md ("The method").
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Optional

import numpy as np

from harness.analysis import floquet
from harness.jsondata import FrozenMap
from harness.protocol import B_C

from .settings import OrbitSettings, Parameter


@dataclass(frozen=True)
class OrbitPoint:
    """A periodic orbit of a branch: its start on the section and what the FMU says of it."""

    lam: float                         # the continuation parameter's value
    f_mesh: float                      # Hz
    period: int                        # mesh periods of the map
    x: np.ndarray                      # (10,) scaled start state on the section
    state: np.ndarray                  # (10,) the same in SI: u[1..4], u[6] [m], v.. [m/s]
    multipliers: np.ndarray            # (10,) complex, largest modulus first
    stable: bool
    stats: Mapping[str, float]         # ORBIT_STATS over the orbit's n periods
    d_min: np.ndarray                  # (4,) smallest delta_i on the orbit [m]
    d_max: np.ndarray                  # (4,) largest [m]
    backlash: np.ndarray               # (4,) b_i [m]
    true_period: int                   # the smallest p dividing period with P_p(x) = x
    distinct: float                    # min over proper divisors p of |P_p(x) - x| (x units)
    iterations: int                    # Newton iterations of its correction
    residual: float                    # |P_n(x) - x| at convergence (x units)
    residuals: tuple[float, ...]       # every iteration's residual
    monodromy: np.ndarray = field(repr=False, default=None)   # (10, 10)
    p_lam: np.ndarray = field(repr=False, default=None)       # (10,) dP/d(lam/scale)
    tangent: np.ndarray = field(repr=False, default=None)     # (11,) unit, (x, lam/scale)
    crossing: bool = False             # the orbit crosses a contact boundary
    boundary: float = math.inf         # its extremes' distance from the nearest one (x)

    @property
    def Kd(self) -> np.ndarray:
        return np.array([self.stats[f"Kd[{i}]"] for i in range(1, 5)])

    @property
    def x_rms(self) -> np.ndarray:
        return np.array([self.stats[f"rms_u[{i}]"] for i in range(1, 8)]) / B_C

    @property
    def min_gap(self) -> np.ndarray:
        return floquet.min_gap(self.d_min, self.d_max, self.backlash)

    @property
    def grazing(self) -> dict:
        return floquet.grazing_tests(self.d_min, self.d_max, self.backlash)

    @property
    def tests(self) -> dict:
        return floquet.tests(self.multipliers)


@dataclass(frozen=True)
class Bifurcation:
    kind: str                          # floquet.KINDS
    branch: int
    lam: float
    f_mesh: float
    multiplier: complex                # floquet.critical_multiplier
    point: OrbitPoint                  # the orbit at the located bifurcation
    mesh: Optional[int] = None         # grazing: mesh 1..4
    test: str = ""                     # which test changed sign (floquet docstring; "turn")
    bracket: tuple[float, float] = (math.nan, math.nan)   # final bracket in lam
    child: Optional[int] = None        # period doubling: the branch started from here


@dataclass(frozen=True)
class Origin:
    """Where a switched branch starts (orbits.json's "origin", these keys in this order)."""

    branch: int                        # the parent branch's id
    bifurcation: int                   # the index of its bifurcation in OrbitsResult.bifurcations
    kind: str                          # "period_doubling" or "branch_point" (what it switched at)
    step: float                        # the eps the branch was started with (x units)


@dataclass(frozen=True)
class Branch:
    id: int
    period: int
    parameter: str
    points: tuple[OrbitPoint, ...] = ()
    origin: Optional[Origin] = None    # None on a branch not switched to
    end: str = ""                      # why the branch ends
    joined: Optional[int] = None       # the parent's bifurcation (index) it ended on

    def __post_init__(self):
        object.__setattr__(self, "points", tuple(self.points))   # a list given is copied


@dataclass(frozen=True)
class Derivation:
    """How a result was mapped from the baseline's (experiments/homogeneity.py): b' = b +
    shift_m on every mesh, the torques times load_factor (orbits.json's "derived")."""

    shift_m: float
    load_factor: float


@dataclass(frozen=True)
class OrbitsResult:
    parameter: Parameter
    settings: OrbitSettings
    branches: tuple[Branch, ...] = ()
    bifurcations: tuple[Bifurcation, ...] = ()
    seconds: float = 0.0
    evaluations: int = 0
    counts: Mapping[str, int] = field(default_factory=FrozenMap)   # evaluations by purpose
    values: Mapping[str, Any] = field(default_factory=FrozenMap)   # the map's FMU values
    scale: Optional[np.ndarray] = None               # (10,) x = state / scale
    derived: Optional[Derivation] = None             # mapped from another case's branches,
                                                     # not traced

    def __post_init__(self):
        # lists and dicts given (a hand-made result) are held as tuples and read-only maps
        object.__setattr__(self, "branches", tuple(self.branches))
        object.__setattr__(self, "bifurcations", tuple(self.bifurcations))
        object.__setattr__(self, "counts", FrozenMap(self.counts))
        object.__setattr__(self, "values", FrozenMap(self.values))

    def branch_periods(self) -> dict[int, int]:
        return {b.id: b.period for b in self.branches}
