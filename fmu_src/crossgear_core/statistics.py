"""docs/model.md §5 statistics, integrated over every accepted internal step.

The contact state is constant within a step (events end steps), so the time shares are exact
sums of step lengths. The moments of delta, the shaft powers and the damping loss are
polynomials in time on a step's dense output and are integrated in closed form; the work of
the time-varying stiffness (not a polynomial) uses 2-point Gauss-Legendre quadrature, whose
error (h^4) stays below the integrator's own. Moments are taken about delta at the window
start, which keeps the standard deviation free of cancellation when it is small against the
mean (the mean is ~ b plus the static deflection).

F_max: the force and its rate are known at both ends of every step (by-products of the
Runge-Kutta stages); a cubic Hermite fit finds an interior peak, and only a peak that could
beat the running maximum is measured on the dense output (parabolic refinement), so the
maximum is located to far below the tolerance at a cost of a few force evaluations per
vibration cycle.

With a static transmission error the meshes' statistics are of d_i = delta_i - e_i
(docs/model.md §2.9). e_i is no polynomial in time; its quartic interpolant at the step's
quarter points (events.error_samples) is, and is as accurate as the dense output itself
(the error of interpolating cos(j*phi) over a step of phase span dphi is ~ (j*dphi)^5/4^4/5!,
below 1e-9 of the amplitude for the steps the tolerance gives), so the closed forms hold
for delta less the interpolant.
"""
import math

import numpy as np
from numba import njit

from ._jit import JIT

from .layout import (A1, B2, C1, C_B, C_CM, C_CU, C_INV_RA, C_INV_RB, C_INV_RC, C_N_STE,
                     C_SOURCE, C_ZB, N_DOF, N_MESH, N_REL, N_Y, S_ST_BACK, S_ST_D1, S_ST_D2,
                     S_ST_DAMP, S_ST_DMAX, S_ST_DMIN, S_ST_ERROR_WORK, S_ST_FMAX, S_ST_MODE,
                     S_ST_PARAM, S_ST_REF, S_ST_SEP, S_ST_TAU, S_ST_TIME, S_ST_W_IN, S_ST_W_OUT1,
                     S_ST_W_OUT2, U_TAU_IN, U_TAU_L1, U_TAU_L2)
from .physics import (PINION_HALF, W_D, W_DD, W_ES, W_ESS, W_F, W_K, W_KS, backlash,
                      forces_at_state, mesh_forces, phase_rates, relative)
from .rk import N_DENSE, dense_eval

GAUSS2_THETA = np.array([0.5 - 0.5 / math.sqrt(3.0), 0.5 + 0.5 / math.sqrt(3.0)])
PEAK_PROBE = 0.02                 # half-spacing (in steps) of the parabolic peak refinement
N_COEF = N_DENSE + 1              # dense output: degree-4 polynomial in theta
# integrals over [0, 1] of theta^m and theta^(m+n): multiplied by, never divided by (the
# divisions were a third of a step's cost)
MEAN_OF_POWER = np.array([1.0 / (m + 1) for m in range(N_COEF)])
MEAN_OF_PRODUCT = np.array([[1.0 / (m + n + 1) for n in range(N_COEF)] for m in range(N_COEF)])
# monomial coefficients of the quartic through values at theta = 0, 1/4, 1/2, 3/4, 1: the
# inverse of that Vandermonde matrix, exact rationals (each entry the double nearest)
QUARTER_POINT_INTERPOLANT = np.array([
    [1.0, 0.0, 0.0, 0.0, 0.0],
    [-25 / 3, 16.0, -12.0, 16 / 3, -1.0],
    [70 / 3, -208 / 3, 76.0, -112 / 3, 22 / 3],
    [-80 / 3, 96.0, -128.0, 224 / 3, -16.0],
    [32 / 3, -128 / 3, 64.0, -128 / 3, 32 / 3]])


@njit(**JIT)
def error_polynomial(E, h, P, V):
    """The quartic interpolant of e_i over the step (error_samples' E, 5 x 4) as
    coefficients in theta (P, N_COEF x N_REL: the meshes' columns) and that of its rate
    de_i/dt, the interpolant's derivative over h (V, likewise, degree 3). The twists'
    columns are left as they are (zero): they see no error."""
    for i in range(N_MESH):
        for m in range(N_COEF):
            total = 0.0
            for k in range(N_COEF):
                total += QUARTER_POINT_INTERPOLANT[m, k] * E[k, i]
            P[m, i] = total
        for m in range(N_COEF - 1):
            V[m, i] = (m + 1) * P[m + 1, i] / h


