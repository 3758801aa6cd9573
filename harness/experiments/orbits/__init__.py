"""Periodic orbits through the FMU: shooting, Floquet multipliers, arclength continuation.

    result = orbits(fmu, values=protocol, parameter=frequency_parameter(200, 3000, 10),
                    max_period=2)
    for branch in result.branches:          # period-1 branch, then period-doubled ones
        for p in branch.points:             # OrbitPoint: f_mesh, stable, multipliers, Kd ...
    result.bifurcations                     # fold, period doubling, Neimark-Sacker, grazing

The result is frozen (tuples, read-only maps), made once every branch is traced.

The method (the stroboscopic map, restarting the instance, the monodromy, Newton, continuation,
location, branch switching) is docs/orbits.md, "The method". The parts: settings.py,
results.py, shooting.py, newton.py, continuation.py, api.py.
"""
from .settings import (BRANCH_POINT_SWITCHES, B_NAMES, COMBINATIONS, CRITICAL_TOL, DRIVEN,
                       D_MAX_NAMES, D_MIN_NAMES, GRAZING_ZERO, JOIN_DISTANCE, MAX_PERIOD,
                       MONODROMIES, N_X, ORBIT_ATOL, ORBIT_RTOL, ORBIT_STATS, OrbitError,
                       OrbitSettings, Parameter, RESTARTS, START_NAMES, SWITCHES,
                       TRANSITION_F_NAMES, TRANSITION_NAMES, X_NAMES, frequency_parameter,
                       parameter_values)
from .results import Bifurcation, Branch, Derivation, OrbitPoint, OrbitsResult, Origin
from .shooting import Evaluation, ShootingMap, extremes
from .newton import correct, finish, periodic_orbit, tangent
from .continuation import BranchTrace, OnOrbitPoint
from .api import map_values, orbits, shooting_map

__all__ = [
    "BRANCH_POINT_SWITCHES", "B_NAMES", "COMBINATIONS", "CRITICAL_TOL", "DRIVEN", "D_MAX_NAMES",
    "D_MIN_NAMES", "GRAZING_ZERO", "JOIN_DISTANCE", "MAX_PERIOD", "MONODROMIES", "N_X",
    "ORBIT_ATOL", "ORBIT_RTOL", "ORBIT_STATS", "OrbitError", "OrbitSettings", "Parameter",
    "RESTARTS", "START_NAMES", "SWITCHES", "TRANSITION_F_NAMES", "TRANSITION_NAMES", "X_NAMES",
    "frequency_parameter", "parameter_values", "Bifurcation", "Branch", "Derivation",
    "OrbitPoint", "OrbitsResult", "Origin", "Evaluation", "ShootingMap", "extremes", "correct",
    "finish", "periodic_orbit", "tangent", "BranchTrace", "OnOrbitPoint", "map_values", "orbits",
    "shooting_map"
]
