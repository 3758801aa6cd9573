"""Floquet analysis of periodic orbits: multipliers, stability, bifurcation test functions.

Pure functions on arrays (experiments/orbits/ computes the orbits through the FMU):

    mu = multipliers(M)                 # M: the monodromy of the stroboscopic map (10 x 10)
    stable(mu)                          # every |mu| < 1
    tests(mu)                           # {"fold": det(M - I), "period_doubling": det(M + I),
                                        #  "neimark_sacker": det(M (.) M - I)}
    crossings(tests_a, tests_b)         # which test functions changed sign between two points
    lo, hi = hermite_extrema(t, y, dy)  # extremes of a sampled C^1 signal (the mesh gaps)
    grazing_tests(d_min, d_max, b)      # per mesh: drive-flank, back-flank, top tests
    illinois(fun, a, b, fa, fb, ...)    # bracketing root finder for locating a bifurcation

The orbit's state is the 10-dimensional vibration state of docs/model.md §4.1 (the rigid-body
rotation is excluded), so there are 10 multipliers and none of them is the trivial +1 of the
rotation. A period-n orbit is a fixed point of the map over n mesh periods, P_n; its
multipliers are the eigenvalues of M = DP_n.

Test functions (AUTO's, written on the multipliers so that each is real and continuous along a
branch, and changes sign exactly when its bifurcation is passed):

* fold:             prod (mu_i - 1)           a real multiplier through +1
* period doubling:  prod (mu_i + 1)           a real multiplier through -1
* Neimark-Sacker:   prod_{i<j} (mu_i mu_j - 1) the determinant of the bialternate product
                                              M (.) M - I: zero when a complex pair lies on
                                              the unit circle (mu mu* = 1), but also for a real
                                              pair mu_i mu_j = 1 (a "neutral saddle", no
                                              bifurcation), which neimark_sacker_pair() tells
                                              apart at the located point.

The fold also shows as the branch turning in the parameter (the parameter component of the
arclength tangent changes sign), which experiments/orbits/ checks beside prod(mu - 1).

Grazing: the vector field is continuous at a contact boundary |delta_i| = b_i (the elastic
force is zero there on both sides, the damping force is the same), so the saltation matrix of
a transversal crossing is the identity and the map is smooth as long as the sequence of
crossings does not change. It changes when an extreme of some delta_i on the orbit touches a
boundary: the grazing tests are the distances of the orbit's extremes from the boundaries,
per mesh i with half backlash b_i,

    drive = min delta_i - b_i   (< 0: the drive flank opens somewhere on the orbit)
    back  = min delta_i + b_i   (< 0: the back flank is reached)
    top   = max delta_i - b_i   (< 0: the drive flank is never in contact)

and a sign change of any of them between two points of a branch is a grazing bifurcation
(a new contact set). The map is not smooth there, which is where sweeps jump.
"""
from __future__ import annotations

import math
from typing import Callable, Mapping, Optional, Sequence

import numpy as np

KINDS = ("fold", "period_doubling", "neimark_sacker", "grazing")
TEST_KINDS = ("fold", "period_doubling", "neimark_sacker")
GRAZING_TESTS = ("drive", "back", "top")
# A multiplier counts as real when its imaginary part is below this (relative to its
# modulus): the finite-difference monodromy's eigenvalues carry ~1e-7 of noise, and a double
# real multiplier split by that noise becomes a complex pair of imaginary part ~3e-4
# (sqrt of the noise), which is still "real" for the classification of a crossing.
REAL_TOL = 1e-3


def multipliers(monodromy) -> np.ndarray:
    """The eigenvalues of the monodromy matrix, largest modulus first (ties: by argument)."""
    m = np.asarray(monodromy, dtype=float)
    if m.ndim != 2 or m.shape[0] != m.shape[1]:
        raise ValueError(f"monodromy must be a square matrix, got shape {m.shape}")
    if not np.isfinite(m).all():
        raise ValueError("monodromy has non-finite entries")
    mu = np.linalg.eigvals(m)
    order = np.lexsort((np.angle(mu), -np.abs(mu)))
    return mu[order]


def spectral_radius(mu: Sequence[complex]) -> float:
    return float(np.max(np.abs(mu))) if len(mu) else 0.0


def stable(mu: Sequence[complex]) -> bool:
    """Asymptotically stable: every multiplier strictly inside the unit circle."""
    return spectral_radius(mu) < 1.0


def unstable_count(mu: Sequence[complex]) -> int:
    """Number of multipliers outside the unit circle (the orbit's unstable dimension)."""
    return int(np.sum(np.abs(np.asarray(mu)) > 1.0))


