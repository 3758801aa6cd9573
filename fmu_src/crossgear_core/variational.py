"""The variational equations (docs/model.md §5.6): the state's sensitivities, carried with it.

With `variational` on, the integrator carries N_SENS sensitivity vectors z_c = dy/dp_c of the
absolute state y (12) beside y:

* c = 0..9: with respect to the vibration state x(0) at initialization (docs/model.md §4.1:
  delta_1..4, delta_6 and their rates). z_c(0) is column c of E = dy(0)/dx(0), the map the
  given start state uses (equilibrium.given_state), and dz/dt = J(t) z with J = df/dy.
* c = 10: with respect to f_mesh at a fixed elapsed mesh phase (prescribed phase only). In the
  mesh-phase time tau = f_mesh t the equations are dy/dtau = f(y, 2 pi tau) / f_mesh; its
  f_mesh-derivative at fixed tau, written in t, is dz/dt = J z - (dy/dt) / f_mesh. Over n mesh
  periods this is dP_n/df_mesh of the stroboscopic map, the horizon n/f_mesh moving with it.

J is the Jacobian of physics.rhs on the held contact state: a mesh in contact contributes its
stiffness k_i(phi_i), a separated one none; damping always acts. In rotation mode the
stiffness also depends on the pinion angle: dF_i/du_b = (dk_i/dphi) (z_b / r_b) f(delta_i).

With a static transmission error (docs/model.md §2.9) the force is F_i = k_i f(delta_i - e_i)
+ c_i (d delta_i/dt - e_i' phi_i'). Prescribed, e depends on time only, and the f_mesh
sensitivity gains the explicit term dF_i/df_mesh = -c_i e_i' 2 pi (e's rate carries
f_mesh). In rotation mode phi_i = (z_b/r_b) u_b + phi0_i: dF_i/du_b gains (z_b/r_b)(-k_i e_i'
- c_i e_i'' phi_i') and dF_i/dv_b the term -c_i e_i' z_b/r_b.

Contact events need no correction: the vector field is continuous across |delta_i| = b_i
(the elastic force is zero on both sides, the damping force the same), so the saltation
matrix of a transversal crossing is the identity. The integrator switches at
|delta_i| = b_i -+ eps (events.py), where the force jumps by k_i eps ~ 1e-2 N; its saltation
term is of the order of the integration error and left out.

The sensitivities are integrated by the state's own Dormand-Prince steps (the same nodes and
weights: the derivative of the discrete map for fixed steps), and they take part in the error
control (sensitivity_error): a state at rest (a linear train at its equilibrium) would let the
steps grow without bound while its sensitivities still vibrate. So with variational on the
step sizes, and the state's trajectory, differ from a run without it within the tolerances.
"""
import math

import numpy as np
from numba import njit

from ._jit import JIT

from .layout import (A1, A2, B1, B2, C1, C2, C_B, C_COSB, C_CM, C_CU, C_INV_MASS, C_INV_RB,
                     C_KU, C_N_STE, C_RTOL, C_SOURCE, C_VARIATIONAL, C_W_N, C_ZB, N_DOF, N_MESH,
                     N_SENS, N_X, N_Y, S_PHI, S_Y, U_F_MESH)
from .physics import (PINION_HALF, TWO_PI, W_D, W_ES, W_ESS, W_K, W_KS, backlash,
                      forces_at_state, mesh_forces, phase_rates)
from .rk import N_STAGES, RK_A, RK_B, RK_C, RK_E

F_COLUMN = N_X                   # the sensitivity to f_mesh
# Sensitivities (made O(1)) above this no longer control the step: a motion that amplifies
# a start deviation 1e8 times (a chaotic one, over many periods) has no use for them, and
# their relative displacements, differences of absolute values that large, lose the digits
# the error estimate measures; they are carried on (and reach inf), the state goes on
CONTROL_LIMIT = 1e8
# (gear half, other half) of delta_1..7: meshes add the two (times cos beta), twists subtract
_RELATIVE_PAIRS = ((A1, B1), (A2, B2), (B1, C1), (B2, C2), (A1, A2), (B1, B2), (C1, C2))


def start_sensitivities(S, C, U) -> None:
    """z_c(0) = column c of E = dy(0)/dx(0) (equilibrium.given_state), the f_mesh one 0."""
    cb = C[C_COSB]
    phi = np.zeros((N_SENS, N_Y))
    for offset, first in ((0, 0), (N_DOF, 5)):     # positions, then rates
        for i, half in enumerate((A1, A2, C1, C2)):
            phi[first + i, offset + half] = 1.0 / cb
        twist = first + 4                            # delta_6: u_b1 = +1, u_a1, u_c1 = -1
        phi[twist, offset + B1] = 1.0
        phi[twist, offset + A1] = -1.0
        phi[twist, offset + C1] = -1.0
    if C[C_N_STE] > 0.0 and C[C_SOURCE] != 0.0:
        _error_start_terms(S, C, U, phi)
    S[S_PHI:S_PHI + N_SENS * N_Y] = phi.ravel()


