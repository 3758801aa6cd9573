"""Periodic orbits through the FMU: shooting, Floquet multipliers, arclength continuation.

    result = orbits(fmu, values=protocol, parameter=frequency_parameter(200, 3000, 10),
                    max_period=2)
    for branch in result.branches:          # period-1 branch, then period-doubled ones
        for p in branch.points:             # OrbitPoint: f_mesh, stable, multipliers, Kd ...
    result.bifurcations                     # fold, period doubling, Neimark-Sacker, grazing

The stroboscopic map. A period-n orbit is a fixed point of P_n, the map over n mesh periods of
the vibration state x (docs/model.md §4.1: delta_1..4, delta_6 and their rates; the rigid
rotation excluded) on the section mesh phase 0. One FMU instance evaluates it: restart it in
initialization mode, set the start_* parameters to x (start_state = 2, start_phase = 0,
mesh_phase_source = 0), f_mesh and the continuation parameter, initialize, step n/f_mesh
(one doStep, or one a period for n > 1 so that the returns after each period come from the
same run), read u[1..4], u[6], v[1..4], v[6], the window statistics and the window's extremes
of delta_1..4 (u_min, u_max: the grazing tests). Scaled for Newton: x = (delta / b_c, rate /
(b_c omega_n)).

Restarting the instance: the FMU state taken once in initialization mode is restored
(fmi2SetFMUstate), the start values are set and initialization is left again: bitwise the same
start as a new instance (tested). fmi2Reset (restart="reset") works too, but under pythonfmu
0.7 it builds a new Python slave each time and keeps every one alive (docs/fmi.md). The FMI 2.0
standard does not say whether a state restores the mode; for another FMU use "reset".

The monodromy matrix M = DP_n and p = dP_n/d(lam/scale) come from the FMU's variational
equations (docs/model.md §5.6: the switch parameter `variational`, the outputs transition[i,j]
and transition_f_mesh[i]) in the same run that evaluates P_n: exact to the integrator's
tolerance, also across contact boundaries (the saltation matrix of a crossing is the
identity). A continuation in another parameter than f_mesh takes p by one forward difference.
Differences through the FMU (OrbitSettings(monodromy="differences"): ShootingMap.jacobian,
fd_plan) are kept as the check of the variational equations: they need tight tolerances, a
step inside the contact set in contact and central differences of a step below the distance
to the nearest boundary across boundaries, and 11 to 21 runs per matrix.

Newton's method on P_n(x) - x (bordered, below) has the exact monodromy at every iterate and
converges quadratically (the test shows orders 1.7, 2.0 from 6e-3 on a separating orbit).

Continuation (AUTO's pseudo-arclength, on (x, lambda / scale)): a tangent predictor and the
corrector on the bordered system [P_n(x) - x; constraint]; on the stretches where the branch
is a graph over the parameter the constraint is lambda = the next grid value (so branch points
fall on the sweep grid: the sweeps' points compare one to one), elsewhere the arclength
hyperplane. The grid is landed on wherever a point is reported (_Tracer._reported): on the
period-1 branch everywhere, on longer periods where a sweep could settle on the orbit; deep
in an unstable stretch of those the steps are adaptive up to report_steps grid steps. A step
is taken again shorter when the corrector needs many iterations, moves the point far from the
predictor, the tangent turns by more than ~32 degrees, or a test function's zero between the
two points is not a bifurcation (the step jumped between two close parts of the branch, as
next to the fold that follows a grazing). Between two points a bifurcation shows as a sign
change of a test function (analysis/floquet.py) or of the tangent's parameter component (a
turning fold); it is located on the chord between the two points, each trial point corrected
onto the branch: a turning fold as the extreme of the parameter (Brent), the others by the
Illinois method on their test function, to locate_share of a grid step (0.01 Hz). At a period
doubling the branch of twice the period starts from the located orbit moved along the
multiplier's eigenvector (branch switching); it ends where it comes back to a period doubling
of the branch it left. Branch points (a real multiplier through +1 without the branch turning:
the A/C symmetry breaking) are reported as folds (test "det") and switched only on request
(switch_at=BRANCH_POINT_SWITCHES).
"""
from __future__ import annotations

import math
import time
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Optional, Sequence

import numpy as np
from scipy.optimize import minimize_scalar

from fmu_src import model_file
from harness import engine, fmi
from harness.analysis import floquet
from harness.protocol import B_C, DF, F_MAX, F_MIN, OMEGA_N_NAMES, PROTOCOL_SET, omega_n

N_X = 10
X_NAMES = ("u[1]", "u[2]", "u[3]", "u[4]", "u[6]", "v[1]", "v[2]", "v[3]", "v[4]", "v[6]")
START_NAMES = (tuple(f"start_mesh[{i}]" for i in range(1, 5)) + ("start_twist",)
               + tuple(f"start_mesh_rate[{i}]" for i in range(1, 5)) + ("start_twist_rate",))
B_NAMES = tuple(f"b[{i}]" for i in range(1, 5))
ORBIT_STATS = (tuple(f"rms_u[{i}]" for i in range(1, 8))
               + tuple(f"mean_u[{i}]" for i in range(1, 8))
               + tuple(f"{s}[{i}]" for s in ("Kd", "sep_frac", "back_frac", "impacts",
                                             "u_min", "u_max")
                       for i in range(1, 5)))
D_MIN_NAMES = tuple(f"u_min[{i}]" for i in range(1, 5))
D_MAX_NAMES = tuple(f"u_max[{i}]" for i in range(1, 5))
MAX_PERIOD = 8
# what the orbits drive themselves: never a --set value or a continuation parameter
DRIVEN = ("f_mesh", "stats_reset", "mesh_phase_source", "start_state", "start_phase",
          "variational") + START_NAMES
# the FMU's variational outputs (docs/model.md §5.6): rows and columns in X_NAMES' order
TRANSITION_NAMES = tuple(f"transition[{r},{c}]" for r in range(1, N_X + 1)
                         for c in range(1, N_X + 1))
