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
from .results import Branch, OrbitsResult
from .shooting import ShootingMap
from .newton import periodic_orbit
from .continuation import OnOrbitPoint, _Tracer, _switch_kind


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