def _error_start_terms(S, C, U, phi) -> None:
    """Rotation mode with a transmission error: delta_i = d_i + e_i(phi_i) and the phase of
    meshes 1 and 3 moves with u_b1 = delta_6 (+ the rigid offset), so their gear halves'
    coordinates depend on delta_6 and their rates on delta_6 and its rate as well."""
    _, W = forces_at_state(S, C, U)
    w1, _ = phase_rates(S[S_Y:S_Y + N_Y], C, U)
    teeth_per_radius = C[C_ZB] * C[C_INV_RB]
    inv_cb = 1.0 / C[C_COSB]
    for i, half in ((0, A1), (2, C1)):
        phi[4, half] += inv_cb * W[W_ES, i] * teeth_per_radius
        phi[4, N_DOF + half] += inv_cb * W[W_ESS, i] * teeth_per_radius * w1
        phi[9, N_DOF + half] += inv_cb * W[W_ES, i] * teeth_per_radius


@njit(**JIT)
def fill_transition(S, C, W, O, at, at_f) -> None:
    """The vibration-state rows of the sensitivities into the outputs O: from slot `at` the
    transition matrix (N_X x N_X, row by row: d x_r / d x_c(0)), from `at_f` d x_r / d f_mesh;
    zeros with variational off (a state restored or reset from an instance that had it on
    must not show its matrix). W: the force evaluation at S (forces_at_state), for the
    transmission error's terms."""
    if C[C_VARIATIONAL] == 0.0:
        for k in range(N_X * N_X):
            O[at + k] = 0.0
        for k in range(N_X):
            O[at_f + k] = 0.0
        return
    cb = C[C_COSB]
    for c in range(N_SENS):
        base = S_PHI + c * N_Y
        for offset, first in ((0, 0), (N_DOF, 5)):
            col = (S[base + offset + A1] + S[base + offset + B1]) * cb
            rows = (col,
                    (S[base + offset + A2] + S[base + offset + B2]) * cb,
                    (S[base + offset + B1] + S[base + offset + C1]) * cb,
                    (S[base + offset + B2] + S[base + offset + C2]) * cb,
                    S[base + offset + B1] - S[base + offset + B2])
            for k in range(5):
                if c < N_X:
                    O[at + (first + k) * N_X + c] = rows[k]
                else:
                    O[at_f + first + k] = rows[k]
    if C[C_N_STE] > 0.0 and C[C_SOURCE] != 0.0:
        _error_output_terms(S, C, W, O, at)


@njit(inline="always", **JIT)
def _error_output_terms(S, C, W, O, at):
    """The outputs u[1..4], v[1..4] are d_i = delta_i - e_i(phi_i) and its rate; in rotation
    mode phi_i moves with the pinion half's u_b, so their rows lose e_i' (z_b/r_b) du_b/dx(0)
    and e_i'' (z_b/r_b) phi_i' du_b/dx(0) + e_i' (z_b/r_b) du_b'/dx(0). (Prescribed, e is a
    function of time alone: nothing to subtract.)"""
    teeth_per_radius = C[C_ZB] * C[C_INV_RB]
    for c in range(N_X):
        base = S_PHI + c * N_Y
        for i in range(N_MESH):
            z = PINION_HALF[i]
            du, dv = S[base + z], S[base + N_DOF + z]
            phase_rate = teeth_per_radius * S[S_Y + N_DOF + z]
            O[at + i * N_X + c] -= W[W_ES, i] * teeth_per_radius * du
            O[at + (5 + i) * N_X + c] -= (W[W_ESS, i] * teeth_per_radius * phase_rate * du
                                          + W[W_ES, i] * teeth_per_radius * dv)


@njit(inline="always", **JIT)
def _jacobian_terms(s, C, W, k_eff, k_phase):
    """Per mesh at a stage: the stiffness acting on d(delta) (k_i in contact, 0 separated)
    and, in rotation mode, dF_i/du of the pinion half through the mesh phase."""
    rotation = C[C_SOURCE] != 0.0
    teeth_per_radius = C[C_ZB] * C[C_INV_RB]
    for i in range(N_MESH):
        k_eff[i] = W[W_K, i] if s[i] != 0 else 0.0
        if rotation:
            k_phase[i] = W[W_KS, i] * teeth_per_radius * backlash(W[W_D, i], s[i], C[C_B + i])
        else:
            k_phase[i] = 0.0