TRANSITION_F_NAMES = tuple(f"transition_f_mesh[{r}]" for r in range(1, N_X + 1))
MONODROMIES = ("variational", "differences")
# the orbits' integrator tolerances (module docstring: the differences need them)
ORBIT_RTOL = 1e-10
ORBIT_ATOL = 1e-15            # m
COMBINATIONS = {"load": "input torque tau_in [N.m]; tau_load1 = tau_load2 = tau_in r_a/(2 r_b)"}
RESTARTS = ("state", "reset")
# where branches are switched by default; "branch_point" (a multiplier through +1 without
# the branch turning: the A/C symmetry breaking) is optional: on the baseline (200-3000 Hz,
# max_period 2) it made 19 branches in 185 s instead of 4 in ~50 s, some of them the branch
# they left again (the switch lands on the other half of the imperfect pitchfork)
SWITCHES = ("period_doubling",)
BRANCH_POINT_SWITCHES = ("period_doubling", "branch_point")
# At a located fold, period doubling or Neimark-Sacker point the critical multiplier is at
# +1, -1 or on the unit circle to the monodromy's accuracy (~1e-5 near grazing, better
# elsewhere); one farther off than this means the located sign change was a jump between
# two parts of the branch, not a bifurcation, and the step is taken again shorter
CRITICAL_TOL = 0.02
# a grazing test is at its zero where it is below this share of its values at the two ends
GRAZING_ZERO = 0.05
# a switched branch has come back to a bifurcation of the branch it left when it is this
# close to that bifurcation's orbit, in max(|x - x_bif|, |lam - lam_bif| / scale): 1 um of
# the deltas, 2 grid steps of the parameter (~ the orbits' distance along the eigenvector
# when the branch was started, switch_step; the continuation does not pass through the
# bifurcation, where the bordered system is singular), and for a doubled branch its two
# returns have come within twice that of each other (the cycle collapses onto the orbit of
# half its period)
JOIN_DISTANCE = 0.02


class OrbitError(fmi.FMUError):
    """An orbit computation that cannot go on; the message says where and why."""


@dataclass(frozen=True)
class OrbitSettings:
    """How orbits are computed (defaults: module docstring)."""

    rtol: float = ORBIT_RTOL
    atol: float = ORBIT_ATOL
    fd_step: float = 1e-4          # largest difference step across contact boundaries, in
                                   # x (and lambda / scale); ShootingMap.fd_plan (the check)
    newton_tol: float = 1e-9       # converged: |P_n(x) - x| and the constraint below this,
                                   # or below 100 atol / b_c if that is larger (the map's
                                   # noise is ~atol / b_c: 2e-13 at the orbit tolerances,
                                   # ~1e-7 at the FMU's default atol 1e-12 m)
    newton_max: int = 12           # iterations per correction
    accept_iterations: int = 6     # a continuation step needing more is taken shorter
    settle: int = 200              # mesh periods settled before the first Newton solve
    max_dx: float = 0.05           # largest change of x from one branch point to the next
    max_turn: float = 0.85         # cosine: tangents of neighbouring points at most ~32 deg
    switch_step: float = 0.02      # distance along the eigenvector at a period doubling
    locate_share: float = 1e-3     # bifurcations located to this share of the parameter's
                                   # largest step (0.01 Hz at the sweep's 10 Hz)
    report_steps: int = 5          # the longest step, in grid steps, off the reported
                                   # stretches (_Tracer._reported)
    report_radius: float = 1.1     # largest multiplier per mesh period of an unstable orbit a
                                   # sweep point may still settle on: 1.1^300 = 3e12 over a
                                   # point's 300 periods, which no rounding seed survives
    max_points: int = 3000         # per branch
    max_branches: int = 40         # in all, with the switched ones
    restart: str = "state"         # "state" (fmi2SetFMUstate) or "reset" (fmi2Reset)
    monodromy: str = "variational"  # the FMU's variational equations, or "differences"
                                   # through it (ShootingMap.jacobian: the check)

    def __post_init__(self):
        if self.restart not in RESTARTS:
            raise ValueError(f"restart {self.restart!r}: expected one of {', '.join(RESTARTS)}")
        if self.monodromy not in MONODROMIES:
            raise ValueError(f"monodromy {self.monodromy!r}: expected one of "
                             f"{', '.join(MONODROMIES)}")


@dataclass(frozen=True)
class Parameter:
    """The continuation parameter: the mesh frequency, or a model quantity at a fixed one.

    name: "f_mesh", a parameter or input written as in a model file (SI, an element such as
    kappa[1], a unit suffix such as b_mm; an indexed name sets every element) or "load"
    (COMBINATIONS). The branch runs from `start` to `stop`; steps are at most `max_step`
    (on the graph stretches exactly: the grid start + k max_step), and `scale` is the
    parameter's unit in the arclength norm (10 grid steps)."""

    name: str
    start: float
    stop: float
    max_step: float
    f_mesh: Optional[float] = None       # the fixed frequency when name is not f_mesh

    def __post_init__(self):
        if not (math.isfinite(self.start) and math.isfinite(self.stop)):
            raise ValueError(f"{self.name}: the range {self.start!r} .. {self.stop!r} must be "
                             "finite")
        if not (math.isfinite(self.max_step) and self.max_step > 0):
            raise ValueError(f"{self.name}: step {self.max_step!r} must be positive")
        if self.name == "f_mesh":
            if not 0 < self.start <= self.stop:
                raise ValueError(f"f_mesh from {self.start!r} to {self.stop!r} Hz: need "
                                 "0 < fmin <= fmax")
        elif not (self.f_mesh and self.f_mesh > 0):
            raise ValueError(f"{self.name}: a positive fixed f_mesh is needed")

    @property
    def scale(self) -> float:
        return 10.0 * self.max_step

    @property
    def direction(self) -> float:
        return 1.0 if self.stop >= self.start else -1.0

    def frequency(self, lam: float) -> float:
        return float(lam) if self.name == "f_mesh" else float(self.f_mesh)

    def inside(self, lam: float) -> bool:
        lo, hi = sorted((self.start, self.stop))
        pad = 1e-9 * max(1.0, abs(lo), abs(hi))
        return lo - pad <= lam <= hi + pad

    def values(self, lam: float, model: Mapping[str, Any]) -> dict:
        """FMU values (SI) that set this parameter to lam (nothing for f_mesh)."""
        if self.name == "f_mesh":
            return {}
        return parameter_values(self.name, lam, model)


def frequency_parameter(fmin: float = F_MIN, fmax: float = F_MAX, df: float = DF) -> Parameter:
    return Parameter("f_mesh", float(fmin), float(fmax), float(df))


def parameter_values(name: str, value: float, model: Mapping[str, Any]) -> dict:
    """{FMU name: SI value} setting `name` (as in a model file, or "load") to `value`; an
    indexed name sets every element. ValueError (naming it) for a name that is not a
    parameter or input, or one the orbits drive themselves."""
    if name == "load":
        share = value * float(model["r_a"]) / (2.0 * float(model["r_b"]))
        mapping = {"tau_in": value, "tau_load1": share, "tau_load2": share}
    else:
        n = model_file.array_length(name)
        mapping = {name: [value] * n if n else value}
    try:
        out = model_file.expand(mapping, source="--param")
    except model_file.ModelFileError as exc:
        raise ValueError(str(exc)) from None
    driven = sorted(set(out) & set(DRIVEN))
    if driven:
        raise ValueError(f"--param {name}: sets {driven[0]}, which the orbits drive "
                         "themselves (use f_mesh continuation, or --freq)")
    return out


