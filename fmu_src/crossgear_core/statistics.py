"""SPEC §5 statistics, integrated over every accepted internal step.

Integrals use 3-point Gauss-Legendre quadrature on the step's dense output (exact for
polynomials of degree 5, so its error stays below the integrator's own). The contact state
is constant within a step (events end steps), so the time shares are exact sums of step
lengths. Moments of delta are accumulated about its value at the window start, which keeps
the standard deviation free of cancellation when it is small against the mean (the mean is
~ b plus the static deflection). F_max is refined by golden-section search on the dense
output whenever a step's samples beat the running maximum.
"""
import math

import numpy as np
from numba import njit

from .layout import (C_RA, C_RB, C_RC, S_ST_BACK, S_ST_D1, S_ST_D2, S_ST_DAMP, S_ST_FMAX,
                     S_ST_MODE, S_ST_PARAM, S_ST_REF, S_ST_SEP, S_ST_TAU, S_ST_TIME,
                     S_ST_W_IN, S_ST_W_OUT1, S_ST_W_OUT2, S_MODE, S_PHASE, S_Y, U_TAU_IN,
                     U_TAU_L1, U_TAU_L2)
from .physics import dissipation_and_parametric_power, mesh_forces, power_flow_mode
from .rk import dense_eval

GAUSS_THETA = np.array([0.5 - math.sqrt(15.0) / 10.0, 0.5, 0.5 + math.sqrt(15.0) / 10.0])
GAUSS_WEIGHT = np.array([5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0])
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
GOLDEN_ITER = 40                  # bracket shrinks to 1e-8 of a step


@njit(cache=True)
def reset_statistics(S, C):
    """Open a new window at the present state."""
    for n in range(S_ST_TIME, S_ST_PARAM + 1):
        S[n] = 0.0
    y = S[S_Y:S_Y + 12]
    s = np.empty(4, dtype=np.int64)
    for i in range(4):
        s[i] = int(S[S_MODE + i])
    d, dd, F, k = np.empty(7), np.empty(7), np.empty(4), np.empty(4)
    mesh_forces(y, s, C, S[S_PHASE], d, dd, F, k)
    for i in range(7):
        S[S_ST_REF + i] = d[i]
    for i in range(4):
        S[S_ST_FMAX + i] = F[i]


@njit(cache=True)
def accumulate(S, C, U, y0, y1, Q, h, s, phase0, w_phase, buf, d, dd, F, k):
    """Add the step [t, t+h] (state y0 -> y1, dense Q, contact state s) to the window."""
    tau_in, tau_1, tau_2 = U[U_TAU_IN], U[U_TAU_L1], U[U_TAU_L2]
    r_a, r_b, r_c = C[C_RA], C[C_RB], C[C_RC]
    for g in range(3):
        theta = GAUSS_THETA[g]
        wh = GAUSS_WEIGHT[g] * h
        dense_eval(y0, Q, h, theta, buf)
        phase = phase0 + w_phase * theta * h
        mesh_forces(buf, s, C, phase, d, dd, F, k)
        for i in range(7):
            x = d[i] - S[S_ST_REF + i]
            S[S_ST_D1 + i] += wh * x
            S[S_ST_D2 + i] += wh * x * x
        S[S_ST_W_IN] += wh * tau_in * buf[9] / r_b
        S[S_ST_W_OUT1] -= wh * tau_1 * buf[6] / r_a
        S[S_ST_W_OUT2] -= wh * tau_2 * buf[10] / r_c
        damp, param = dissipation_and_parametric_power(buf, s, C, U, phase, d, dd, k)
        S[S_ST_DAMP] += wh * damp
        S[S_ST_PARAM] += wh * param
        for i in range(4):
            if F[i] > S[S_ST_FMAX + i]:
                S[S_ST_FMAX + i] = _refined_peak(C, y0, Q, h, s, phase0, w_phase, i, theta,
                                                 buf, d, dd, F, k)
    mesh_forces(y1, s, C, phase0 + w_phase * h, d, dd, F, k)
    for i in range(4):
        if F[i] > S[S_ST_FMAX + i]:
            S[S_ST_FMAX + i] = F[i]
    S[S_ST_TIME] += h
    S[S_ST_TAU] += h * tau_in
    for i in range(4):
        if s[i] == 0:
            S[S_ST_SEP + i] += h
        elif s[i] == -1:
            S[S_ST_BACK + i] += h
    S[S_ST_MODE + power_flow_mode(s)] += h


@njit(cache=True)
def _force_at(C, y0, Q, h, s, phase0, w_phase, i, theta, buf, d, dd, F, k):
    dense_eval(y0, Q, h, theta, buf)
    mesh_forces(buf, s, C, phase0 + w_phase * theta * h, d, dd, F, k)
    return F[i]


@njit(cache=True)
def _refined_peak(C, y0, Q, h, s, phase0, w_phase, i, theta, buf, d, dd, F, k):
    """Largest F_i on the step near the sample theta: golden section over its neighbours."""
    lo = 0.0
    hi = 1.0
    for g in range(3):
        if GAUSS_THETA[g] < theta:
            lo = GAUSS_THETA[g]
        elif GAUSS_THETA[g] > theta and hi == 1.0:
            hi = GAUSS_THETA[g]
    best = _force_at(C, y0, Q, h, s, phase0, w_phase, i, theta, buf, d, dd, F, k)
    a, b = lo, hi
    x1 = b - GOLDEN * (b - a)
    x2 = a + GOLDEN * (b - a)
    f1 = _force_at(C, y0, Q, h, s, phase0, w_phase, i, x1, buf, d, dd, F, k)
    f2 = _force_at(C, y0, Q, h, s, phase0, w_phase, i, x2, buf, d, dd, F, k)
    for _ in range(GOLDEN_ITER):
        if f1 < f2:
            a, x1, f1 = x1, x2, f2
            x2 = a + GOLDEN * (b - a)
            f2 = _force_at(C, y0, Q, h, s, phase0, w_phase, i, x2, buf, d, dd, F, k)
        else:
            b, x2, f2 = x2, x1, f1
            x1 = b - GOLDEN * (b - a)
            f1 = _force_at(C, y0, Q, h, s, phase0, w_phase, i, x1, buf, d, dd, F, k)
    return max(best, f1, f2)
