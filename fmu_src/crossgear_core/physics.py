"""SPEC §2: relative displacements, backlash, time-varying mesh stiffness, forces, and the
equations of motion in absolute 6-DOF base-circle coordinates (rigid-body mode kept).

y = [u_a1, u_a2, u_b1, u_b2, u_c1, u_c2, v_a1, ..., v_c2]. The contact state s_i of each mesh
(1 drive flank, 0 separated, -1 back flank) is held by the integrator and switched only at
located events, so within one step the right-hand side is smooth and the Runge-Kutta order
holds. The backlash function f(delta) = delta - s*b (s != 0), 0 (s = 0) is SPEC's dead zone
evaluated on the held contact state.
"""
import math

import numpy as np
from numba import njit

from ._jit import CACHE

from .layout import (A1, A2, B1, B2, C1, C2, C_B, C_COS_PHI0, C_COS_PSI, C_COSB, C_CM, C_CU,
                     C_INV_MASS, C_INV_RA, C_INV_RB, C_INV_RC, C_K, C_KAPPA, C_KU, C_N_HARM,
                     C_SIN_PHI0,
                     C_SIN_PSI, C_SOURCE, C_ZB, S_MODE, S_PHASE, S_Y, U_F_MESH, U_TAU_IN,
                     U_TAU_L1, U_TAU_L2)

TWO_PI = 2.0 * math.pi

# rows of the scratch array of a force evaluation
W_D, W_DD, W_F, W_K, W_KS = 0, 1, 2, 3, 4

# pinion half of each mesh: meshes 1, 3 on b1; meshes 2, 4 on b2
PINION_HALF = (B1, B2, B1, B2)


@njit(cache=CACHE, inline="always")
def relative(y, C, R):
    """delta_1..7 into R[0] and their rates into R[1] (SPEC §2).

    Work arrays are rows of 2-D arrays, never tuples of arrays: unpacking a tuple of arrays
    costs numba a reference-count pair per array, which was a third of a force evaluation.
    """
    cb = C[C_COSB]
    R[0, 0] = (y[A1] + y[B1]) * cb
    R[0, 1] = (y[A2] + y[B2]) * cb
    R[0, 2] = (y[B1] + y[C1]) * cb
    R[0, 3] = (y[B2] + y[C2]) * cb
    R[0, 4] = y[A1] - y[A2]
    R[0, 5] = y[B1] - y[B2]
    R[0, 6] = y[C1] - y[C2]
    R[1, 0] = (y[6 + A1] + y[6 + B1]) * cb
    R[1, 1] = (y[6 + A2] + y[6 + B2]) * cb
    R[1, 2] = (y[6 + B1] + y[6 + C1]) * cb
    R[1, 3] = (y[6 + B2] + y[6 + C2]) * cb
    R[1, 4] = y[6 + A1] - y[6 + A2]
    R[1, 5] = y[6 + B1] - y[6 + B2]
    R[1, 6] = y[6 + C1] - y[6 + C2]


@njit(cache=CACHE, inline="always")
def pinion_phases(y, C, base_phase):
    """Mesh phase of the pinion halves b1, b2 before each mesh's own phi0_i.

    Prescribed: the base phase integrated from f_mesh. Rotation: z_b * theta_b. In rotation
    mode u is rebased by whole pinion pitches (integrator), which moves z_b*theta_b by whole
    turns of 2*pi and so leaves every harmonic unchanged.
    """
    if C[C_SOURCE] == 0.0:
        return base_phase, base_phase
    return C[C_ZB] * C[C_INV_RB] * y[B1], C[C_ZB] * C[C_INV_RB] * y[B2]


@njit(cache=CACHE, inline="always")
def mesh_phase_rate(y, C, U):
    """d(phi)/dt of the pinion halves (b1, b2): prescribed 2*pi*f_mesh or z_b*omega_b."""
    if C[C_SOURCE] == 0.0:
        w = TWO_PI * U[U_F_MESH]
        return w, w
    return C[C_ZB] * C[C_INV_RB] * y[6 + B1], C[C_ZB] * C[C_INV_RB] * y[6 + B2]


@njit(cache=CACHE, inline="always")
def mesh_stiffness(C, i, cos_phi, sin_phi):
    """k_i = k_mean_i*(1 + sum_j kappa_j cos(j*phi + psi_j)) and dk_i/dphi, from cos/sin of
    phi; the harmonics j*phi come from the recurrence, not from more sines."""
    total = 1.0
    slope = 0.0
    cj, sj = cos_phi, sin_phi
    for j in range(int(C[C_N_HARM])):
        kappa = C[C_KAPPA + j]
        cp, sp = C[C_COS_PSI + j], C[C_SIN_PSI + j]
        total += kappa * (cj * cp - sj * sp)
        slope -= (j + 1) * kappa * (sj * cp + cj * sp)
        cj, sj = cj * cos_phi - sj * sin_phi, sj * cos_phi + cj * sin_phi
    return C[C_K + i] * total, C[C_K + i] * slope


