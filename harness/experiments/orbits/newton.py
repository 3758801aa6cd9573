"""Newton's method on the bordered system [P_n(x) - x; constraint], the arclength tangent, and one
periodic orbit (periodic_orbit).

Part of harness.experiments.orbits; the method is docs/orbits.md ("The method").
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from harness import fmi
from harness.analysis import floquet
from harness.protocol import B_C

from .settings import N_X, OrbitError
from .results import OrbitPoint
from .shooting import Evaluation, ShootingMap, extremes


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
                      backlash=backlash, true_period=true_period, distinct=distinct,
                      iterations=c.iterations, residual=c.residuals[-1],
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