# ---- results ------------------------------------------------------------------------------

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


@dataclass
class Branch:
    id: int
    period: int
    parameter: str
    points: list = field(default_factory=list)
    origin: Optional[dict] = None      # {"branch", "bifurcation", "kind", "step"} if switched
    end: str = ""                      # why the branch ends
    joined: Optional[int] = None       # the parent's bifurcation (index) it ended on


@dataclass
class OrbitsResult:
    parameter: Parameter
    settings: OrbitSettings
    branches: list = field(default_factory=list)
    bifurcations: list = field(default_factory=list)
    seconds: float = 0.0
    evaluations: int = 0
    counts: dict = field(default_factory=dict)       # evaluations by purpose
    values: dict = field(default_factory=dict)       # the FMU values the map runs with
    scale: Optional[np.ndarray] = None               # (10,) x = state / scale
    derived: Optional[dict] = None                   # mapped from another case's branches
                                                     # (experiments/homogeneity.py), not traced

    def branch_periods(self) -> dict[int, int]:
        return {b.id: b.period for b in self.branches}


# ---- the map ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Evaluation:
    y: np.ndarray                       # scaled state after the map's n periods
    stats: Mapping[str, float]
    m: Optional[np.ndarray] = None      # (10, 10) DP_n(x), asked for with monodromy=True
    p: Optional[np.ndarray] = None      # (10,) dP_n / d(lam / scale)
    returns: Optional[np.ndarray] = None  # (n, 10) scaled states after 1, 2, .. n periods


