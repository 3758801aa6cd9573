"""Periodic orbits of a backlash or load case from the baseline's, by the model's homogeneity.

    s = scaling(baseline_values, case_values)     # Scaling(shift, factor) or None
    derived = derive(baseline_result, s, case_values)
    ok, why = holds(baseline_result, derived)     # no back-flank contact on either

docs/model.md §6.4: with y_i = delta_i - b_i, as long as no mesh reaches its back flank
(delta_i > -b_i), every mesh force is k(t) y + c y' (y > 0) or zero, and the equations of
motion in y contain neither b nor anything but the torques linearly. So a case whose half
backlash is the baseline's plus one shift for all four meshes (b' = b + shift) and whose
torques are the baseline's times one factor (tau' = factor tau) has the baseline's orbits
mapped by

    delta_i' = b' + factor (delta_i - b)    (meshes)     delta_j' = factor delta_j (twists)

and their rates times the factor: the same frequencies, multipliers, contact shares, impacts
and Kd (F_max and F_nom both scale), so the same bifurcations. A uniform shift keeps the
twists (delta_5 + delta_6 = (delta_1 - delta_2) / cos beta); different shifts per mesh would
not, and are not derived. A static transmission error (docs/model.md §2.9) keeps the shift
(the meshes' d = delta - e enter as d - b) but not the factor: e does not scale with the
torques, so with an error a load case is traced in full.

The map holds only while neither train touches a back flank: the back-flank boundary sits at
y = -2 b, which does not move with the factor, and moves with the shift. holds() checks it on
every point and bifurcation of both results; where it fails the case is traced in full
(experiments/orbit_studies.py). Numerically the two computations differ by the integrator's
tolerances (atol is absolute), far below the 0.01 Hz a bifurcation is located to.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any, Mapping, Optional

import numpy as np

from harness.experiments import orbits as ob
from harness.analysis import floquet
from harness.protocol import B_C

B_NAMES = tuple(f"b[{i}]" for i in range(1, 5))
TORQUE_NAMES = ("tau_in", "tau_load1", "tau_load2")
STE_NAMES = tuple(f"ste[{j}]" for j in range(1, 6))
N_MESH = 4


@dataclass(frozen=True)
class Scaling:
    """b' = b + shift on every mesh, torques' = factor * torques."""

    shift: float              # m
    factor: float             # > 0
    base_backlash: float      # m, the baseline's b (the same on every mesh)

    @property
    def backlash(self) -> float:
        return self.base_backlash + self.shift


def scaling(base: Mapping[str, Any], case: Mapping[str, Any]) -> Optional[Scaling]:
    """The Scaling taking the baseline's FMU values `base` to the case's `case`, or None if
    they differ in anything else (or the backlash is not one value on all meshes)."""
    names = set(base) | set(case)
    differ = {n for n in names if not _same(base.get(n), case.get(n))}
    if not differ <= set(B_NAMES) | set(TORQUE_NAMES):
        return None
    b0 = [float(base[n]) for n in B_NAMES] if all(n in base for n in B_NAMES) else None
    b1 = [float(case[n]) for n in B_NAMES] if all(n in case for n in B_NAMES) else None
    if differ & set(B_NAMES):
        if b0 is None or b1 is None or len(set(b0)) != 1 or len(set(b1)) != 1:
            return None
    elif b0 is None or len(set(b0)) != 1:
        return None
    factor = 1.0
    if differ & set(TORQUE_NAMES):
        if not all(n in base and n in case for n in TORQUE_NAMES):
            return None
        ratios = [float(case[n]) / float(base[n]) if float(base[n]) != 0.0 else math.nan
                  for n in TORQUE_NAMES]
        if not all(math.isfinite(r) and r > 0 for r in ratios) or \
                max(ratios) - min(ratios) > 1e-12 * max(ratios):
            return None
        factor = ratios[0]
        if any(float(base.get(n) or 0.0) != 0.0 for n in STE_NAMES):
            return None           # a transmission error does not scale with the torques
    shift = (b1[0] - b0[0]) if (b1 is not None and differ & set(B_NAMES)) else 0.0
    return Scaling(shift, factor, b0[0])


def _same(a, b) -> bool:
    if a is None or b is None:
        return a is b
    try:
        return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)
    except (TypeError, ValueError):
        return a == b


# ---- the map ------------------------------------------------------------------------------

def _deltas(d: np.ndarray, s: Scaling) -> np.ndarray:
    """Mesh deflections [m] mapped."""
    return s.backlash + s.factor * (np.asarray(d, dtype=float) - s.base_backlash)


def _x(x: np.ndarray, s: Scaling) -> np.ndarray:
    """The scaled vibration state (delta_1..4, delta_6 / b_c, rates / (b_c omega_n))."""
    out = s.factor * np.asarray(x, dtype=float)
    out[:N_MESH] += (s.backlash - s.factor * s.base_backlash) / B_C
    return out


def _stats(stats: Mapping[str, float], s: Scaling) -> dict:
    out = dict(stats)
    b0, b1, k = s.base_backlash, s.backlash, s.factor
    for i in range(1, 8):
        mean, rms = stats[f"mean_u[{i}]"], stats[f"rms_u[{i}]"]
        if i <= N_MESH:                      # delta' = b1 + k (delta - b0)
            out[f"mean_u[{i}]"] = b1 + k * (mean - b0)
            square = b1 * b1 + 2.0 * b1 * k * (mean - b0) + k * k * (
                rms * rms - 2.0 * b0 * mean + b0 * b0)
            out[f"rms_u[{i}]"] = math.sqrt(max(square, 0.0))
        else:
            out[f"mean_u[{i}]"] = k * mean
            out[f"rms_u[{i}]"] = k * rms
    for i in range(1, N_MESH + 1):
        for name in ("u_min", "u_max"):
            out[f"{name}[{i}]"] = float(_deltas(stats[f"{name}[{i}]"], s))
    return out


def _point(p: ob.OrbitPoint, s: Scaling, scale: np.ndarray) -> ob.OrbitPoint:
    x = _x(p.x, s)
    d_min, d_max = _deltas(p.d_min, s), _deltas(p.d_max, s)
    backlash = np.full(N_MESH, s.backlash)
    distance, crossing = floquet.boundary_distance(d_min, d_max, backlash)
    t = p.tangent
    if t is not None:
        t = np.concatenate([s.factor * t[:ob.N_X], t[ob.N_X:]])
        t = t / np.linalg.norm(t)
    return replace(
        p, x=x, state=x * scale, stats=_stats(p.stats, s), d_min=d_min, d_max=d_max,
        backlash=backlash, distinct=s.factor * p.distinct, residual=s.factor * p.residual,
        residuals=tuple(s.factor * r for r in p.residuals),
        p_lam=None if p.p_lam is None else s.factor * p.p_lam, tangent=t,
        crossing=crossing, boundary=distance / B_C)


def derive(base: ob.OrbitsResult, s: Scaling, values: Mapping[str, Any]) -> ob.OrbitsResult:
    """The case's OrbitsResult mapped from the baseline's (the module docstring); `values`
    are the case's FMU values (its map values are recorded as a trace would)."""
    started = time.perf_counter()
    scale = base.scale                       # omega_n does not depend on b or the torques
    branches = tuple(replace(b, points=tuple(_point(p, s, scale) for p in b.points),
                             origin=_origin(b.origin, s)) for b in base.branches)
    bifurcations = tuple(replace(f, point=_point(f.point, s, scale)) for f in base.bifurcations)
    return ob.OrbitsResult(base.parameter, base.settings, branches, bifurcations,
                           seconds=time.perf_counter() - started,
                           values=ob.map_values(values, base.settings), scale=scale,
                           derived=ob.Derivation(s.shift, s.factor))


def _origin(origin: Optional[ob.Origin], s: Scaling) -> Optional[ob.Origin]:
    """A switched branch's origin mapped: its start step is in x, which scales."""
    return None if origin is None else replace(origin, step=s.factor * origin.step)


def holds(base: ob.OrbitsResult, derived: ob.OrbitsResult) -> tuple[bool, str]:
    """(True, "") if no orbit of either result reaches a back flank (min delta_i > -b_i on
    every point and bifurcation), else (False, where)."""
    for label, result in (("baseline", base), ("derived", derived)):
        points = [(b.id, p) for b in result.branches for p in b.points]
        points += [(f.branch, f.point) for f in result.bifurcations]
        for branch_id, p in points:
            reach = p.d_min + p.backlash
            if np.any(reach <= 0.0) or any(p.stats.get(f"back_frac[{i}]", 0.0) > 0.0
                                           for i in range(1, N_MESH + 1)):
                mesh = int(np.argmin(reach)) + 1
                return False, (f"the {label} orbit at {p.f_mesh:.6g} Hz (branch {branch_id}) "
                               f"reaches the back flank of mesh {mesh}")
    return True, ""
