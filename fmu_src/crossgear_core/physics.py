"""docs/model.md §2: relative displacements, backlash, time-varying mesh stiffness, forces, and the
equations of motion in absolute 6-DOF base-circle coordinates (rigid-body mode kept).

y = [u_a1, u_a2, u_b1, u_b2, u_c1, u_c2, v_a1, ..., v_c2]. The contact state s_i of each mesh
(1 drive flank, 0 separated, -1 back flank) is held by the integrator and switched only at
located events, so within one step the right-hand side is smooth and the Runge-Kutta order
holds. The backlash function f(delta) = delta - s*b (s != 0), 0 (s = 0) is the dead zone of docs/model.md §2
evaluated on the held contact state.

The static transmission error e_i (docs/model.md §2.9) enters the four meshes only, through
their deflection d_i = delta_i - e_i: the force evaluation subtracts it (and its rate) from
delta_i and keeps e_i and its phase derivatives in the scratch rows W_E, W_ES, W_ESS. With no
error (C_N_STE = 0) none of its operations is performed.
"""
import math

import numpy as np
from numba import njit

from ._jit import JIT

from .layout import (A1, A2, B1, B2, C1, C2, C_B, C_COS_PHI0, C_COS_PSI, C_COSB, C_CM, C_CU,
                     C_COS_STE, C_INV_MASS, C_INV_RA, C_INV_RB, C_INV_RC, C_K, C_KAPPA, C_KU,
                     C_N_HARM, C_N_STE, C_SIN_PHI0, C_SIN_PSI, C_SIN_STE, C_STE, C_SOURCE, C_ZB,
                     N_DOF, N_MESH, N_REL, N_Y, S_MODE, S_PHASE, S_Y, U_F_MESH, U_TAU_IN,
                     U_TAU_L1, U_TAU_L2)

TWO_PI = 2.0 * math.pi

# rows of the scratch array of a force evaluation: deflections and rates (d_i for the
# meshes), forces, stiffnesses, dk/dphi, and the transmission error e_i, de/dphi, d2e/dphi2
W_D, W_DD, W_F, W_K, W_KS, W_E, W_ES, W_ESS = 0, 1, 2, 3, 4, 5, 6, 7
N_W = 8

# pinion half of each mesh: meshes 1, 3 on b1; meshes 2, 4 on b2
PINION_HALF = (B1, B2, B1, B2)