@njit(**JIT)
def reset_statistics(S, C, U):
    """Open a new window at the present state."""
    for n in range(S_ST_TIME, S_ST_PARAM + 1):
        S[n] = 0.0
    S[S_ST_ERROR_WORK] = 0.0
    _, W = forces_at_state(S, C, U)
    for i in range(N_REL):
        S[S_ST_REF + i] = W[W_D, i]
    for i in range(N_MESH):
        S[S_ST_FMAX + i] = W[W_F, i]
        S[S_ST_DMIN + i] = W[W_D, i]
        S[S_ST_DMAX + i] = W[W_D, i]


@njit(inline="always", **JIT)
def force_rates(y, K, row, s, C, U, W, F_out, rate_out, R, dy):
    """Mesh forces and their time derivatives at y, from an rhs evaluation there.

    W holds that evaluation's by-products and K[row] = f(y); R (2 x 7) and dy (12) are
    scratch. dF/dt = dk/dt f + k df/dt + c d2(delta)/dt2.
    """
    for n in range(N_Y):                  # a copy, not the view K[row] (see _jit)
        dy[n] = K[row, n]
    relative(dy, C, R)                    # rates and accelerations of the deflections
    w1, w2 = phase_rates(y, C, U)
    if C[C_N_STE] > 0.0:
        _error_rates(C, R, W, dy, w1, w2)
    for i in range(N_MESH):
        phase_rate = w1 if i == 0 or i == 2 else w2
        f = backlash(W[W_D, i], s[i], C[C_B + i])
        df = R[0, i] if s[i] != 0 else 0.0
        F_out[i] = W[W_F, i]
        rate_out[i] = (W[W_KS, i] * phase_rate * f + W[W_K, i] * df
                       + C[C_CM + i] * R[1, i])


@njit(inline="always", **JIT)
def _error_rates(C, R, W, dy, w1, w2):
    """R's mesh rates and accelerations made those of d_i = delta_i - e_i: d(d)/dt is W_DD,
    d2e/dt2 = e'' phi'^2 + e' phi'' (phi'' from the pinion half's acceleration in rotation
    mode, 0 prescribed)."""
    rotation = C[C_SOURCE] != 0.0
    teeth_per_radius = C[C_ZB] * C[C_INV_RB]
    for i in range(N_MESH):
        phase_rate = w1 if i == 0 or i == 2 else w2
        phase_accel = teeth_per_radius * dy[N_DOF + PINION_HALF[i]] if rotation else 0.0
        R[0, i] = W[W_DD, i]
        R[1, i] -= W[W_ESS, i] * phase_rate * phase_rate + W[W_ES, i] * phase_accel


@njit(inline="always", **JIT)
def _polynomial_integrals(S, C, U, y0, Q, h, EP, EV, coef, vcoef, R, buf):
    """Closed-form integrals of the deflection moments and shaft powers over the step; coef
    and vcoef are left holding the polynomials of d and its rate (energy_bookkeeping()):
    delta's less the error's interpolant EP, EV (error_polynomial()), subtracted only when
    there is an error (C_N_STE > 0), so that a model without one pays nothing for it."""
    relative(y0, C, R)
    for i in range(N_REL):
        coef[0, i] = R[0, i] - S[S_ST_REF + i]
        vcoef[0, i] = R[1, i]
    for m in range(N_DENSE):
        for n in range(N_Y):              # a copy, not the view Q[m] (see _jit)
            buf[n] = Q[m, n]
        relative(buf, C, R)
        for i in range(N_REL):
            coef[m + 1, i] = h * R[0, i]
            vcoef[m + 1, i] = h * R[1, i]
    if C[C_N_STE] > 0.0:
        for m in range(N_COEF):           # the meshes' columns: the twists see no error
            for i in range(N_MESH):
                coef[m, i] -= EP[m, i]
                vcoef[m, i] -= EV[m, i]
    for i in range(N_REL):
        S[S_ST_D1 + i] += h * _mean_of_polynomial(coef, i)
        S[S_ST_D2 + i] += h * _mean_of_square(coef, i)
    S[S_ST_W_IN] += h * U[U_TAU_IN] * C[C_INV_RB] * _mean_of(y0, Q, h, N_DOF + B2)
    S[S_ST_W_OUT1] -= h * U[U_TAU_L1] * C[C_INV_RA] * _mean_of(y0, Q, h, N_DOF + A1)
    S[S_ST_W_OUT2] -= h * U[U_TAU_L2] * C[C_INV_RC] * _mean_of(y0, Q, h, N_DOF + C1)


@njit(inline="always", **JIT)
def _mean_of_polynomial(coef, i):
    """Mean over theta in [0, 1] of sum_m coef[m, i] theta^m."""
    total = 0.0
    for m in range(N_COEF):
        total += coef[m, i] * MEAN_OF_POWER[m]
    return total


