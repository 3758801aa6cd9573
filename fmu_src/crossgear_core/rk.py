"""Dormand-Prince 5(4) step with its 4th-order continuous extension, and the error norm.

Coefficients as in Dormand & Prince (1980) and Shampine's dense output (the tables scipy's
RK45 uses). A step fills a preallocated stage array K (7 x 12); the last stage is f at the
new point (FSAL) and is reused as the next step's first stage while the contact state and
inputs stay the same.
"""
import math

import numpy as np
from numba import njit

from ._jit import JIT

from .layout import B2, C_ATOL, C_ATOL_V, C_PITCH, C_RTOL, N_DOF, N_REL, N_Y
from .physics import relative, rhs

N_STAGES = 6                      # stages of a step; K has N_STAGES + 1 rows (FSAL)
N_DENSE = 4                       # rows of Q: dense output y + h*sum_m Q[m] theta^(m+1)
N_NORM = 2 * N_REL + 2            # terms of the error norm: delta, rate, u_b2 and v_b2
RK_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
RK_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1 / 5, 0.0, 0.0, 0.0, 0.0],
    [3 / 40, 9 / 40, 0.0, 0.0, 0.0],
    [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]])
RK_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
RK_E = np.array([-71 / 57600, 0.0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
RK_P = np.array([
    [1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 131558114200 / 32700410799, -68118460800 / 10900136933,
     87487479700 / 32700410799],
    [0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0.0, 127303824393 / 49829197408, -318862633887 / 49829197408,
     701980252875 / 199316789632],
    [0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423]])
ERROR_EXPONENT = -1.0 / 5.0


@njit(inline="always", **JIT)
def rk_step(y, s, C, U, phase0, w_phase, h, K, y_new, y_stage, W):
    """One Dormand-Prince step from y (K[0] = f(y) on entry); y_new and K[1..6] filled.

    phase0 and w_phase give the prescribed base phase at stage times (phase0 + w*c*h).
    Each component's sum is kept in a local and stored once: numba cannot rule out that the
    arrays overlap, so a sum kept in the array is stored and loaded again at every term (in
    dense_coefficients() this took 88 ns a step, 70 ns with locals). No tests for zero
    coefficients (the one zero weight, RK_B[1], adds an exact 0.0): branches in inlined code
    cost more than the multiply-adds they save (see _jit).
    """
    for stage in range(1, N_STAGES):
        for n in range(N_Y):
            total = y[n]
            for j in range(stage):
                total += (h * RK_A[stage, j]) * K[j, n]
            y_stage[n] = total
        rhs(y_stage, s, C, U, phase0 + w_phase * RK_C[stage] * h, K, stage, W)
    for n in range(N_Y):
        total = y[n]
        for j in range(N_STAGES):
            total += (h * RK_B[j]) * K[j, n]
        y_new[n] = total
    rhs(y_new, s, C, U, phase0 + w_phase * h, K, N_STAGES, W)


@njit(inline="always", **JIT)
def error_norm(y, y_new, K, h, C, e, R0, R1, RE):
    """RMS norm of the embedded error estimate, scaled by atol + rtol*|.|.

    Measured on what the physics cares about: the seven relative displacements and their
    rates, and the rigid-body position and speed of b2. Absolute positions u grow with the
    rotation; scaling errors by rtol*|u| would let the deflections (1e-5 m) drown.
    """
    for n in range(N_Y):                   # sums in locals (see rk_step)
        total = 0.0
        for j in range(N_STAGES + 1):
            total += (h * RK_E[j]) * K[j, n]
        e[n] = total
    relative(y, C, R0)
    relative(y_new, C, R1)
    relative(e, C, RE)
    rtol, atol, atol_v = C[C_RTOL], C[C_ATOL], C[C_ATOL_V]
    total = 0.0
    for i in range(N_REL):
        sc = atol + rtol * max(abs(R0[0, i]), abs(R1[0, i]))
        total += (RE[0, i] / sc) ** 2
        sc = atol_v + rtol * max(abs(R0[1, i]), abs(R1[1, i]))
        total += (RE[1, i] / sc) ** 2
    sc = atol + rtol * C[C_PITCH]
    total += (e[B2] / sc) ** 2
    sc = atol_v + rtol * max(abs(y[N_DOF + B2]), abs(y_new[N_DOF + B2]))
    total += (e[N_DOF + B2] / sc) ** 2
    return math.sqrt(total / N_NORM)


@njit(inline="always", **JIT)
def dense_coefficients(K, Q):
    """Q (4 x 12) with y(t + theta*h) = y + h * sum_m Q[m] theta^(m+1).

    Rows, like K's, so the innermost loop runs over contiguous components.
    """
    for m in range(N_DENSE):
        for n in range(N_Y):                   # sums in locals (see rk_step)
            total = 0.0
            for j in range(N_STAGES + 1):
                total += RK_P[j, m] * K[j, n]
            Q[m, n] = total


@njit(inline="always", **JIT)
def dense_eval(y, Q, h, theta, out):
    for n in range(N_Y):
        out[n] = y[n] + h * theta * (Q[0, n] + theta * (Q[1, n] + theta * (
            Q[2, n] + theta * Q[3, n])))

