"""One DOP853 step of a contact set and the contact events on its dense output, and the loop
over contact sets between events: the stepping that simulate.py's and rotation.py's runs
share (scipy _ivp's shape: step, dense output, events).

    y, contact, h = across_events(y, contact, tau, tau_end, h, segment=..., advance=...,
                                  switch=..., where=..., rtol=..., atol=...)

A watched function g = d*(d_i -+ b_i) (d_i = delta_i - e_i, docs/model.md §2.9) that goes from
<= 0 to > 0 over a step, or whose extremum inside the step does (a grazing touch), is solved
for its root with brentq; roots within MERGE_SHARE of the step of the earliest act together.
A segment gives boundary(tau, y) (every watched function and its tau-derivative),
watched_value(k, tau, y) and watched_rate(k, tau, y).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
from scipy.integrate import DOP853
from scipy.optimize import brentq

EVENT_XTOL = 1e-14          # brentq tolerance on tau (normalised); roots land within ~1e-14
MERGE_SHARE = 1e-9          # roots within this share of the step of the earliest act together
STALL_EVENTS = 64           # this many events in a row without time advancing -> failure


class IntegrationError(RuntimeError):
    """The reference integration failed; the message says at what time and why."""


@dataclass
class Taken:
    """One accepted step, cut at its first contact event (if any)."""
    t_old: float
    t_new: float
    t_stop: float               # the first event's root, or t_new
    y_stop: np.ndarray          # the state there (every component)
    hits: list                  # (root, watched index) of the events acting at t_stop
    dense: "LazyDense"


def across_events(y, contact, tau: float, tau_end: float, h: Optional[float], *,
                  segment: Callable, advance: Callable, switch: Callable,
                  where: Callable[[float], str], rtol: float, atol: float):
    """Integrate from tau to tau_end: DOP853 on the segment of each contact set, started again
    at every contact event with the step size reached (first_step h). `advance(solver, seg)`
    steps until an event or the end, (tau, y, step size, hits); `switch(seg, contact, hits,
    tau, y)` is the next contact set. Returns (y, contact, step size)."""
    stalled = 0
    while tau < tau_end:
        seg = segment(contact)
        first = None if h is None else min(h, tau_end - tau)
        solver = DOP853(seg.rhs, tau, y, tau_end, first_step=first, rtol=rtol, atol=atol)
        solver.fun = seg.rhs    # skip scipy's per-call wrapper: rhs returns a fresh array
        tau_new, y, h, hits = advance(solver, seg)
        stalled = stalled + 1 if (hits and tau_new == tau) else 0
        if stalled > STALL_EVENTS:
            raise IntegrationError(f"contact events do not advance time at {where(tau)}: "
                                   f"chattering contact set {contact}")
        tau = tau_new
        if hits:
            contact = switch(seg, contact, hits, tau, y)
    return y, contact, h


def step_to_event(solver, seg, where: Callable[[float], str],
                  watched: Optional[int] = None) -> Taken:
    """solver.step() and the events of `seg` in it. `watched`: how many leading state
    components the watched functions read (all when None)."""
    y_old = solver.y.copy()
    message = solver.step()
    if solver.status == "failed":
        raise IntegrationError(f"reference integration failed at {where(solver.t)}: "
                               f"{message}")
    dense = LazyDense(solver)
    t_old, t_new = solver.t_old, solver.t
    if watched is None:
        hits = crossings(seg, dense, t_old, y_old, t_new, solver.y)
    else:
        hits = crossings(seg, lambda t: dense(t)[:watched], t_old, y_old[:watched], t_new,
                         solver.y[:watched])
    t_stop = min(hits)[0] if hits else t_new
    if hits:
        hits = [hit for hit in hits if hit[0] <= t_stop + MERGE_SHARE * (t_new - t_old)]
    y_stop = solver.y if t_stop == t_new else dense(t_stop)
    return Taken(t_old, t_new, t_stop, y_stop, hits, dense)


class LazyDense:
    """The step's dense output, computed on first use (DOP853 needs 3 extra stages for it)."""

    def __init__(self, solver):
        self.solver, self.sol = solver, None

    def __call__(self, tau):
        if self.sol is None:
            self.sol = self.solver.dense_output()
        return self.sol(tau)


def crossings(seg, dense, t_old, y_old, t_new, y_new) -> list[tuple[float, int]]:
    """(root, watched index) of every watched function crossing from <= 0 to > 0 in the step."""
    g_old, dg_old = seg.boundary(t_old, y_old)
    g_new, dg_new = seg.boundary(t_new, y_new)
    hits = []
    for k in range(len(g_old)):
        bracket = _bracket(seg, dense, k, t_old, t_new, g_old[k], g_new[k], dg_old[k], dg_new[k])
        if bracket is not None:
            hits.append((_root(seg, dense, k, *bracket), k))
    return hits


def _bracket(seg, dense, k, t_old, t_new, a, b, da, db):
    """Interval on which watched function k first goes from <= 0 to > 0, or None.

    a, b: the function at the step ends, da, db: its tau-derivatives there.
    """
    if a >= 0.0:
        # on the boundary at the step start (just crossed into this set, or touching at rest)
        if da > 0.0:
            return t_old, t_old                 # leaving at once
        if b <= 0.0:
            return None
        if da < 0.0 < db:                       # went back inside, then out within the step
            t_ext = _extremum(seg, dense, k, t_old, t_new)
            return (t_ext, t_new) if _g(seg, dense, k, t_ext) <= 0.0 else (t_old, t_old)
        return _scan(seg, dense, k, t_old, t_new)
    if b > 0.0:
        return t_old, t_new
    if da > 0.0 > db:
        # a maximum inside: skip when the tangents at both ends already stay below zero
        h = t_new - t_old
        s = (b - a - db * h) / (da - db)
        if a + da * s <= 0.0:
            return None
        t_ext = _extremum(seg, dense, k, t_old, t_new)
        return (t_old, t_ext) if _g(seg, dense, k, t_ext) > 0.0 else None
    return None


SCAN_POINTS = 33


def _scan(seg, dense, k, t_old, t_new):
    """First rise through zero on a grid over the step (shapes the cases above do not cover)."""
    taus = np.linspace(t_old, t_new, SCAN_POINTS)
    g = seg.watched_value(k, taus, dense(taus))
    rise = np.flatnonzero((g[:-1] <= 0.0) & (g[1:] > 0.0))
    return (taus[rise[0]], taus[rise[0] + 1]) if len(rise) else None


def _g(seg, dense, k, tau) -> float:
    return float(seg.watched_value(k, tau, dense(tau)))


def _extremum(seg, dense, k, t_old, t_new) -> float:
    return brentq(lambda t: float(seg.watched_rate(k, t, dense(t))), t_old, t_new,
                  xtol=EVENT_XTOL, rtol=4 * np.finfo(float).eps)


def _root(seg, dense, k, lo, hi) -> float:
    if hi == lo or _g(seg, dense, k, lo) >= 0.0:
        return lo
    return brentq(lambda t: _g(seg, dense, k, t), lo, hi, xtol=EVENT_XTOL,
                  rtol=4 * np.finfo(float).eps)