@njit(inline="always", **JIT)
def _mean_of_square(coef, i):
    """Mean over theta in [0, 1] of (sum_m coef[m, i] theta^m)^2."""
    total = 0.0
    for m in range(N_COEF):
        total += coef[m, i] * coef[m, i] * MEAN_OF_PRODUCT[m, m]
        for n in range(m + 1, N_COEF):         # symmetric: the pairs m < n count twice
            total += 2.0 * coef[m, i] * coef[n, i] * MEAN_OF_PRODUCT[m, n]
    return total


@njit(inline="always", **JIT)
def _mean_of(y0, Q, h, n):
    """Mean over the step of component n of the dense output."""
    return y0[n] + h * (Q[0, n] * MEAN_OF_POWER[1] + Q[1, n] * MEAN_OF_POWER[2]
                        + Q[2, n] * MEAN_OF_POWER[3] + Q[3, n] * MEAN_OF_POWER[4])


@njit(**JIT)
def energy_bookkeeping(S, C, U, y0, Q, h, s, phase0, w_phase, vcoef, buf, W):
    """The damping loss and the work of the varying stiffness over the step, which only an
    energy balance needs (C_ENERGY_BOOKKEEPING, off in the FMU). After accumulate(), whose
    vcoef it reads. W is overwritten."""
    damp = 0.0
    for i in range(N_REL):
        damping = C[C_CM + i] if i < N_MESH else C[C_CU + i - N_MESH]
        damp += damping * _mean_of_square(vcoef, i)
    S[S_ST_DAMP] += h * damp
    _parametric_work(S, C, U, y0, Q, h, s, phase0, w_phase, buf, W)


@njit(inline="always", **JIT)
def _parametric_work(S, C, U, y0, Q, h, s, phase0, w_phase, buf, W):
    """Integrals of 1/2 sum_i dk_i/dt f_i^2 and of sum_i F_i de_i/dt (the transmission
    error's work) over the step (2-point Gauss-Legendre)."""
    total = 0.0
    error_work = 0.0
    for g in range(2):
        theta = GAUSS2_THETA[g]
        dense_eval(y0, Q, h, theta, buf)
        mesh_forces(buf, s, C, phase0 + w_phase * theta * h, w_phase, W)
        w1, w2 = phase_rates(buf, C, U)
        for i in range(N_MESH):
            f = backlash(W[W_D, i], s[i], C[C_B + i])
            phase_rate = w1 if i == 0 or i == 2 else w2
            total += 0.25 * W[W_KS, i] * phase_rate * f * f
            if C[C_N_STE] > 0.0:
                error_work += 0.5 * W[W_F, i] * W[W_ES, i] * phase_rate
    S[S_ST_PARAM] += h * total
    S[S_ST_ERROR_WORK] += h * error_work


@njit(inline="always", **JIT)
def accumulate(S, C, U, y0, Q, h, s, mode, F0, dF0, F1, dF1, EP, EV, coef, vcoef, buf, R,
               peak_theta):
    """Add the step [t, t+h] (state y0, dense Q, contact state s, power-flow mode, the
    error's interpolants EP, EV) to the window.

    F0, dF0 and F1, dF1: mesh forces and their rates at the two ends of the step.
    Straight-line code (see _jit): a mesh whose force may peak inside the step above the
    running maximum gets the peak's theta in peak_theta (else -1), and the caller measures
    it with refined_peak() before the step's start state is overwritten.
    """
    _polynomial_integrals(S, C, U, y0, Q, h, EP, EV, coef, vcoef, R, buf)
    for i in range(N_MESH):                 # coef: d_i - ref on the step, in theta
        ref = S[S_ST_REF + i]
        lo, hi = _step_extremes(coef[0, i], coef[1, i], coef[2, i], coef[3, i], coef[4, i])
        S[S_ST_DMIN + i] = min(S[S_ST_DMIN + i], ref + lo)
        S[S_ST_DMAX + i] = max(S[S_ST_DMAX + i], ref + hi)
    for i in range(N_MESH):
        theta = _hermite_peak(F0[i], h * dF0[i], F1[i], h * dF1[i])
        peak = _hermite_value(F0[i], h * dF0[i], F1[i], h * dF1[i], theta)
        peak_theta[i] = _peak_to_refine(theta, peak, S[S_ST_FMAX + i])
        S[S_ST_FMAX + i] = max(S[S_ST_FMAX + i], F1[i])
    S[S_ST_TIME] += h
    S[S_ST_TAU] += h * U[U_TAU_IN]
    for i in range(N_MESH):                 # products, not branches: s is -1, 0 or 1
        S[S_ST_SEP + i] += h * (s[i] == 0)
        S[S_ST_BACK + i] += h * (s[i] == -1)
    S[S_ST_MODE + mode] += h