@njit(inline="always", **JIT)
def relative(y, C, R):
    """delta_1..7 into R[0] and their rates into R[1] (docs/model.md §2).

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
    R[1, 0] = (y[N_DOF + A1] + y[N_DOF + B1]) * cb
    R[1, 1] = (y[N_DOF + A2] + y[N_DOF + B2]) * cb
    R[1, 2] = (y[N_DOF + B1] + y[N_DOF + C1]) * cb
    R[1, 3] = (y[N_DOF + B2] + y[N_DOF + C2]) * cb
    R[1, 4] = y[N_DOF + A1] - y[N_DOF + A2]
    R[1, 5] = y[N_DOF + B1] - y[N_DOF + B2]
    R[1, 6] = y[N_DOF + C1] - y[N_DOF + C2]


# The helpers that branch take scalars, not arrays (see _jit: an array passed into
# branching inlined code costs a reference-count pair that numba cannot prune).

@njit(inline="always", **JIT)
def pinion_trig(source, teeth_per_radius, base_phase, u_b1, u_b2):
    """cos and sin of the mesh phase of the pinion halves b1, b2 (before each mesh's phi0_i).

    Prescribed (source 0): the base phase integrated from f_mesh, one sine and cosine for
    both halves. Rotation: z_b * theta_b = (z_b / r_b) * u_b. In rotation mode u is rebased
    by whole pinion pitches (integrator), which moves z_b*theta_b by whole turns of 2*pi and
    so leaves every harmonic unchanged.
    """
    if source == 0.0:
        c1, s1 = math.cos(base_phase), math.sin(base_phase)
        c2, s2 = c1, s1
    else:
        c1, s1 = math.cos(teeth_per_radius * u_b1), math.sin(teeth_per_radius * u_b1)
        c2, s2 = math.cos(teeth_per_radius * u_b2), math.sin(teeth_per_radius * u_b2)
    return c1, s1, c2, s2


@njit(inline="always", **JIT)
def mesh_phase_rate(source, teeth_per_radius, f_mesh, v_b1, v_b2):
    """d(phi)/dt of the pinion halves (b1, b2): prescribed 2*pi*f_mesh or z_b*omega_b."""
    return phase_rate_pair(source, teeth_per_radius, TWO_PI * f_mesh, v_b1, v_b2)


@njit(inline="always", **JIT)
def prescribed_rate(C, U):
    """2*pi*f_mesh: the base phase rate in prescribed mode (0 in rotation mode)."""
    return TWO_PI * U[U_F_MESH] if C[C_SOURCE] == 0.0 else 0.0


@njit(inline="always", **JIT)
def phase_rate_pair(source, teeth_per_radius, w_phase, v_b1, v_b2):
    """d(phi)/dt of the pinion halves (b1, b2) from the prescribed rate w_phase (source 0)
    or the pinion's speeds (mesh_phase_rate() forms w_phase from f_mesh)."""
    if source == 0.0:
        return w_phase, w_phase
    return teeth_per_radius * v_b1, teeth_per_radius * v_b2


@njit(inline="always", **JIT)
def phase_rates(y, C, U):
    """mesh_phase_rate() at the state y (straight-line: see the note above)."""
    return mesh_phase_rate(C[C_SOURCE], C[C_ZB] * C[C_INV_RB], U[U_F_MESH], y[N_DOF + B1],
                           y[N_DOF + B2])


@njit(inline="always", **JIT)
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


@njit(inline="always", **JIT)
def transmission_error(C, cos_phi, sin_phi):
    """e = sum_j ste_j cos(j*phi + chi_j), de/dphi and d2e/dphi2 (docs/model.md §2.9) from
    cos/sin of the mesh phase, the harmonics by the recurrence as in mesh_stiffness()."""
    value = 0.0
    slope = 0.0
    curvature = 0.0
    cj, sj = cos_phi, sin_phi
    for j in range(int(C[C_N_STE])):
        amplitude = C[C_STE + j]
        cx, sx = C[C_COS_STE + j], C[C_SIN_STE + j]
        c = cj * cx - sj * sx
        order = j + 1.0
        value += amplitude * c
        slope -= order * amplitude * (sj * cx + cj * sx)
        curvature -= order * order * amplitude * c
        cj, sj = cj * cos_phi - sj * sin_phi, sj * cos_phi + cj * sin_phi
    return value, slope, curvature


@njit(inline="always", **JIT)
def error_at_phase(C, i, pinion_phase):
    """e_i at the pinion-half mesh phase pinion_phase (before phi0_i), by the operations of
    mesh_forces(): the same phase gives the same bits."""
    c, s = math.cos(pinion_phase), math.sin(pinion_phase)
    c0, s0 = C[C_COS_PHI0 + i], C[C_SIN_PHI0 + i]
    value, _, _ = transmission_error(C, c * c0 - s * s0, s * c0 + c * s0)
    return value


@njit(inline="always", **JIT)
def backlash(delta, s, b):
    """Dead-zone deflection on the held contact state s."""
    if s == 0:
        return 0.0
    return delta - s * b


@njit(inline="always", **JIT)
def mesh_forces(y, s, C, base_phase, w_phase, W):
    """Normal mesh forces F_i = k_i f(d_i) + c_i d(d_i)/dt, d_i = delta_i - e_i.

    Fills the scratch array W (scratch()): rows W_D, W_DD relative displacements and rates
    (the meshes' less the transmission error), W_F mesh forces, W_K stiffnesses, W_KS dk/dphi,
    W_E, W_ES, W_ESS the error and its phase derivatives (left as they were without one).
    w_phase: the prescribed base phase rate (prescribed_rate()), for the error's rate.
    """
    relative(y, C, W)
    source, teeth_per_radius = C[C_SOURCE], C[C_ZB] * C[C_INV_RB]
    c1, s1, c2, s2 = pinion_trig(source, teeth_per_radius, base_phase, y[B1], y[B2])
    for i in range(N_MESH):
        cb, sb = (c1, s1) if i == 0 or i == 2 else (c2, s2)
        c0, s0 = C[C_COS_PHI0 + i], C[C_SIN_PHI0 + i]
        k, k_slope = mesh_stiffness(C, i, cb * c0 - sb * s0, sb * c0 + cb * s0)
        W[W_K, i] = k
        W[W_KS, i] = k_slope
        W[W_F, i] = k * backlash(W[W_D, i], s[i], C[C_B + i]) + C[C_CM + i] * W[W_DD, i]
    if C[C_N_STE] > 0.0:
        _error_forces(y, s, C, w_phase, c1, s1, c2, s2, W)


@njit(inline="always", **JIT)
def _error_forces(y, s, C, w_phase, c1, s1, c2, s2, W):
    """The transmission error's part of mesh_forces(): e_i and its phase derivatives into
    W_E, W_ES, W_ESS, the deflections and rates made d_i and its rate, the forces evaluated
    again on them (a loop of its own, as in the C core, where that keeps a model without an
    error at the cost it had: benchmarks/transmission_error_cost.py)."""
    w1, w2 = phase_rate_pair(C[C_SOURCE], C[C_ZB] * C[C_INV_RB], w_phase, y[N_DOF + B1],
                             y[N_DOF + B2])
    for i in range(N_MESH):
        cb, sb = (c1, s1) if i == 0 or i == 2 else (c2, s2)
        c0, s0 = C[C_COS_PHI0 + i], C[C_SIN_PHI0 + i]
        e, e_slope, e_curvature = transmission_error(C, cb * c0 - sb * s0, sb * c0 + cb * s0)
        W[W_E, i] = e
        W[W_ES, i] = e_slope
        W[W_ESS, i] = e_curvature
        W[W_D, i] -= e
        W[W_DD, i] -= e_slope * (w1 if i == 0 or i == 2 else w2)
        W[W_F, i] = W[W_K, i] * backlash(W[W_D, i], s[i], C[C_B + i]) + C[C_CM + i] * W[W_DD, i]


@njit(inline="always", **JIT)
def rhs(y, s, C, U, base_phase, K, row, W):
    """dy/dt of docs/model.md §2 into row `row` of the stage array K; the scratch array W is filled
    as a by-product.

    A row index, not the view K[row], which would cost a reference-count pair (see _jit).
    """
    mesh_forces(y, s, C, base_phase, prescribed_rate(C, U), W)
    cb = C[C_COSB]
    g1 = C[C_KU] * W[W_D, 4] + C[C_CU] * W[W_DD, 4]
    g2 = C[C_KU + 1] * W[W_D, 5] + C[C_CU + 1] * W[W_DD, 5]
    g3 = C[C_KU + 2] * W[W_D, 6] + C[C_CU + 2] * W[W_DD, 6]
    F0, F1, F2, F3 = W[W_F, 0], W[W_F, 1], W[W_F, 2], W[W_F, 3]
    q_a1 = U[U_TAU_L1] * C[C_INV_RA]
    q_b2 = U[U_TAU_IN] * C[C_INV_RB]
    q_c1 = U[U_TAU_L2] * C[C_INV_RC]
    for x in range(N_DOF):
        K[row, x] = y[N_DOF + x]
    K[row, N_DOF + A1] = (q_a1 - F0 * cb - g1) * C[C_INV_MASS + A1]
    K[row, N_DOF + A2] = (g1 - F1 * cb) * C[C_INV_MASS + A2]
    K[row, N_DOF + B1] = (-(F0 + F2) * cb - g2) * C[C_INV_MASS + B1]
    K[row, N_DOF + B2] = (q_b2 - (F1 + F3) * cb + g2) * C[C_INV_MASS + B2]
    K[row, N_DOF + C1] = (q_c1 - F2 * cb - g3) * C[C_INV_MASS + C1]
    K[row, N_DOF + C2] = (g3 - F3 * cb) * C[C_INV_MASS + C2]


@njit(inline="always", **JIT)
def power_flow_mode(s1, s2, s3, s4):
    """docs/model.md §7 mode from the contact states of meshes 1..4 (in contact on either flank)."""
    side_a = (s1 != 0) + (s2 != 0)
    side_c = (s3 != 0) + (s4 != 0)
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


@njit(**JIT)
def scratch():
    """The work array of one force evaluation, rows W_D, W_DD, W_F, W_K, W_KS."""
    return np.zeros((N_W, N_REL))


@njit(**JIT)
def forces_at_state(S, C, U):
    """Contact states held in S and the force evaluation at S's present point: (s, W)."""
    s = np.empty(N_MESH, dtype=np.int64)
    for i in range(N_MESH):
        s[i] = int(S[S_MODE + i])
    w = scratch()
    mesh_forces(S[S_Y:S_Y + N_Y], s, C, S[S_PHASE], prescribed_rate(C, U), w)
    return s, w