@njit(cache=CACHE, inline="always")
def backlash(delta, s, b):
    """Dead-zone deflection on the held contact state s."""
    if s == 0:
        return 0.0
    return delta - s * b


@njit(cache=CACHE, inline="always")
def mesh_forces(y, s, C, base_phase, W):
    """Normal mesh forces F_i = k_i f(delta_i) + c_i d(delta_i)/dt.

    Fills the scratch array W (scratch()): rows W_D, W_DD relative displacements and rates,
    W_F mesh forces, W_K stiffnesses, W_KS dk/dphi.
    """
    relative(y, C, W)
    phase_b1, phase_b2 = pinion_phases(y, C, base_phase)
    c1, s1 = math.cos(phase_b1), math.sin(phase_b1)
    if phase_b2 == phase_b1:
        c2, s2 = c1, s1
    else:
        c2, s2 = math.cos(phase_b2), math.sin(phase_b2)
    for i in range(4):
        cb, sb = (c1, s1) if i == 0 or i == 2 else (c2, s2)
        c0, s0 = C[C_COS_PHI0 + i], C[C_SIN_PHI0 + i]
        k, k_slope = mesh_stiffness(C, i, cb * c0 - sb * s0, sb * c0 + cb * s0)
        W[W_K, i] = k
        W[W_KS, i] = k_slope
        W[W_F, i] = k * backlash(W[W_D, i], s[i], C[C_B + i]) + C[C_CM + i] * W[W_DD, i]


@njit(cache=CACHE, inline="always")
def rhs(y, s, C, U, base_phase, dy, W):
    """dy/dt of SPEC §2 into dy; the scratch array W is filled as a by-product."""
    mesh_forces(y, s, C, base_phase, W)
    cb = C[C_COSB]
    g1 = C[C_KU] * W[W_D, 4] + C[C_CU] * W[W_DD, 4]
    g2 = C[C_KU + 1] * W[W_D, 5] + C[C_CU + 1] * W[W_DD, 5]
    g3 = C[C_KU + 2] * W[W_D, 6] + C[C_CU + 2] * W[W_DD, 6]
    F0, F1, F2, F3 = W[W_F, 0], W[W_F, 1], W[W_F, 2], W[W_F, 3]
    q_a1 = U[U_TAU_L1] * C[C_INV_RA]
    q_b2 = U[U_TAU_IN] * C[C_INV_RB]
    q_c1 = U[U_TAU_L2] * C[C_INV_RC]
    for x in range(6):
        dy[x] = y[6 + x]
    dy[6 + A1] = (q_a1 - F0 * cb - g1) * C[C_INV_MASS + A1]
    dy[6 + A2] = (g1 - F1 * cb) * C[C_INV_MASS + A2]
    dy[6 + B1] = (-(F0 + F2) * cb - g2) * C[C_INV_MASS + B1]
    dy[6 + B2] = (q_b2 - (F1 + F3) * cb + g2) * C[C_INV_MASS + B2]
    dy[6 + C1] = (q_c1 - F2 * cb - g3) * C[C_INV_MASS + C1]
    dy[6 + C2] = (g3 - F3 * cb) * C[C_INV_MASS + C2]


@njit(cache=CACHE, inline="always")
def power_flow_mode(s):
    """SPEC §7 mode from the contact states (a mesh is in contact on either flank)."""
    side_a = (s[0] != 0) + (s[1] != 0)
    side_c = (s[2] != 0) + (s[3] != 0)
    n = side_a + side_c
    if n == 0:
        return 0
    if n == 1:
        return 1
    if n == 2:
        return 3 if side_a == 1 else 2
    if n == 3:
        return 4
    return 5


@njit(cache=CACHE)
def scratch():
    """The work array of one force evaluation, rows W_D, W_DD, W_F, W_K, W_KS."""
    return np.zeros((5, 7))


@njit(cache=CACHE)
def forces_at_state(S, C):
    """Contact states held in S and the force evaluation at S's present point: (s, W)."""
    s = np.empty(4, dtype=np.int64)
    for i in range(4):
        s[i] = int(S[S_MODE + i])
    w = scratch()
    mesh_forces(S[S_Y:S_Y + 12], s, C, S[S_PHASE], w)
    return s, w
