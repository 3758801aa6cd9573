"""What an orbit computation is asked: the vibration state's names, the parameters of a
continuation, OrbitSettings and their bounds.

Part of harness.experiments.orbits; the method is docs/orbits.md ("The method").
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Optional

from fmu_src import model_file
from harness import fmi
from harness.protocol import DF, F_MAX, F_MIN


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