class ShootingMap:
    """P_n through one FMU instance that is in initialization mode when handed over
    (fmi.instance(..., initialize=False)); `values` are its start values (set again after
    each fmi2Reset with restart="reset")."""

    def __init__(self, inst: fmi.Instance, values: Mapping[str, Any], parameter: Parameter,
                 settings: OrbitSettings = OrbitSettings()):
        self.inst, self.values = inst, dict(values)
        self.parameter, self.settings = parameter, settings
        fixed = fmi.get_values(inst, list(OMEGA_N_NAMES) + ["r_a", "r_b"])
        self.model = fixed
        self.omega_n = omega_n(fixed)
        self.scale = np.array([B_C] * 5 + [B_C * self.omega_n] * 5)
        atol = float(fmi.get_value(inst, "atol"))
        self.newton_tol = max(settings.newton_tol, 100.0 * atol / B_C)
        self.evaluations = 0
        self.counts = {"newton": 0, "difference": 0, "sample": 0, "settle": 0}
        self.variational = settings.monodromy == "variational"
        if self.variational and "variational" not in inst.variables:
            raise OrbitError("this FMU has no variational equations (docs/model.md §5.6: an "
                             "FMU built before them): build it again with crossgear export, "
                             "or take the monodromy by differences (OrbitSettings(monodromy="
                             "'differences'))")
        self._backlash = None
        self._pre = fmi.get_state(inst) if settings.restart == "state" else None

    # -- one start --
    def _start(self, x: Optional[np.ndarray], lam: float, start_state: int = 2,
               purpose: str = "newton", variational: bool = False) -> float:
        inst = self.inst
        if self._pre is not None:
            fmi.set_state(inst, self._pre)
            inst.time = 0.0
        else:
            fmi.reset(inst, 0.0)
            fmi.set_values(inst, self.values)
        f = self.parameter.frequency(lam)
        values = {"f_mesh": f, **self.parameter.values(lam, self.model)}
        if start_state != 2:
            values["start_state"] = start_state
        if variational:                  # the restored start has it off
            values["variational"] = True
        if x is not None:
            values.update(zip(START_NAMES, (np.asarray(x, dtype=float) * self.scale).tolist()))
        fmi.set_values(inst, values)
        fmi.exit_initialization(inst)
        self.evaluations += 1
        self.counts[purpose] += 1
        return f

    def _read_x(self) -> np.ndarray:
        values = fmi.get_values(self.inst, list(X_NAMES))
        return np.array([values[n] for n in X_NAMES]) / self.scale

    def run(self, x, lam: float, period: int, stats: bool = False,
            purpose: str = "newton", monodromy: bool = False) -> Evaluation:
        """P_n(x) at lam, with stats=True the orbit's window statistics, with monodromy=True
        also M = DP_n(x) and p = dP_n / d(lam / scale): from the FMU's variational equations
        in the same run (settings.monodromy "variational"), else by differences."""
        variational = monodromy and self.variational
        f = self._start(x, lam, purpose=purpose, variational=variational)
        got, returns = self._window(f, period, ORBIT_STATS if stats else ())
        y = returns[-1]
        if not monodromy:
            return Evaluation(y, got, returns=returns)
        if variational:
            m, p = self._transition(x, lam, period, y)
        else:                        # the check: differences planned from the run's extremes
            extremes_of = got if stats else self.run(x, lam, period, stats=True,
                                                     purpose="sample").stats
            distance, crossing = floquet.boundary_distance(*extremes(
                Evaluation(y, extremes_of)), self.backlash)
            m, p = self.jacobian(x, lam, period, y, (distance / B_C, crossing))
        return Evaluation(y, got, m, p, returns)

    def _window(self, f: float, period: int, stats) -> tuple[dict, np.ndarray]:
        """The map's run from the start: (statistics from initialization, scaled states on
        the section after each mesh period). One doStep for period 1; a period-n map steps
        one period at a time, every evaluation alike, so that its returns (the true period,
        finish()) come from the same run."""
        if period == 1:
            window = engine.Window(1, stats=stats, sampling=engine.Poincare(0),
                                   reset_stats=False)
            got, _, _, _ = engine.run_window(self.inst, f, window)
            return got, self._read_x()[None, :]
        window = engine.Window(int(period), stats=stats,
                               sampling=engine.Poincare(int(period), X_NAMES),
                               reset_stats=False)
        got, samples, _, _ = engine.run_window(self.inst, f, window)
        return got, samples / self.scale

    def _transition(self, x, lam: float, period: int, y: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
        """(M, p) of the run just made with variational on, scaled like x: the FMU gives
        d state / d state(0) and d state / d f_mesh in SI (docs/model.md §5.6). p of another
        parameter than f_mesh is a forward difference of 1e-6 of its scale (one run)."""
        got = fmi.get_values(self.inst, list(TRANSITION_NAMES + TRANSITION_F_NAMES))
        values = np.array(list(got.values()))
        m = values[:N_X * N_X].reshape(N_X, N_X) * self.scale[None, :] / self.scale[:, None]
        if self.parameter.name == "f_mesh":
            p = values[N_X * N_X:] / self.scale * self.parameter.scale
        else:
            p = self._parameter_difference(x, lam, period, y, 1e-6)
        return m, p

    def _parameter_difference(self, x, lam: float, period: int, y: np.ndarray,
                              h: float) -> np.ndarray:
        """dP_n / d(lam / scale) by a forward difference of h (of the scale), backward at
        the top of the variable's range."""
        dlam = h * self.parameter.scale
        try:
            return (self._moved(x, lam + dlam, period) - y) / h
        except fmi.FMUError:
            return (y - self._moved(x, lam - dlam, period)) / h

    def settled(self, lam: float, periods: int) -> np.ndarray:
        """The scaled state after `periods` mesh periods from the paper's start (start_state
        0) at lam: a first guess for Newton, on the engine's walk."""
        f = self._start(None, lam, start_state=0, purpose="settle")
        stop = engine.Stop(f, {})
        for _ in engine.walk(self.inst, [stop], settle=int(periods)):
            pass
        end = engine.end_state(self.inst)
        u, v = end.u, end.v
        return np.concatenate([u[[0, 1, 2, 3, 5]], v[[0, 1, 2, 3, 5]]]) / self.scale

    # -- derivatives --
    def _moved(self, x, lam: float, period: int) -> np.ndarray:
        return self.run(x, lam, period, purpose="difference").y

    @property
    def backlash(self) -> np.ndarray:
        """b[1..4] [m] of the map's model."""
        if self._backlash is None:
            self._backlash = np.array(list(fmi.get_values(self.inst, list(B_NAMES)).values()))
        return self._backlash

    def fd_plan(self, geometry: tuple[float, bool]) -> tuple[float, bool]:
        """(step, central) of the differences (module docstring; the check of the
        variational equations). In one contact set the map is affine, so the only error is
        the map's noise over the step: forward differences, the step as large as stays
        inside the contact set, 0.1 of the distance d to the nearest boundary (at most 1e-2;
        a rate perturbation h moves a delta by at most ~2.2 h, omega_n over the lowest mode).
        Across boundaries the map is smooth only within about d: central differences of step
        0.003 d (at most fd_step, at least 3e-8)."""
        distance, crossing = geometry
        if not crossing:
            return max(min(1e-2, 0.1 * distance), 1e-9), False
        return min(self.settings.fd_step, max(0.003 * distance, 3e-8)), True

    def jacobian(self, x, lam: float, period: int, y0: np.ndarray,
                 geometry: tuple[float, bool]) -> tuple[np.ndarray, np.ndarray]:
        """(M, p): M = DP_n(x) by differences through the FMU planned by fd_plan from the
        orbit's `geometry` (distance of its extremes from the nearest contact boundary in x
        units, whether it crosses one), p = dP_n / d(lam/scale) by a forward difference of
        the same step."""
        h, central = self.fd_plan(geometry)
        x = np.asarray(x, dtype=float)
        m = np.empty((N_X, N_X))
        for j in range(N_X):
            e = x.copy()
            e[j] += h
            if central:
                w = x.copy()
                w[j] -= h
                m[:, j] = (self._moved(e, lam, period) - self._moved(w, lam, period)) / (2 * h)
            else:
                m[:, j] = (self._moved(e, lam, period) - y0) / h
        return m, self._parameter_difference(x, lam, period, y0, h)


def extremes(ev: Evaluation) -> tuple[np.ndarray, np.ndarray]:
    """(smallest, largest) delta_1..4 [m] over the run: the FMU's window extremes, located on
    its dense output (u_min, u_max; docs/model.md §5.5)."""
    return (np.array([ev.stats[n] for n in D_MIN_NAMES]),
            np.array([ev.stats[n] for n in D_MAX_NAMES]))


# ---- Newton on the bordered system --------------------------------------------------------

@dataclass(frozen=True)
class _Corrected:
    x: np.ndarray
    lam: float
    evaluation: Evaluation
    iterations: int
    residuals: tuple[float, ...]


def correct(smap: ShootingMap, z0: np.ndarray, period: int, row: np.ndarray,
            ref: np.ndarray, fixed: Optional[float] = None,
            iterations: Optional[int] = None) -> Optional[_Corrected]:
    """Newton's method on [P_n(x) - x; row . (z - ref)] = 0 from z0 = (x, lam/scale); with
    `fixed` the parameter is that value exactly (natural continuation: row is e_lambda).

    Every iterate's run gives P_n(x) with its (M, p) (ShootingMap.run with monodromy: the
    FMU's variational equations, or the differences of the check), so the method converges
    quadratically. `iterations` (default settings.newton_max) bounds the iterations, and two
    that grow the residual in a row end it (Newton's method has left its basin); None if it
    does not converge."""
    s = smap.settings
    limit = s.newton_max if iterations is None else iterations
    scale = smap.parameter.scale
    z = np.array(z0, dtype=float)
    residuals: list[float] = []
    for it in range(limit + 1):
        x, lam = z[:N_X], (z[N_X] * scale if fixed is None else float(fixed))
        try:
            ev = smap.run(x, lam, period, stats=True, monodromy=True)
        except fmi.FMUError:
            return None
        F = ev.y - x
        g = float(row @ (z - ref)) if fixed is None else 0.0
        r = max(float(np.abs(F).max()), abs(g))
        residuals.append(r)
        if not math.isfinite(r):
            return None
        if r <= smap.newton_tol:
            return _Corrected(x.copy(), lam, ev, it, tuple(residuals))
        if it == limit or (it >= 2 and r > residuals[-2] > residuals[-3]):
            return None                  # out of iterations, or left Newton's basin
        try:
            dz = np.linalg.solve(np.vstack([_bordered(ev.m, ev.p), row]),
                                 -np.concatenate([F, [g]]))
        except np.linalg.LinAlgError:
            return None
        big = float(np.abs(dz[:N_X]).max())
        if big > 4 * s.max_dx:           # a damped step: never far outside the predictor
            dz *= 4 * s.max_dx / big
        z = z + dz
    return None


def _bordered(m: np.ndarray, p: np.ndarray) -> np.ndarray:
    """[M - I, p] (10 x 11): the Jacobian of P_n(x) - x in (x, lam/scale)."""
    return np.hstack([m - np.eye(N_X), p[:, None]])


def tangent(m: np.ndarray, p: np.ndarray, previous: Optional[np.ndarray] = None,
            direction: float = 1.0) -> np.ndarray:
    """The unit tangent (x, lam/scale) of the branch: the null vector of [M - I, p], oriented
    along `previous` (or with the parameter increasing in `direction`)."""
    a = np.hstack([m - np.eye(N_X), p[:, None]])
    t = None
    if previous is not None:
        try:
            t = np.linalg.solve(np.vstack([a, previous]), np.eye(N_X + 1)[N_X])
        except np.linalg.LinAlgError:
            t = None
    if t is None or not np.isfinite(t).all():
        t = np.linalg.svd(a)[2][-1]
    t = t / np.linalg.norm(t)
    sign = (t @ previous) if previous is not None else t[N_X] * direction
    return -t if sign < 0 else t


def finish(smap: ShootingMap, c: _Corrected, period: int,
           previous: Optional[np.ndarray] = None, direction: float = 1.0,
           monodromy: bool = True) -> OrbitPoint:
    """The branch point of a corrected orbit: the sampled run's extremes and true period,
    its monodromy (differences planned from those extremes; accurate=False: the cheaper
    forward differences across contact boundaries), multipliers, tangent and statistics
    (monodromy=False: without the monodromy, multipliers and tangent, for a grazing test on
    its own)."""
    d_min, d_max = extremes(c.evaluation)
    backlash = smap.backlash
    distance, crossing = floquet.boundary_distance(d_min, d_max, backlash)
    if monodromy:
        m, p = c.evaluation.m, c.evaluation.p   # of the converged run
        mu = floquet.multipliers(m)
        t = tangent(m, p, previous, direction)
    else:
        m = p = t = None
        mu = np.zeros(0, dtype=complex)
    returns = c.evaluation.returns      # on the section after 1, 2, ... n periods
    distinct = math.inf
    true_period = period
    for q in range(1, period):
        if period % q == 0:
            gap = float(np.abs(returns[q - 1] - c.x).max())
            distinct = min(distinct, gap)
            if gap <= 1e-6 and true_period == period:
                true_period = q
    return OrbitPoint(lam=c.lam, f_mesh=smap.parameter.frequency(c.lam), period=period,
                      x=c.x, state=c.x * smap.scale, multipliers=mu,
                      stable=floquet.stable(mu) if monodromy else False,
                      stats=dict(c.evaluation.stats), d_min=d_min, d_max=d_max,
                      backlash=backlash, true_period=true_period, distinct=distinct, iterations=c.iterations, residual=c.residuals[-1],
                      residuals=c.residuals, monodromy=m, p_lam=p, tangent=t,
                      crossing=crossing, boundary=distance / B_C)


def periodic_orbit(smap: ShootingMap, lam: float, x0, period: int = 1,
                   direction: float = 1.0) -> OrbitPoint:
    """The period-n orbit at the parameter value lam by Newton from x0 (scaled), with its
    multipliers; OrbitError if Newton does not converge."""
    z0 = np.concatenate([np.asarray(x0, dtype=float), [lam / smap.parameter.scale]])
    row = np.eye(N_X + 1)[N_X]
    c = correct(smap, z0, period, row, z0.copy(), fixed=lam)
    if c is None:
        raise OrbitError(f"no period-{period} orbit found from the given start at "
                         f"{smap.parameter.name} = {lam:g}: Newton did not converge")
    return finish(smap, c, period, None, direction)


def _z(point: OrbitPoint, scale: float) -> np.ndarray:
    return np.concatenate([point.x, [point.lam / scale]])


# ---- continuation -------------------------------------------------------------------------

OnOrbitPoint = Callable[[Branch, OrbitPoint], None]


class _Tracer:
    """Continuation of branches in one ShootingMap; collects branches and bifurcations."""

    def __init__(self, smap: ShootingMap, result: OrbitsResult, max_period: int,
                 progress: Optional[OnOrbitPoint] = None):
        self.smap, self.result, self.max_period = smap, result, max_period
        self.progress = progress
        self.par = smap.parameter
        self.s = smap.settings
        self._vectors: dict[int, np.ndarray] = {}

    # -- one branch --
    def trace(self, branch: Branch, first: OrbitPoint) -> Branch:
        par, s = self.par, self.s
        branch.points.append(first)
        if self.progress:
            self.progress(branch, first)
        ds = math.inf                   # the first step: as long as the caps allow
        left_origin = branch.origin is None
        while len(branch.points) < s.max_points:
            a = branch.points[-1]
            b, found, ds = self._step(branch, a, ds)
            if b is None:
                branch.end = (f"the corrector failed at {par.name} = {a.lam:.6g} (step below "
                              "the smallest)")
                break
            self.result.bifurcations += [f for f in found if par.inside(f.lam)]
            if not par.inside(b.lam):
                branch.end = f"left the range at {par.name} = {b.lam:.6g}"
                break
            branch.points.append(b)
            if self.progress:
                self.progress(branch, b)
            if branch.origin is not None:
                near = self._near_parent(branch, b)
                reach = max(JOIN_DISTANCE, 4 * branch.origin["step"])
                if near.get(branch.origin["bifurcation"], math.inf) > 2 * reach:
                    left_origin = True
                collapsed = branch.origin["kind"] != "period_doubling" or b.distinct < 2 * reach
                ends = [k for k, d in near.items() if d < reach and collapsed
                        and (left_origin or k != branch.origin["bifurcation"])]
                if ends:
                    branch.joined = ends[0]
                    bif = self.result.bifurcations[ends[0]]
                    branch.end = (f"joined branch {bif.branch} at its "
                                  f"{bif.kind.replace('_', ' ')} at {par.name} = {bif.lam:.6g}")
                    break
            if _stuck(branch.points, par.max_step):
                branch.end = (f"stuck at {par.name} = {b.lam:.6g}: the tangent turned back and "
                              "forth in a hundredth of a grid step (a branch point)")
                break
        else:
            branch.end = f"{s.max_points} points"
        return branch

    def _near_parent(self, branch: Branch, b: OrbitPoint) -> dict[int, float]:
        """{index: distance} from b to each bifurcation of the parent branch that starts
        branches like this one (period doublings for a doubled branch, branch points for a
        branch of the same period), in max(|x - x_bif|, |lam - lam_bif| / scale); infinite
        unless x - x_bif points along the bifurcation's eigenvector (|cos| > 0.9): a branch
        that comes back to a bifurcation arrives along it (x_bif +- eps v), one that only
        passes by does not."""
        kind = branch.origin["kind"]
        out = {}
        for k, bif in enumerate(self.result.bifurcations):
            if bif.branch != branch.origin["branch"] or _switch_kind(bif) != kind:
                continue
            dx = b.x - bif.point.x
            distance = max(float(np.abs(dx).max()), abs(b.lam - bif.lam) / self.par.scale)
            v = self._eigenvector(k)
            norm = float(np.linalg.norm(dx))
            aligned = norm > 0 and abs(float(dx @ v)) > 0.9 * norm
            out[k] = distance if aligned or k == branch.origin["bifurcation"] else math.inf
        return out

    def _eigenvector(self, index: int) -> np.ndarray:
        """The unit eigenvector of the multiplier -1 (period doubling) or +1 (branch point)
        at bifurcation `index`."""
        if index not in self._vectors:
            bif = self.result.bifurcations[index]
            target = -1.0 if _switch_kind(bif) == "period_doubling" else 1.0
            w, v = np.linalg.eig(bif.point.monodromy)
            vec = np.real(v[:, int(np.argmin(np.abs(w - target)))])
            self._vectors[index] = vec / np.linalg.norm(vec)
        return self._vectors[index]

    def _reported(self, branch: Branch, a: OrbitPoint) -> bool:
        """Whether the branch's next point is reported on the grid: always on the period-1
        branch (its every bifurcation is listed), and on a branch of a longer period where a
        sweep could settle on its orbits: stable ones, and unstable ones whose largest
        multiplier per mesh period is below settings.report_radius (a sweep lingers a grid
        step or two on an orbit that has just lost stability; analysis/floquet.py
        jump_explanations). Deep in an unstable stretch of such a branch, where no sweep
        point can settle, the steps are adaptive, up to report_steps grid steps, and land on
        no grid value."""
        if branch.period == 1 or a.stable:
            return True
        radius = float(np.abs(a.multipliers).max()) ** (1.0 / branch.period)
        return radius < self.s.report_radius

    def _step(self, branch: Branch, a: OrbitPoint, ds: float,
              reported: Optional[bool] = None):
        """(next point, bifurcations between a and it, next arclength step): on a reported
        stretch (_reported) where the branch is a graph over the parameter, the next grid
        value if the step allows it; otherwise an arclength step of ds, halved until
        accepted. A long step off a reported stretch that lands on one is taken again as a
        reported step, so a stretch entered from deep in an unstable one starts on the grid."""
        par, s = self.par, self.s
        scale = par.scale
        za = _z(a, scale)
        t = a.tangent
        tx = float(np.abs(t[:N_X]).max())
        tl = float(t[N_X])
        if reported is None:
            reported = self._reported(branch, a)
        stride = par.max_step * (1 if reported else s.report_steps)
        ds_cap = min(stride / scale / max(abs(tl), 1e-12), s.max_dx / max(tx, 1e-12))
        ds_min = 1e-6 * par.max_step / scale
        ds = min(ds, ds_cap)
        if reported and abs(tl) >= 0.5:
            target = self._grid_after(a.lam, math.copysign(1.0, tl))
            along = (target - a.lam) / scale / tl
            if 0 < along <= min(1.5 * ds, 1.01 * ds_cap):
                zp = za + along * t
                zp[N_X] = target / scale
                got = self._accept(branch, a, zp, np.eye(N_X + 1)[N_X], zp.copy(),
                                   fixed=target)
                if got is not None:
                            return got[0], got[1], min(1.5 * along, ds_cap)
                ds = min(ds, 0.5 * along)
        while ds >= ds_min:
            zp = za + ds * t
            got = self._accept(branch, a, zp, t, zp)
            if got is not None:
                if not reported and abs(got[0].lam - a.lam) > 1.01 * par.max_step and \
                        self._reported(branch, got[0]):
                    return self._step(branch, a, ds, reported=True)
                return got[0], got[1], min(1.5 * ds, ds_cap)
            ds *= 0.5
        return None, [], ds

    def _accept(self, branch, a, zp, row, ref, fixed: Optional[float] = None):
        """(the corrected point, the bifurcations between a and it) from the predictor zp,
        or None when the step is to be shortened: the corrector failed or needed many
        iterations, moved the point by more than half the predictor's step (the predictor was
        poor: the branch curves within the step, and a long step can land on another part
        of it), the state changed by more than 2 max_dx, the tangent turned by more than
        max_turn, or a test function changed sign but its zero is not a bifurcation (the
        step jumped between two close parts of the branch, as next to a fold at grazing)."""
        s = self.s
        c = correct(self.smap, zp, branch.period, row, ref, fixed=fixed,
                    iterations=s.accept_iterations)
        if c is None or c.iterations > s.accept_iterations:
            return None
        zc = np.concatenate([c.x, [c.lam / self.par.scale]])
        za = _z(a, self.par.scale)
        if np.linalg.norm(zc - zp) > 0.5 * np.linalg.norm(zp - za) + 1e3 * self.smap.newton_tol:
            return None
        if float(np.abs(c.x - a.x).max()) > 2 * s.max_dx:
            return None
        try:
            b = finish(self.smap, c, branch.period, a.tangent)
        except fmi.FMUError:
            return None
        if float(b.tangent @ a.tangent) < s.max_turn:
            return None
        if branch.period > 1 and b.distinct < 1e-6 <= a.distinct:
            return None                 # fell back onto the lower-period orbit
        got = self._locate_between(branch, a, b)
        if got is None:
            return None
        found, b = got
        return b, found

    def _grid_after(self, lam: float, sign: float) -> float:
        par = self.par
        k = (lam - par.start) / par.max_step * par.direction
        nxt = math.floor(k + 1e-3) + 1 if sign * par.direction > 0 else math.ceil(k - 1e-3) - 1
        return par.start + nxt * par.max_step * par.direction

    # -- bifurcations between two points --
    def _locate_between(self, branch: Branch, a: OrbitPoint, b: OrbitPoint
                        ) -> Optional[tuple[list, OrbitPoint]]:
        """(the bifurcations between neighbouring points a and b, located; b), or None if a
        test function's zero is not a bifurcation (see _accept)."""
        found = []
        turned = a.tangent[N_X] * b.tangent[N_X] < 0
        if turned:
            found.append(("fold", "turn", None))
        changed = floquet.crossings(a.tests, b.tests)
        for kind in changed:
            if kind == "fold" and turned:
                continue
            found.append((kind, "det", None))
        for test, mesh in floquet.grazing_changes(a.grazing, b.grazing):
            found.append(("grazing", test, mesh))
        out = []
        for kind, test, mesh in found:
            twin = next((f for f in out if kind == "grazing" == f.kind and f.test == test
                         and self._at_zero(f.point, a, b, test, mesh)), None)
            if twin is not None:             # the mirror mesh (side A / side C) grazes there
                out.append(replace(twin, mesh=mesh + 1))
                continue
            bif = self._locate(branch, a, b, kind, test, mesh)
            if bif is False:
                return None
            if bif is not None:
                out.append(bif)
        return out, b

    def _at_zero(self, point, a, b, test, mesh) -> bool:
        value = float(point.grazing[test][mesh])
        return abs(value) <= GRAZING_ZERO * max(abs(float(a.grazing[test][mesh])),
                                                abs(float(b.grazing[test][mesh])))

    def _value(self, point: OrbitPoint, kind: str, test: str, mesh: Optional[int]) -> float:
        if kind == "grazing":
            return float(point.grazing[test][mesh])
        return float(point.tests[kind])

    def _locate(self, branch, a, b, kind, test, mesh):
        """The bifurcation of `kind` between a and b, on the chord between them (each trial
        point corrected onto the branch in the hyperplane through it normal to the chord):
        a turning fold as the extreme of the parameter (Brent's method, corrections only),
        the others as the zero of their test function (Illinois; grazing trials need only
        the sampled run, multiplier tests a monodromy each). False if what is found is not a
        bifurcation (its critical multiplier is not at +1, -1 or on the unit circle, a
        grazing test is not at zero, or the fold's parameter is not beyond both ends: the
        step jumped), None for a neutral saddle."""
        par, s = self.par, self.s
        scale = par.scale
        za, zb = _z(a, scale), _z(b, scale)
        chord = zb - za
        length = float(np.linalg.norm(chord))
        unit = chord / length
        tol = s.locate_share * par.max_step
        corrected: dict = {}
        at = {0.0: a, 1.0: b}

        def correction(sigma: float) -> _Corrected:
            if sigma not in corrected:
                ref = za + sigma * chord
                c = correct(self.smap, ref, branch.period, unit, ref)
                if c is None:
                    raise OrbitError(f"no orbit on the chord at sigma = {sigma:g}")
                corrected[sigma] = c
            return corrected[sigma]

        def point_at(sigma: float, full: bool) -> OrbitPoint:
            if sigma in at and (at[sigma].monodromy is not None or not full):
                return at[sigma]
            at[sigma] = finish(self.smap, correction(sigma), branch.period, a.tangent,
                               monodromy=full)
            return at[sigma]

        try:
            if test == "turn":
                up = 1.0 if a.tangent[N_X] > 0 else -1.0
                found = minimize_scalar(lambda sg: -up * correction(sg).lam, bounds=(0.0, 1.0),
                                        method="bounded",
                                        options={"xatol": min(1e-3, 1e-4 / length)})
                sigma = float(found.x)
                point = point_at(sigma, True)
                if up * point.lam - max(up * a.lam, up * b.lam) < -tol:
                    return False
                bracket = (point.lam, point.lam)
            else:
                full = kind != "grazing"

                def value(sigma: float) -> float:
                    return self._value(point_at(sigma, full), kind, test, mesh)

                def done(lo: float, hi: float) -> bool:
                    return abs(at[lo].lam - at[hi].lam) < tol

                fa, fb = value(0.0), value(1.0)
                sigma, got = floquet.illinois(value, 0.0, 1.0, fa, fb, done)
                keys = sorted(at)
                lo = max(k for k in keys if k <= sigma)
                hi = min(k for k in keys if k >= sigma)
                bracket = tuple(sorted((at[lo].lam, at[hi].lam)))
                if kind == "grazing" and not self._at_zero(at[sigma], a, b, test, mesh):
                    return False
                point = point_at(sigma, True)
        except (OrbitError, fmi.FMUError, ValueError):
            return False
        mu = point.multipliers
        # at a grazing orbit the map is not smooth and its differences straddle the kink:
        # its multiplier is the branch's on the side the continuation came from
        crit = floquet.critical_multiplier(a.multipliers if kind == "grazing" else mu, kind)
        if kind == "fold" and abs(crit - 1.0) > CRITICAL_TOL:
            return False
        if kind == "period_doubling" and abs(crit + 1.0) > CRITICAL_TOL:
            if not abs(abs(crit) - 1.0) <= CRITICAL_TOL:
                return False
            kind = "neimark_sacker"         # a complex pair through the circle next to -1
        elif kind == "neimark_sacker":
            if not floquet.neimark_sacker_pair(mu):
                return None                  # a neutral saddle: no bifurcation
            if abs(abs(crit) - 1.0) > CRITICAL_TOL:
                return False
        return Bifurcation(kind, branch.id, point.lam, point.f_mesh, crit, point,
                           None if mesh is None else mesh + 1, test, bracket)

    # -- branch switching --
    def switch(self, parent: Branch, index: int) -> Optional[Branch]:
        """The branch that bifurcates at `index` (in result.bifurcations) of `parent`, traced
        away from it; None if no orbit of it is found next to the bifurcation.

        At a period doubling the branch of twice the period: near the bifurcation the doubled
        orbit is x_pd +- eps v + O(eps^2) (v the eigenvector of the multiplier -1) at
        lam - lam_pd = O(eps^2): Newton on P_2n from x_pd + eps v with the constraint
        v . (x - x_pd) = eps. At a branch point (a multiplier through +1 without the branch
        turning: the symmetry-breaking pitchfork of the A/C-symmetric train, imperfect by the
        protocol's 1e-9 rad) the branch of the same period along v, the eigenvector of +1, in
        the same way; its mirror image (-eps, meshes 1, 2 and 3, 4 exchanged) is not traced.
        The first eps of switch_step, halved, whose orbit lies within one max_step of the
        bifurcation starts the branch (a doubled branch can be steep: at the baseline's first
        one lam moves by ~3700 eps^2 grid steps of 100 Hz)."""
        s, par = self.s, self.par
        bif = self.result.bifurcations[index]
        kind = _switch_kind(bif)
        point = bif.point
        period = 2 * parent.period if kind == "period_doubling" else parent.period
        target = -1.0 if kind == "period_doubling" else 1.0
        w, v = np.linalg.eig(point.monodromy)
        k = int(np.argmin(np.abs(w - target)))
        vec = np.real(v[:, k])
        vec = vec / np.abs(vec).max()
        zpd = _z(point, par.scale)
        unit = np.concatenate([vec, [0.0]]) / np.linalg.norm(vec)
        best = None
        eps = s.switch_step
        while eps >= s.switch_step / 128:
            z0 = zpd + eps * np.linalg.norm(vec) * unit
            c = correct(self.smap, z0, period, unit, z0.copy())
            if c is not None:
                try:
                    first = finish(self.smap, c, period, None)
                except fmi.FMUError:
                    first = None
                if first is not None and first.true_period == period and (
                        kind == "period_doubling" or float(np.abs(first.x - point.x).max())
                        > 0.5 * eps):
                    off = abs(first.lam - point.lam)
                    if best is None or off < best[0]:
                        best = (off, eps, first)
                    if off <= par.max_step:
                        break
            eps *= 0.5
        if best is None:
            return None
        _, eps, first = best
        t = first.tangent
        if float(t @ (_z(first, par.scale) - zpd)) < 0:
            first = replace(first, tangent=-t)
        branch = Branch(len(self.result.branches), period, par.name,
                        origin={"branch": parent.id, "bifurcation": index, "kind": kind,
                                "step": eps})
        self.result.branches.append(branch)
        self.result.bifurcations[index] = replace(bif, child=branch.id)
        return self.trace(branch, first)


def _open_values(values: Optional[Mapping[str, Any]], settings: OrbitSettings) -> dict:
    given = dict(values or {})
    driven = sorted(set(given) & (set(DRIVEN) - {"mesh_phase_source", "start_state"}))
    if driven:
        raise ValueError(f"{driven[0]}: is driven by the orbit computation and cannot be set")
    if float(given.get("mesh_phase_source", 0)) != 0:
        raise ValueError("mesh_phase_source must be 0: the orbits prescribe the mesh phase")
    return {**PROTOCOL_SET, "rtol": settings.rtol, "atol": settings.atol, **given,
            "mesh_phase_source": 0, "start_state": 2, "start_phase": 0.0}


@contextmanager
def shooting_map(fmu: str | Path, values: Optional[Mapping[str, Any]] = None,
                 parameter: Optional[Parameter] = None,
                 settings: OrbitSettings = OrbitSettings()) -> Iterator[ShootingMap]:
    """A ShootingMap on a new instance of `fmu` (file or extracted folder) with the start
    values of map_values(values), freed at the end of the block:

        with shooting_map(fmu, protocol, frequency_parameter(500, 600)) as smap:
            orbit = periodic_orbit(smap, 550.0, smap.settled(550.0, 200))
    """
    parameter = parameter or frequency_parameter()
    start_values = _open_values(values, settings)
    with fmi.instance(fmu, start_values, initialize=False, instance_name="orbits") as inst:
        yield ShootingMap(inst, start_values, parameter, settings)


def map_values(values: Optional[Mapping[str, Any]] = None,
               settings: OrbitSettings = OrbitSettings()) -> dict:
    """The FMU start values of a shooting instance: the protocol's and `values`, the phase
    prescribed, start_state 2 and the orbit tolerances (unless `values` give rtol, atol)."""
    return _open_values(values, settings)


def orbits(fmu: str | Path, *, values: Optional[Mapping[str, Any]] = None,
           parameter: Optional[Parameter] = None, max_period: int = 1,
           settings: OrbitSettings = OrbitSettings(),
           switch_at: Sequence[str] = SWITCHES,
           progress: Optional[OnOrbitPoint] = None) -> OrbitsResult:
    """The period-1 branch over the parameter (default: f_mesh over the default sweep range)
    with its multipliers and bifurcations; then branch switching (switch_at): at each period
    doubling the branch of twice the period while that is at most max_period (1..8), at
    each branch point the asymmetric branch of the same period; and so on for those branches
    (at most settings.max_branches in all).

    values: FMU start values by name (SI) over the protocol's (harness.protocol_set());
    the orbit tolerances apply unless they give rtol and atol."""
    parameter = parameter or frequency_parameter()
    if not 1 <= int(max_period) <= MAX_PERIOD:
        raise ValueError(f"max_period = {max_period!r}: must be 1..{MAX_PERIOD}")
    start_values = _open_values(values, settings)
    if parameter.name != "f_mesh":
        parameter_values(parameter.name, parameter.start, {"r_a": 1.0, "r_b": 1.0})
    started = time.perf_counter()
    result = OrbitsResult(parameter, settings, values=start_values)
    with fmi.instance(fmu, start_values, initialize=False, instance_name="orbits") as inst:
        smap = ShootingMap(inst, start_values, parameter, settings)
        result.scale = smap.scale
        tracer = _Tracer(smap, result, int(max_period), progress)
        lam0 = parameter.start
        x0 = smap.settled(lam0, settings.settle)
        first = periodic_orbit(smap, lam0, x0, 1, direction=parameter.direction)
        base = Branch(0, 1, parameter.name)
        result.branches.append(base)
        tracer.trace(base, first)
        queue = [base]
        while queue and len(result.branches) < settings.max_branches:
            parent = queue.pop(0)
            for index in range(len(result.bifurcations)):
                bif = result.bifurcations[index]
                kind = _switch_kind(bif)
                if bif.branch != parent.id or kind is None or kind not in switch_at:
                    continue
                if kind == "period_doubling" and 2 * parent.period > max_period:
                    continue
                if any(b.joined == index or (b.origin and b.origin["bifurcation"] == index)
                       for b in result.branches):
                    continue                 # an end of a branch already traced
                if len(result.branches) >= settings.max_branches:
                    break
                child = tracer.switch(parent, index)
                if child is not None:
                    queue.append(child)
        result.evaluations = smap.evaluations
        result.counts = dict(smap.counts)
    result.seconds = time.perf_counter() - started
    return result


def _stuck(points: Sequence[OrbitPoint], max_step: float, turns: int = 4) -> bool:
    """The last points turned back and forth `turns` times within a hundredth of a step."""
    last = points[-(turns + 2):]
    if len(last) < turns + 2:
        return False
    signs = [p.tangent[N_X] > 0 for p in last]
    flips = sum(a != b for a, b in zip(signs, signs[1:]))
    lams = [p.lam for p in last]
    return flips >= turns and max(lams) - min(lams) < 0.01 * max_step


def _switch_kind(bif: Bifurcation) -> Optional[str]:
    """What branch starts at a bifurcation: "period_doubling" (twice the period),
    "branch_point" (a fold without turning, real multiplier +1: the same period), or None."""
    if bif.kind == "period_doubling":
        return "period_doubling"
    if bif.kind == "fold" and bif.test == "det":
        return "branch_point"
    return None