@njit(inline="always", **JIT)
def _error_jacobian_terms(y, C, W, k_eff, k_phase, c_phase, f_force):
    """The transmission error's part of the Jacobian (see the module's docstring): in
    rotation mode added to k_phase (dF_i/du_b) with c_phase = dF_i/dv_b; prescribed, the
    explicit dF_i/df_mesh into f_force."""
    teeth_per_radius = C[C_ZB] * C[C_INV_RB]
    for i in range(N_MESH):
        if C[C_SOURCE] != 0.0:
            phase_rate = teeth_per_radius * y[N_DOF + PINION_HALF[i]]
            k_phase[i] += teeth_per_radius * (-k_eff[i] * W[W_ES, i]
                                              - C[C_CM + i] * W[W_ESS, i] * phase_rate)
            c_phase[i] = -C[C_CM + i] * W[W_ES, i] * teeth_per_radius
            f_force[i] = 0.0
        else:
            c_phase[i] = 0.0
            f_force[i] = -C[C_CM + i] * W[W_ES, i] * TWO_PI


@njit(inline="always", **JIT)
def _add_mesh_forces(KP, stage, v, C, F0, F1, F2, F3):
    """Add the accelerations of extra mesh forces F0..F3 to KP[stage, v + x]."""
    cb = C[C_COSB]
    KP[stage, v + A1] -= F0 * cb * C[C_INV_MASS + A1]
    KP[stage, v + A2] -= F1 * cb * C[C_INV_MASS + A2]
    KP[stage, v + B1] -= (F0 + F2) * cb * C[C_INV_MASS + B1]
    KP[stage, v + B2] -= (F1 + F3) * cb * C[C_INV_MASS + B2]
    KP[stage, v + C1] -= F2 * cb * C[C_INV_MASS + C1]
    KP[stage, v + C2] -= F3 * cb * C[C_INV_MASS + C2]


@njit(inline="always", **JIT)
def _linear_rhs(Z, at, C, k_eff, k_phase, KP, stage):
    """J z into KP[stage, at:at + 12] for z = Z[at:at + 12]: physics.rhs linearized (no
    loads, the forces' differentials). Offsets, not views (see _jit)."""
    cb = C[C_COSB]
    v = at + N_DOF
    d1 = (Z[at + A1] + Z[at + B1]) * cb
    d2 = (Z[at + A2] + Z[at + B2]) * cb
    d3 = (Z[at + B1] + Z[at + C1]) * cb
    d4 = (Z[at + B2] + Z[at + C2]) * cb
    r1 = (Z[v + A1] + Z[v + B1]) * cb
    r2 = (Z[v + A2] + Z[v + B2]) * cb
    r3 = (Z[v + B1] + Z[v + C1]) * cb
    r4 = (Z[v + B2] + Z[v + C2]) * cb
    F0 = k_eff[0] * d1 + C[C_CM] * r1 + k_phase[0] * Z[at + PINION_HALF[0]]
    F1 = k_eff[1] * d2 + C[C_CM + 1] * r2 + k_phase[1] * Z[at + PINION_HALF[1]]
    F2 = k_eff[2] * d3 + C[C_CM + 2] * r3 + k_phase[2] * Z[at + PINION_HALF[2]]
    F3 = k_eff[3] * d4 + C[C_CM + 3] * r4 + k_phase[3] * Z[at + PINION_HALF[3]]
    g1 = C[C_KU] * (Z[at + A1] - Z[at + A2]) + C[C_CU] * (Z[v + A1] - Z[v + A2])
    g2 = C[C_KU + 1] * (Z[at + B1] - Z[at + B2]) + C[C_CU + 1] * (Z[v + B1] - Z[v + B2])
    g3 = C[C_KU + 2] * (Z[at + C1] - Z[at + C2]) + C[C_CU + 2] * (Z[v + C1] - Z[v + C2])
    for x in range(N_DOF):
        KP[stage, at + x] = Z[v + x]
    KP[stage, v + A1] = (-F0 * cb - g1) * C[C_INV_MASS + A1]
    KP[stage, v + A2] = (g1 - F1 * cb) * C[C_INV_MASS + A2]
    KP[stage, v + B1] = (-(F0 + F2) * cb - g2) * C[C_INV_MASS + B1]
    KP[stage, v + B2] = (-(F1 + F3) * cb + g2) * C[C_INV_MASS + B2]
    KP[stage, v + C1] = (-F2 * cb - g3) * C[C_INV_MASS + C1]
    KP[stage, v + C2] = (g3 - F3 * cb) * C[C_INV_MASS + C2]