def tests(mu: Sequence[complex]) -> dict[str, float]:
    """The three multiplier test functions (module docstring), real numbers."""
    mu = np.asarray(mu, dtype=complex)
    fold = np.prod(mu - 1.0)
    pd = np.prod(mu + 1.0)
    i, j = np.triu_indices(len(mu), k=1)
    ns = np.prod(mu[i] * mu[j] - 1.0)
    return {"fold": float(fold.real), "period_doubling": float(pd.real),
            "neimark_sacker": float(ns.real)}


def crossings(a: Mapping[str, float], b: Mapping[str, float]) -> list[str]:
    """The test functions whose sign differs between two points (a zero counts as a change
    only from a nonzero value)."""
    return [k for k in a if k in b and _changed(a[k], b[k])]


def _changed(x: float, y: float) -> bool:
    return (x > 0 > y) or (x < 0 < y) or (x != 0 and y == 0)


def critical_multiplier(mu: Sequence[complex], kind: str) -> complex:
    """The multiplier a bifurcation of `kind` is about: the one nearest +1 (fold), nearest -1
    (period doubling), the complex one (upper half plane) nearest the unit circle
    (Neimark-Sacker); for grazing, the largest in modulus (of the smooth side: at the grazing
    orbit itself the map has a kink)."""
    mu = np.asarray(mu, dtype=complex)
    if kind == "fold":
        return complex(mu[np.argmin(np.abs(mu - 1.0))])
    if kind == "period_doubling":
        return complex(mu[np.argmin(np.abs(mu + 1.0))])
    if kind == "neimark_sacker":
        upper = mu[mu.imag > REAL_TOL * np.abs(mu)]
        pool = upper if len(upper) else mu
        return complex(pool[np.argmin(np.abs(np.abs(pool) - 1.0))])
    if kind == "grazing":
        return complex(mu[np.argmax(np.abs(mu))])
    raise ValueError(f"kind {kind!r}: expected one of {', '.join(KINDS)}")


def neimark_sacker_pair(mu: Sequence[complex]) -> bool:
    """At a zero of the Neimark-Sacker test: True if the pair with mu_i mu_j nearest 1 is a
    complex-conjugate pair (a torus bifurcation), False if it is a real pair (a neutral
    saddle, no bifurcation)."""
    mu = np.asarray(mu, dtype=complex)
    i, j = np.triu_indices(len(mu), k=1)
    k = int(np.argmin(np.abs(mu[i] * mu[j] - 1.0)))
    a, b = mu[i[k]], mu[j[k]]
    return bool(abs(a.imag) > REAL_TOL * abs(a) and abs(a - np.conj(b)) <= 1e-6 + 1e-3 * abs(a))


# ---- grazing ------------------------------------------------------------------------------