@njit(inline="always", **JIT)
def _step_extremes(c0, c1, c2, c3, c4):
    """(smallest, largest) of p(theta) = c0 + c1 theta + ... + c4 theta^4 on [0, 1]: the ends,
    and an interior extremum where p' changes sign between them (a step spans a small part
    of a vibration cycle, so there is at most one), located from the chord of p' by two
    Newton steps on p' = 0."""
    p1 = c0 + c1 + c2 + c3 + c4
    g0 = c1
    g1 = c1 + 2.0 * c2 + 3.0 * c3 + 4.0 * c4
    lo = min(c0, p1)
    hi = max(c0, p1)
    if g0 * g1 < 0.0:
        t = g0 / (g0 - g1)
        for _ in range(2):
            g = c1 + t * (2.0 * c2 + t * (3.0 * c3 + t * 4.0 * c4))
            gg = 2.0 * c2 + t * (6.0 * c3 + t * 12.0 * c4)
            if gg != 0.0:
                t = min(max(t - g / gg, 0.0), 1.0)
        p = c0 + t * (c1 + t * (c2 + t * (c3 + t * c4)))
        lo = min(lo, p)
        hi = max(hi, p)
    return lo, hi


@njit(inline="always", **JIT)
def _peak_to_refine(theta, peak, running_max):
    """theta if the Hermite estimate of an interior peak could beat the running maximum
    (with a margin: the estimate is only a cubic fit), else -1."""
    if theta > 0.0 and peak > running_max - 1e-6 * abs(peak):
        return theta
    return -1.0


@njit(inline="always", **JIT)
def _hermite_value(f0, g0, f1, g1, t):
    """Cubic Hermite interpolant on [0, 1] (g = h * df/dt)."""
    t2 = t * t
    t3 = t2 * t
    return ((2 * t3 - 3 * t2 + 1) * f0 + (t3 - 2 * t2 + t) * g0 + (-2 * t3 + 3 * t2) * f1
            + (t3 - t2) * g1)


@njit(inline="always", **JIT)
def _hermite_peak(f0, g0, f1, g1):
    """theta of an interior maximum of the Hermite cubic, or -1 if it rises or falls
    throughout (then the maximum is at an end, which the caller checks)."""
    if not (g0 > 0.0 and g1 < 0.0):
        return -1.0
    # p'(t) = a t^2 + b t + c
    a = 6 * f0 + 3 * g0 - 6 * f1 + 3 * g1
    b = -6 * f0 - 4 * g0 + 6 * f1 - 2 * g1
    c = g0
    if abs(a) < 1e-300:
        return min(max(-c / b, 0.0), 1.0) if b != 0.0 else 0.5
    disc = max(b * b - 4 * a * c, 0.0)
    root = math.sqrt(disc)
    for t in ((-b - root) / (2 * a), (-b + root) / (2 * a)):
        if 0.0 <= t <= 1.0 and 2 * a * t + b <= 0.0:
            return t
    return 0.5


@njit(inline="always", **JIT)
def _force_at(C, y0, Q, h, s, phase0, w_phase, i, theta, buf, W):
    dense_eval(y0, Q, h, theta, buf)
    mesh_forces(buf, s, C, phase0 + w_phase * theta * h, w_phase, W)
    return W[W_F, i]


@njit(**JIT)
def refined_peak(C, y0, Q, h, s, phase0, w_phase, i, theta, buf, W):
    """Peak of F_i on the dense output near theta: a parabola through three probes, then
    its vertex measured too."""
    lo = max(theta - PEAK_PROBE, 0.0)
    hi = min(theta + PEAK_PROBE, 1.0)
    mid = 0.5 * (lo + hi)
    f_lo = _force_at(C, y0, Q, h, s, phase0, w_phase, i, lo, buf, W)
    f_mid = _force_at(C, y0, Q, h, s, phase0, w_phase, i, mid, buf, W)
    f_hi = _force_at(C, y0, Q, h, s, phase0, w_phase, i, hi, buf, W)
    best = max(f_lo, f_mid, f_hi)
    curvature = f_lo - 2.0 * f_mid + f_hi
    if curvature < 0.0:
        vertex = mid + 0.5 * (hi - lo) * 0.5 * (f_lo - f_hi) / curvature
        if 0.0 <= vertex <= 1.0:
            best = max(best, _force_at(C, y0, Q, h, s, phase0, w_phase, i, vertex, buf, W))
    return best