@njit(**JIT)
def sensitivity_step(y, y_new, K, s, C, U, phase0, w_phase, h, PH, PH_new, KP, ys, Z, W,
                     k_eff, k_phase, c_phase, f_force):
    """The sensitivities over the trial step of size h from y to y_new, whose stages are
    K[0..6] (rk.rk_step): PH_new (N_SENS rows of 12, flat) from PH, and the error estimate
    of the embedded formula in the norm of sensitivity_error(). The stage states again by
    the step's sums, their stiffnesses from mesh_forces (into the scratch W), the
    Dormand-Prince weights on J z (and -dy/dt / f_mesh for the f_mesh sensitivity in
    prescribed mode), and the transmission error's terms after (c_phase, f_force: scratch).
    Flat rows, so the stage sums run over 132 contiguous values."""
    with_error = C[C_N_STE] > 0.0
    prescribed = C[C_SOURCE] == 0.0
    inv_f = 1.0 / U[U_F_MESH] if prescribed and U[U_F_MESH] > 0.0 else 0.0
    n_all = N_SENS * N_Y
    f_at = F_COLUMN * N_Y
    for stage in range(N_STAGES + 1):
        if stage < N_STAGES:
            for n in range(N_Y):
                total = y[n]
                for j in range(stage):
                    total += (h * RK_A[stage, j]) * K[j, n]
                ys[n] = total
            for n in range(n_all):
                Z[n] = PH[n]
            for j in range(stage):
                a = h * RK_A[stage, j]
                for n in range(n_all):
                    Z[n] += a * KP[j, n]
            mesh_forces(ys, s, C, phase0 + w_phase * RK_C[stage] * h, w_phase, W)
        else:                                   # the last stage: at the step's end
            for n in range(n_all):
                total = PH[n]
                for j in range(N_STAGES):
                    total += (h * RK_B[j]) * KP[j, n]
                PH_new[n] = total
                Z[n] = total
            mesh_forces(y_new, s, C, phase0 + w_phase * h, w_phase, W)
        _jacobian_terms(s, C, W, k_eff, k_phase)
        if with_error:
            _error_jacobian_terms(ys if stage < N_STAGES else y_new, C, W, k_eff, k_phase,
                                  c_phase, f_force)
        for c in range(N_SENS):
            _linear_rhs(Z, c * N_Y, C, k_eff, k_phase, KP, stage)
        for n in range(N_Y):
            KP[stage, f_at + n] -= K[stage, n] * inv_f
        if with_error:
            for c in range(N_SENS):
                v = c * N_Y + N_DOF
                _add_mesh_forces(KP, stage, v, C, c_phase[0] * Z[v + PINION_HALF[0]],
                                 c_phase[1] * Z[v + PINION_HALF[1]],
                                 c_phase[2] * Z[v + PINION_HALF[2]],
                                 c_phase[3] * Z[v + PINION_HALF[3]])
            _add_mesh_forces(KP, stage, f_at + N_DOF, C, f_force[0], f_force[1], f_force[2],
                             f_force[3])
    return sensitivity_error(PH, PH_new, KP, h, C, Z)


@njit(inline="always", **JIT)
def _scaled(C, v, at, column, w_n):
    """Rows of a sensitivity made O(1): a rate column times omega_n, rate rows over it."""
    return v * (w_n if column >= 5 else 1.0) / (w_n if at >= N_DOF else 1.0)


@njit(**JIT)
def sensitivity_error(PH, PH_new, KP, h, C, E):
    """RMS norm of the embedded error estimate of the sensitivities to the start state
    (E: scratch), each made dimensionless (_scaled: a rate column times omega_n, its rate
    rows over omega_n, so every entry is O(1)) and held to rtol (1 + |entry|) on the
    relative displacements and rates, as the state's norm (rk.error_norm) holds the state.
    The f_mesh sensitivity is carried on those steps and not measured (it is driven by the
    state's own rate, which the state's norm controls); 0 beyond CONTROL_LIMIT."""
    n_x = N_X * N_Y
    for n in range(n_x):
        total = 0.0
        for j in range(N_STAGES + 1):
            total += (h * RK_E[j]) * KP[j, n]
        E[n] = total
    rtol, w_n, cb = C[C_RTOL], C[C_W_N], C[C_COSB]
    total = 0.0
    largest = 0.0
    for c in range(N_X):
        base = c * N_Y
        for offset in (0, N_DOF):
            for i in range(7):
                x, z = _RELATIVE_PAIRS[i]
                weight = cb if i < 4 else 1.0
                sign = 1.0 if i < 4 else -1.0
                e = weight * (E[base + offset + x] + sign * E[base + offset + z])
                p0 = weight * (PH[base + offset + x] + sign * PH[base + offset + z])
                p1 = weight * (PH_new[base + offset + x] + sign * PH_new[base + offset + z])
                size = max(abs(_scaled(C, p0, offset, c, w_n)),
                           abs(_scaled(C, p1, offset, c, w_n)))
                largest = max(largest, size)
                total += (_scaled(C, e, offset, c, w_n) / (rtol * (1.0 + size))) ** 2
    if not largest <= CONTROL_LIMIT:
        return 0.0
    return math.sqrt(total / (N_X * 14))
