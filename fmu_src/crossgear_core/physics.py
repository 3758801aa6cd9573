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

# pinion half of each mesh: meshes 1, 3 on b1; meshes 2, 4 on b2
PINION_HALF = (B1, B2, B1, B2)


@njit(cache=CACHE, inline="always")
def relative(y, C, d, dd):
    """delta_1..7 into d and their rates into dd (SPEC §2)."""
    cb = C[C_COSB]
    d[0] = (y[A1] + y[B1]) * cb
    d[1] = (y[A2] + y[B2]) * cb
    d[2] = (y[B1] + y[C1]) * cb
    d[3] = (y[B2] + y[C2]) * cb
    d[4] = y[A1] - y[A2]
    d[5] = y[B1] - y[B2]
    d[6] = y[C1] - y[C2]
    dd[0] = (y[6 + A1] + y[6 + B1]) * cb
    dd[1] = (y[6 + A2] + y[6 + B2]) * cb
    dd[2] = (y[6 + B1] + y[6 + C1]) * cb
    dd[3] = (y[6 + B2] + y[6 + C2]) * cb
    dd[4] = y[6 + A1] - y[6 + A2]
    dd[5] = y[6 + B1] - y[6 + B2]
    dd[6] = y[6 + C1] - y[6 + C2]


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
def mesh_forces(y, s, C, base_phase, w):
    """Normal mesh forces F_i = k_i f(delta_i) + c_i d(delta_i)/dt.

    Fills the scratch tuple w = (d, dd, F, k, k_slope): relative displacements and rates,
    mesh forces, stiffnesses and dk/dphi.
    """
    d, dd, F, k, k_slope = w
    relative(y, C, d, dd)
    phase_b1, phase_b2 = pinion_phases(y, C, base_phase)
    c1, s1 = math.cos(phase_b1), math.sin(phase_b1)
    if phase_b2 == phase_b1:
        c2, s2 = c1, s1
    else:
        c2, s2 = math.cos(phase_b2), math.sin(phase_b2)
    for i in range(4):
        cb, sb = (c1, s1) if i == 0 or i == 2 else (c2, s2)
        c0, s0 = C[C_COS_PHI0 + i], C[C_SIN_PHI0 + i]
        k[i], k_slope[i] = mesh_stiffness(C, i, cb * c0 - sb * s0, sb * c0 + cb * s0)
        F[i] = k[i] * backlash(d[i], s[i], C[C_B + i]) + C[C_CM + i] * dd[i]


@njit(cache=CACHE, inline="always")
def rhs(y, s, C, U, base_phase, dy, w):
    """dy/dt of SPEC §2 into dy; the scratch tuple w is filled as a by-product."""
    mesh_forces(y, s, C, base_phase, w)
    d, dd, F = w[0], w[1], w[2]
    cb = C[C_COSB]
    g1 = C[C_KU] * d[4] + C[C_CU] * dd[4]
    g2 = C[C_KU + 1] * d[5] + C[C_CU + 1] * dd[5]
    g3 = C[C_KU + 2] * d[6] + C[C_CU + 2] * dd[6]
    q_a1 = U[U_TAU_L1] * C[C_INV_RA]
    q_b2 = U[U_TAU_IN] * C[C_INV_RB]
    q_c1 = U[U_TAU_L2] * C[C_INV_RC]
    for x in range(6):
        dy[x] = y[6 + x]
    dy[6 + A1] = (q_a1 - F[0] * cb - g1) * C[C_INV_MASS + A1]
    dy[6 + A2] = (g1 - F[1] * cb) * C[C_INV_MASS + A2]
    dy[6 + B1] = (-(F[0] + F[2]) * cb - g2) * C[C_INV_MASS + B1]
    dy[6 + B2] = (q_b2 - (F[1] + F[3]) * cb + g2) * C[C_INV_MASS + B2]
    dy[6 + C1] = (q_c1 - F[2] * cb - g3) * C[C_INV_MASS + C1]
    dy[6 + C2] = (g3 - F[3] * cb) * C[C_INV_MASS + C2]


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
    """The work arrays of one force evaluation: (d, dd, F, k, k_slope)."""
    return (np.empty(7), np.empty(7), np.empty(4), np.empty(4), np.empty(4))


@njit(cache=CACHE)
def forces_at_state(S, C):
    """Contact states held in S and the force evaluation at S's present point: (s, w)."""
    s = np.empty(4, dtype=np.int64)
    for i in range(4):
        s[i] = int(S[S_MODE + i])
    w = scratch()
    mesh_forces(S[S_Y:S_Y + 12], s, C, S[S_PHASE], w)
    return s, w
