"""SPEC §2: relative displacements, backlash, time-varying mesh stiffness, forces, and the
equations of motion in absolute 6-DOF base-circle coordinates (rigid-body mode kept).

y = [u_a1, u_a2, u_b1, u_b2, u_c1, u_c2, v_a1, ..., v_c2]. The contact state s_i of each mesh
(1 drive flank, 0 separated, -1 back flank) is held by the integrator and switched only at
located events, so within one step the right-hand side is smooth and the Runge-Kutta order
holds. The backlash function f(delta) = delta - s*b (s != 0), 0 (s = 0) is SPEC's dead zone
evaluated on the held contact state.
"""
import math

from numba import njit

from .layout import (A1, A2, B1, B2, C1, C2, C_B, C_COSB, C_CM, C_CU, C_K, C_KAPPA, C_KU,
                     C_MASS, C_N_HARM, C_PHI0, C_PSI, C_RA, C_RB, C_RC, C_SOURCE, C_ZB,
                     U_F_MESH, U_TAU_IN, U_TAU_L1, U_TAU_L2)

TWO_PI = 2.0 * math.pi

# pinion half of each mesh: meshes 1, 3 on b1; meshes 2, 4 on b2
PINION_HALF = (B1, B2, B1, B2)


@njit(cache=True)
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


@njit(cache=True)
def mesh_phase(y, C, i, base_phase):
    """Mesh phase phi_i: prescribed base phase, or z_b * (pinion half angle) in rotation mode.

    In rotation mode u is rebased by whole pinion pitches (integrator), which changes
    z_b*theta_b by whole turns of 2*pi and so leaves every harmonic unchanged.
    """
    if C[C_SOURCE] == 0.0:
        return base_phase + C[C_PHI0 + i]
    half = B1 if i == 0 or i == 2 else B2
    return C[C_ZB] * y[half] / C[C_RB] + C[C_PHI0 + i]


@njit(cache=True)
def mesh_phase_rate(y, C, U):
    """d(phi)/dt of the pinion halves (b1, b2): prescribed 2*pi*f_mesh or z_b*omega_b."""
    if C[C_SOURCE] == 0.0:
        w = TWO_PI * U[U_F_MESH]
        return w, w
    return C[C_ZB] * y[6 + B1] / C[C_RB], C[C_ZB] * y[6 + B2] / C[C_RB]


@njit(cache=True)
def mesh_stiffness(C, i, phi):
    """k_i = k_mean_i * (1 + sum_j kappa_j cos(j*phi + psi_j))."""
    total = 1.0
    for j in range(int(C[C_N_HARM])):
        total += C[C_KAPPA + j] * math.cos((j + 1) * phi + C[C_PSI + j])
    return C[C_K + i] * total


@njit(cache=True)
def mesh_stiffness_slope(C, i, phi):
    """dk_i/dphi, for the work of the time-varying stiffness."""
    total = 0.0
    for j in range(int(C[C_N_HARM])):
        total -= (j + 1) * C[C_KAPPA + j] * math.sin((j + 1) * phi + C[C_PSI + j])
    return C[C_K + i] * total


@njit(cache=True)
def backlash(delta, s, b):
    """Dead-zone deflection on the held contact state s."""
    if s == 0:
        return 0.0
    return delta - s * b


@njit(cache=True)
def mesh_forces(y, s, C, base_phase, d, dd, F, k):
    """Normal mesh forces F_i = k_i f(delta_i) + c_i d(delta_i)/dt; fills d, dd, F, k."""
    relative(y, C, d, dd)
    for i in range(4):
        k[i] = mesh_stiffness(C, i, mesh_phase(y, C, i, base_phase))
        F[i] = k[i] * backlash(d[i], s[i], C[C_B + i]) + C[C_CM + i] * dd[i]


@njit(cache=True)
def rhs(y, s, C, U, base_phase, dy, d, dd, F, k):
    """dy/dt of SPEC §2 into dy. d, dd, F, k are scratch arrays (filled as a by-product)."""
    mesh_forces(y, s, C, base_phase, d, dd, F, k)
    cb = C[C_COSB]
    g1 = C[C_KU] * d[4] + C[C_CU] * dd[4]
    g2 = C[C_KU + 1] * d[5] + C[C_CU + 1] * dd[5]
    g3 = C[C_KU + 2] * d[6] + C[C_CU + 2] * dd[6]
    q_a1 = U[U_TAU_L1] / C[C_RA]
    q_b2 = U[U_TAU_IN] / C[C_RB]
    q_c1 = U[U_TAU_L2] / C[C_RC]
    for x in range(6):
        dy[x] = y[6 + x]
    dy[6 + A1] = (q_a1 - F[0] * cb - g1) / C[C_MASS + A1]
    dy[6 + A2] = (-F[1] * cb + g1) / C[C_MASS + A2]
    dy[6 + B1] = (-(F[0] + F[2]) * cb - g2) / C[C_MASS + B1]
    dy[6 + B2] = (q_b2 - (F[1] + F[3]) * cb + g2) / C[C_MASS + B2]
    dy[6 + C1] = (q_c1 - F[2] * cb - g3) / C[C_MASS + C1]
    dy[6 + C2] = (-F[3] * cb + g3) / C[C_MASS + C2]


@njit(cache=True)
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


@njit(cache=True)
def dissipation_and_parametric_power(y, s, C, U, base_phase, d, dd, k):
    """Damping power and 1/2*sum(dk_i/dt * f_i^2) at one state (energy bookkeeping)."""
    relative(y, C, d, dd)
    w1, w2 = mesh_phase_rate(y, C, U)
    damp = 0.0
    param = 0.0
    for i in range(4):
        damp += C[C_CM + i] * dd[i] * dd[i]
        phi = mesh_phase(y, C, i, base_phase)
        f = backlash(d[i], s[i], C[C_B + i])
        rate = w1 if i == 0 or i == 2 else w2
        param += 0.5 * mesh_stiffness_slope(C, i, phi) * rate * f * f
    for j in range(3):
        damp += C[C_CU + j] * dd[4 + j] * dd[4 + j]
    return damp, param
