"""The Poincaré section once per mesh period: is the motion periodic, and with which period?

    p = period(samples, tol)      # samples: K x n states at t0 + k / f_mesh; 0 = no period

A motion of period p (p mesh periods) returns to the same Poincaré point every p samples.
Numerically it returns to within the integrator's error, and a transient that has not yet
decayed (slow near a bifurcation) looks like no period at all: `period` reports 0 then, which
callers read as "not a settled periodic motion" (quasi-periodic, chaotic or still settling).
"""
from __future__ import annotations

import numpy as np

P_MAX = 8             # longest period looked for [mesh periods]
MIN_REPEATS = 2       # a period p must be seen to repeat on at least MIN_REPEATS * p samples

# Tolerance on x = delta / b_c for "the same Poincaré point". The FMU integrates at
# atol 1e-12 m (local error per step); on a stable orbit the errors of one period's ~50
# internal steps are damped, not accumulated, so consecutive returns differ by ~1e-10 m,
# 2e-6 of b_c = 5e-5 m. 1e-5 (5e-10 m) leaves a factor 5 above that and is still 1e-4 of the
# smallest dynamic amplitude of interest (the separating motion has amplitudes ~0.1 b_c).
X_TOL = 1e-5


def as_samples(samples) -> np.ndarray:
    """K x n float array from K samples of n coordinates (a 1-D input is one coordinate)."""
    s = np.asarray(samples, dtype=float)
    if s.ndim == 1:
        s = s[:, None]
    if s.ndim != 2:
        raise ValueError(f"Poincaré samples must be K x n, got shape {s.shape}")
    return s


def return_error(samples, p: int) -> float:
    """How far the motion is from period p: the largest range, over the window, of the samples
    that should coincide (s[r], s[r + p], s[r + 2p], ...), any coordinate. Comparing the whole
    window, not only neighbours s[k], s[k + p], catches a slow drift (a transient still
    decaying near a bifurcation) that no single return shows."""
    s = as_samples(samples)
    if p < 1 or len(s) <= p:
        return float("inf")
    return max(spread(s[r::p]) for r in range(p))


def period(samples, tol: float = X_TOL, p_max: int = P_MAX) -> int:
    """The smallest p <= p_max with return_error(samples, p) <= tol, or 0 if none.

    A period p is only accepted if the samples cover at least MIN_REPEATS * p returns plus the
    start (so period 4 needs 9 samples): fewer would let any short sequence look periodic.
    """
    s = as_samples(samples)
    if not (np.isfinite(tol) and tol >= 0):
        raise ValueError(f"tol = {tol!r}: must be a finite number >= 0")
    for p in range(1, int(p_max) + 1):
        if len(s) < MIN_REPEATS * p + 1:
            break
        if return_error(s, p) <= tol:
            return p
    return 0


def spread(samples) -> float:
    """Largest range (max - min) of any coordinate over the samples: 0 for period 1."""
    s = as_samples(samples)
    return float((s.max(axis=0) - s.min(axis=0)).max()) if len(s) else 0.0