def hermite_extrema(t, y, dy) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) over time of each column of a C^1 signal sampled with its derivative.

    t: (K,) increasing times; y, dy: (K, m) values and derivatives. Between samples the
    signal is the cubic Hermite interpolant of the two ends (exact for cubics; error
    O(h^4 y'''') otherwise), whose interior extremes are found from its derivative's roots.
    """
    t = np.asarray(t, dtype=float)
    y = np.atleast_2d(np.asarray(y, dtype=float).T).T
    dy = np.atleast_2d(np.asarray(dy, dtype=float).T).T
    if y.shape != dy.shape or y.shape[0] != len(t) or len(t) < 2:
        raise ValueError(f"hermite_extrema: t {t.shape}, y {y.shape}, dy {dy.shape}")
    h = np.diff(t)[:, None]
    y0, y1, d0, d1 = y[:-1], y[1:], dy[:-1] * h, dy[1:] * h
    # p(s) = a s^3 + b s^2 + c s + y0 on s in [0, 1]
    a = 2 * (y0 - y1) + d0 + d1
    b = 3 * (y1 - y0) - 2 * d0 - d1
    c = d0
    lo, hi = y.min(axis=0), y.max(axis=0)
    # p'(s) = 3a s^2 + 2b s + c = 0
    qa, qb, qc = 3 * a, 2 * b, c
    disc = qb * qb - 4 * qa * qc
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(np.where(disc >= 0, disc, np.nan))
        big = np.abs(qa) > 1e-14 * (np.abs(qb) + np.abs(qc) + 1e-300)
        s1 = np.where(big, (-qb + root) / (2 * qa), -qc / qb)
        s2 = np.where(big, (-qb - root) / (2 * qa), np.nan)
    for s in (s1, s2):
        inside = np.isfinite(s) & (s > 0) & (s < 1)
        p = ((a * s + b) * s + c) * s + y0
        p = np.where(inside, p, np.nan)
        lo = np.fmin(lo, np.nanmin(np.where(inside, p, np.inf), axis=0))
        hi = np.fmax(hi, np.nanmax(np.where(inside, p, -np.inf), axis=0))
    return lo, hi


def grazing_tests(d_min, d_max, b) -> dict[str, np.ndarray]:
    """Per mesh the three grazing tests of the module docstring [m]."""
    d_min, d_max, b = (np.asarray(v, dtype=float) for v in (d_min, d_max, b))
    return {"drive": d_min - b, "back": d_min + b, "top": d_max - b}


def min_gap(d_min, d_max, b) -> np.ndarray:
    """Per mesh the smallest |delta_i| - b_i on the orbit [m]: positive when the mesh stays
    in contact throughout (the smallest penetration), negative when it separates (at most
    -b_i, where delta_i passes zero)."""
    d_min, d_max, b = (np.asarray(v, dtype=float) for v in (d_min, d_max, b))
    smallest = np.where(d_min > 0, d_min, np.where(d_max < 0, -d_max, 0.0))
    return smallest - b


def boundary_distance(d_min, d_max, b) -> tuple[float, bool]:
    """(distance [m] of the orbit's extremes from the nearest contact boundary, whether the
    orbit crosses a boundary at all). An orbit that crosses none stays in one contact set,
    where the equations are linear: its map is affine within that distance. One that crosses
    some is smooth only while the crossings keep their order, i.e. within about this
    distance of the extremes from the boundaries (the grazing tests)."""
    d_min, d_max, b = (np.asarray(v, dtype=float) for v in (d_min, d_max, b))
    distance = float(np.min(np.abs(np.concatenate([d_min - b, d_max - b, d_min + b,
                                                   d_max + b]))))
    crossing = bool(np.any((d_min - b) * (d_max - b) < 0) or np.any((d_min + b) * (d_max + b)
                                                                   < 0))
    return distance, crossing


def grazing_changes(a: Mapping[str, Sequence[float]], b: Mapping[str, Sequence[float]]
                    ) -> list[tuple[str, int]]:
    """(test, mesh index from 0) of every grazing test whose sign differs between a and b."""
    out = []
    for name in GRAZING_TESTS:
        for i, (x, y) in enumerate(zip(a[name], b[name])):
            if _changed(float(x), float(y)):
                out.append((name, i))
    return out


# ---- locating a zero ------------------------------------------------------------------------

def illinois(fun: Callable[[float], float], a: float, b: float, fa: float, fb: float,
             done: Callable[[float, float], bool], max_iter: int = 40) -> tuple[float, float]:
    """A root of fun in [a, b] with fa, fb of opposite signs, by the Illinois variant of
    regula falsi (superlinear, and the bracket always shrinks on both sides); stops when
    done(lo, hi) says the bracket is small enough, or fun is exactly 0. Returns the last
    estimate and its value."""
    if not _changed(fa, fb) and fa != 0:
        raise ValueError(f"illinois: no sign change on [{a}, {b}] ({fa}, {fb})")
    if fa == 0:
        return a, fa
    if fb == 0:
        return b, fb
    side = 0
    x, fx = a, fa
    for _ in range(max_iter):
        x = (a * fb - b * fa) / (fb - fa)
        if not (min(a, b) < x < max(a, b)):
            x = 0.5 * (a + b)
        fx = fun(x)
        if fx == 0 or not math.isfinite(fx):
            return x, fx
        if (fx > 0) == (fb > 0):
            b, fb = x, fx
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = x, fx
            if side == 1:
                fb *= 0.5
            side = 1
        if done(a, b):
            break
    return x, fx


# ---- sweeps and branches --------------------------------------------------------------------

# A sweep point is on a branch point when every RMS of x agrees to this (x = delta / b_c):
# orbits and settled sweep points agree to ~1e-7 of x (the sweep's tolerances), coexisting
# orbits differ by 1e-4 and more
SAME_ORBIT = 1e-5
PERIODS_PER_POINT = 300          # the sweep protocol's settle + record mesh periods


def matching_point(row: Mapping, branches: Sequence[Mapping], period: int
                   ) -> tuple[int, Mapping] | None:
    """(branch id, point) of a period-`period` branch at the row's frequency whose x_rms
    (7 values) equal the row's x_rms1..7 to SAME_ORBIT; the closest such, or None.
    branches: orbits.json's branch records."""
    f = float(row["f_mesh"])
    x = np.array([float(row[f"x_rms{i}"]) for i in range(1, 8)])
    best = None
    for b in branches:
        if b["period"] != period:
            continue
        for p in b["points"]:
            if abs(float(p["f_mesh"]) - f) > 1e-6:
                continue
            d = float(np.abs(np.asarray(p["x_rms"]) - x).max())
            if d <= SAME_ORBIT and (best is None or d < best[0]):
                best = (d, b["id"], p)
    return None if best is None else (best[1], best[2])


def _radius(point: Mapping) -> float:
    return max(abs(complex(*m)) for m in point["multipliers"])


def jump_explanations(rows_by_direction: Mapping[str, Sequence[Mapping]],
                      bifurcations: Sequence[Mapping], branches: Sequence[Mapping],
                      jumps: Mapping[str, Sequence], tol: float = 10.0,
                      periods_per_point: int = PERIODS_PER_POINT) -> list[dict]:
    """For every jump of a sweep, the bifurcations that explain it.

    rows_by_direction: each direction's sweep rows in sweep order (harness.sweep); jumps:
    per direction the curves.Jump list of those rows; bifurcations, branches: orbits.json's
    records. The sweep was on a periodic branch before a jump when its last point before the
    jump settled with period p (column `period` 1..8): the jump is `explained` by any
    bifurcation of a period-p branch within `tol` [Hz] of the jump's interval. A jump out of
    a non-periodic stretch (period 0: chaotic, quasi-periodic or not settled) has `explained`
    None, and the last settled point before it is given.

    `delayed`: the sweep can stay on an orbit after it has lost stability, since it starts
    each point from the last and a small deviation needs time to grow: the last settled run
    of the sweep is matched point by point to the branch (matching_point); if its last
    points are on the unstable part after a bifurcation, that bifurcation is given with the
    growth the unstable multiplier makes over those points and the jump's (log10 of the
    product of radius^periods_per_point).
    """
    out = []
    for direction, found in jumps.items():
        rows = list(rows_by_direction[direction])
        index = {float(r["f_mesh"]): k for k, r in enumerate(rows)}
        for j in found:
            i_from, i_to = index[float(j.f_from)], index[float(j.f_to)]
            p = int(rows[i_from]["period"])
            lo, hi = sorted((float(j.f_from), float(j.f_to)))
            near = [k for k, bif in enumerate(bifurcations)
                    if p >= 1 and _period_of(branches, bif["branch"]) == p
                    and lo - tol <= float(bif["f_mesh"]) <= hi + tol]
            record = {"direction": direction, "f_from": float(j.f_from),
                      "f_to": float(j.f_to), "delta": float(j.delta), "from_period": p,
                      "to_period": int(rows[i_to]["period"]), "bifurcations": near,
                      "explained": bool(near) if p >= 1 else None}
            record.update(_delay(rows, i_from, i_to, bifurcations, branches,
                                 periods_per_point))
            out.append(record)
    return out


def _period_of(branches: Sequence[Mapping], branch_id: int) -> Optional[int]:
    return next((b["period"] for b in branches if b["id"] == branch_id), None)


def _delay(rows, i_from, i_to, bifurcations, branches, periods) -> dict:
    i_last = i_from
    while i_last >= 0 and int(rows[i_last]["period"]) < 1:
        i_last -= 1
    if i_last < 0:
        return {"last_periodic": None, "delayed": None}
    period = int(rows[i_last]["period"])
    last = {"f_mesh": float(rows[i_last]["f_mesh"]), "period": period}
    start = i_last
    while start > 0 and int(rows[start - 1]["period"]) == period:
        start -= 1
    matched = [matching_point(rows[k], branches, period) for k in range(start, i_last + 1)]
    if not matched or matched[-1] is None or matched[-1][1]["stable"]:
        return {"last_periodic": last, "delayed": None}
    k0 = len(matched) - 1
    while k0 > 0 and matched[k0 - 1] is not None and not matched[k0 - 1][1]["stable"]:
        k0 -= 1
    if k0 == 0 or matched[k0 - 1] is None:
        return {"last_periodic": last, "delayed": None}
    branch_id = matched[k0][0]
    f_a = float(rows[start + k0 - 1]["f_mesh"])
    f_b = float(rows[start + k0]["f_mesh"])
    lo, hi = sorted((f_a, f_b))
    lost = [k for k, bif in enumerate(bifurcations) if bif["branch"] == branch_id
            and bif["kind"] != "grazing" and lo <= float(bif["f_mesh"]) <= hi]
    growth = sum(periods * math.log10(_radius(m[1])) for m in matched[k0:])
    return {"last_periodic": last,
            "delayed": {"bifurcations": lost, "branch": branch_id, "unstable_from": f_b,
                        "log10_growth": growth}}
