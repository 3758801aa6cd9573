"""orbits(), shooting_map() and map_values(): the entry points a study or script calls.

Part of harness.experiments.orbits; the method is docs/orbits.md ("The method").
"""
from __future__ import annotations

import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator, Mapping, Optional, Sequence

from harness import fmi
from harness.protocol import PROTOCOL_SET

from .settings import (DRIVEN, MAX_PERIOD, OrbitSettings, Parameter, SWITCHES, frequency_parameter,
                       parameter_values)
from .results import OrbitsResult
from .shooting import ShootingMap
from .newton import periodic_orbit
from .continuation import OnOrbitPoint, _Tracer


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
    with fmi.instance(fmu, start_values, initialize=False, instance_name="orbits") as inst:
        smap = ShootingMap(inst, start_values, parameter, settings)
        tracer = _Tracer(smap, int(max_period), progress)
        lam0 = parameter.start
        x0 = smap.settled(lam0, settings.settle)
        tracer.start(periodic_orbit(smap, lam0, x0, 1, direction=parameter.direction))
        tracer.switch_all(switch_at)
        evaluations, counts = smap.evaluations, dict(smap.counts)
    return OrbitsResult(parameter, settings, tuple(b.frozen() for b in tracer.branches),
                        tuple(tracer.bifurcations), seconds=time.perf_counter() - started,
                        evaluations=evaluations, counts=counts, values=start_values,
                        scale=smap.scale)
