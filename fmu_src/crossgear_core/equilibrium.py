"""Linear algebra of the train: mass and mean-stiffness matrices and the static equilibrium
start of docs/model.md §4.

The cross-connection is statically indeterminate (the pinion halves are joined by a
torsional coupling), so the static mesh forces come from solving K u = Q, not from a torque
split by hand.

The start (static_state, quasi_static_state) is plain floating-point arithmetic in a fixed
order: the stiffness matrix assembled mesh by mesh, the bordered 7 x 7 system solved by
Gaussian elimination with partial pivoting, every sum accumulated left to right. It was
numpy's (a matrix product and OpenBLAS's dgesv), whose last bits depend on the CPU's kernels
(fused multiply-adds, blocking) and which aborted processes when two threads solved at once;
the C core (fmu_src/native/c/equilibrium.c) performs these same operations, so both FMU
backends start from the same bits.
"""
import math

import numpy as np

from . import layout as L
from .constants import MESH_HALVES, TWIST_HALVES

# rigid-body mode: every mesh and coupling undeflected (a and c turn against b)
RIGID_MODE = np.array([1.0, 1.0, -1.0, -1.0, 1.0, 1.0])
_RIGID = tuple(float(x) for x in RIGID_MODE)
_N_SYS = L.N_DOF + 1
ACTIVE_SET_ITERATIONS = 16


def mesh_directions(C: np.ndarray) -> np.ndarray:
    """4x6 matrix N with delta_mesh = N u (cos(beta) included)."""
    N = np.zeros((L.N_MESH, L.N_DOF))
    for i, (x, y) in enumerate(MESH_HALVES):
        N[i, x] = N[i, y] = C[L.C_COSB]
    return N


def twist_directions() -> np.ndarray:
    """3x6 matrix T with delta_twist = T u."""
    T = np.zeros((L.N_TWIST, L.N_DOF))
    for j, (x, y) in enumerate(TWIST_HALVES):
        T[j, x], T[j, y] = 1.0, -1.0
    return T


def mass_matrix(C: np.ndarray) -> np.ndarray:
    return np.diag(C[L.C_MASS:L.C_MASS + L.N_DOF])


def stiffness_matrix(C: np.ndarray, in_contact=(True, True, True, True),
                     k_mesh: np.ndarray | None = None) -> np.ndarray:
    """Stiffness matrix with the given meshes in contact: mesh stiffnesses k_mesh, by default
    the mean ones."""
    N, T = mesh_directions(C), twist_directions()
    if k_mesh is None:
        k_mesh = C[L.C_K:L.C_K + L.N_MESH]
    k = k_mesh * np.asarray(in_contact, dtype=float)
    return N.T @ np.diag(k) @ N + T.T @ np.diag(C[L.C_KU:L.C_KU + L.N_TWIST]) @ T


def generalized_loads(C: np.ndarray, U: np.ndarray) -> np.ndarray:
    Q = np.zeros(L.N_DOF)
    Q[L.A1] = U[L.U_TAU_L1] / C[L.C_RA]
    Q[L.B2] = U[L.U_TAU_IN] / C[L.C_RB]
    Q[L.C1] = U[L.U_TAU_L2] / C[L.C_RC]
    return Q


def static_state(C: np.ndarray, U: np.ndarray, w_in_start: float):
    """y and contact modes of docs/model.md §4: static equilibrium under the start torques with the
    mean stiffness, rigid-body speed from w_in_start, u_b2 = 0 (start_state = 0)."""
    u, modes = _equilibrium(C, U, [float(C[L.C_K + i]) for i in range(L.N_MESH)])
    y = np.zeros(L.N_Y)
    y[:L.N_DOF] = u
    y[L.N_DOF:] = -RIGID_MODE * w_in_start * C[L.C_RB]
    return y, modes


PHASE_TOL = 1e-14      # rad: the start phases of the rotation mode, solved to round-off
PHASE_ITERATIONS = 50


def quasi_static_state(C: np.ndarray, U: np.ndarray, w_in_start: float, f_mesh: float):
    """y and contact modes of the quasi-static start (start_state = 1, docs/model.md §4).

    The start of static_state() puts the mean stiffness on teeth whose stiffness at phase 0 is
    k_mean*(1 + kappa): the first mesh periods then ring (20 % above the settled peak force
    at 300 rpm). Here each mesh gets its stiffness at its start phase, and the deflections
    move with it: differentiating K(phi) u = Q_rel + N^T diag(k) s b in time gives
    K u' = -N^T diag(dk/dt) f(delta), with u'_b2 = 0 like u_b2. What is left is the
    dynamic part of the response, of order (f_mesh / natural frequency)^2 of the stiffness
    modulation. In rotation mode the start phases depend on the deflections they produce
    (phi = z_b u_b / r_b + phi0): a fixed point, contracting by ~1e-4 per pass.
    """
    phase = _start_phases(C, [0.0] * L.N_DOF)
    for _ in range(PHASE_ITERATIONS):
        k, dk_dphi = _stiffness_at_phase(C, phase)
        u, modes = _equilibrium(C, U, k)
        new = _start_phases(C, u)
        change = 0.0
        for i in range(L.N_MESH):
            change = _py_max(change, abs(new[i] - phase[i]))
        phase = new
        if change <= PHASE_TOL:
            break
    else:
        raise np.linalg.LinAlgError("the start phases of the rotation mode do not converge")
    k, dk_dphi = _stiffness_at_phase(C, phase)
    rate = 2.0 * math.pi * f_mesh if C[L.C_SOURCE] == 0.0 else float(C[L.C_ZB]) * w_in_start
    cb = float(C[L.C_COSB])
    delta = _mesh_deltas(C, u)
    rhs = [0.0] * L.N_DOF
    for i, (x, z) in enumerate(MESH_HALVES):
        touching = 1.0 if modes[i] != 0 else 0.0
        f = delta[i] - float(modes[i]) * float(C[L.C_B + i]) if modes[i] != 0 else 0.0
        load = -(dk_dphi[i] * rate * touching * f)
        rhs[x] += cb * load
        rhs[z] += cb * load
    u_rate = _solve_constrained(_stiffness(C, modes, k), rhs)
    y = np.zeros(L.N_Y)
    y[:L.N_DOF] = u
    y[L.N_DOF:] = np.array(u_rate) - RIGID_MODE * w_in_start * C[L.C_RB]
    return y, modes


def given_state(C: np.ndarray, P: np.ndarray):
    """y, contact modes and the base phase of start_state = 2 (docs/model.md §4.1): the
    vibration state of the start_* parameters, placed on the rigid rotation.

    The five independent relative coordinates delta_1..4 and delta_6 fix the six absolute ones
    with u_b2 = 0 (delta_5 and delta_7 follow): u_b1 = delta_6, u_a1 = delta_1/cos(beta) -
    delta_6, u_a2 = delta_2/cos(beta), u_c1 = delta_3/cos(beta) - delta_6, u_c2 =
    delta_4/cos(beta); the rates likewise, plus the rigid-body speed of w_in_start. Each
    mesh's flank is that of its position (|delta| <= b: separated). In rotation mode the rigid
    offset is then moved so that z_b*u_b2/r_b = start_phase (a rigid rotation deflects
    nothing); in prescribed mode start_phase is the base phase itself.
    """
    cb = C[L.C_COSB]
    y = np.zeros(L.N_Y)
    for offset, mesh, twist in ((0, L.P_START_MESH, L.P_START_TWIST),
                                (L.N_DOF, L.P_START_MESH_RATE, L.P_START_TWIST_RATE)):
        d = [P[k] for k in mesh]
        d6 = P[twist]
        y[offset + L.A1] = d[0] / cb - d6
        y[offset + L.A2] = d[1] / cb
        y[offset + L.B1] = d6
        y[offset + L.B2] = 0.0
        y[offset + L.C1] = d[2] / cb - d6
        y[offset + L.C2] = d[3] / cb
    y[L.N_DOF:] -= RIGID_MODE * P[L.P_W_START] * C[L.C_RB]
    phase = P[L.P_START_PHASE] % (2.0 * np.pi)      # 2 pi itself is phase 0
    if C[L.C_SOURCE] != 0.0:
        # u_b2 = -s*RIGID[b2] = s: the rigid shift that puts the pinion at the start phase
        y[:L.N_DOF] -= RIGID_MODE * (phase * C[L.C_RB] / C[L.C_ZB])
        phase = 0.0
    delta = _mesh_deltas(C, y[:L.N_DOF])
    modes = np.array([_flank(delta[i], float(C[L.C_B + i])) for i in range(L.N_MESH)],
                     dtype=np.int64)
    return y, modes, phase


def stiffness_at_phase(C: np.ndarray, phase):
    """k_i(phi_i) = k_mean_i (1 + sum_j kappa_j cos(j phi_i + psi_j)) and dk_i/dphi."""
    k, dk = _stiffness_at_phase(C, [float(x) for x in phase])
    return np.array(k), np.array(dk)


def _stiffness_at_phase(C, phase):
    k, dk_dphi = [], []
    for i in range(L.N_MESH):
        total, slope = 0.0, 0.0
        for j in range(L.N_HARM):
            arg = phase[i] * float(j + 1) + float(C[L.C_PSI + j])
            total += float(C[L.C_KAPPA + j]) * math.cos(arg)
            slope += float(j + 1) * float(C[L.C_KAPPA + j]) * math.sin(arg)
        k.append(float(C[L.C_K + i]) * (1.0 + total))
        dk_dphi.append(-float(C[L.C_K + i]) * slope)
    return k, dk_dphi


def _start_phases(C: np.ndarray, u) -> list:
    """Mesh phases at the start: phi0 (prescribed, base phase 0) or z_b u_b / r_b + phi0."""
    phi0 = [float(C[L.C_PHI0 + i]) for i in range(L.N_MESH)]
    if C[L.C_SOURCE] == 0.0:
        return phi0
    pinion = (L.B1, L.B2, L.B1, L.B2)
    return [float(C[L.C_ZB]) / float(C[L.C_RB]) * float(u[pinion[i]]) + phi0[i]
            for i in range(L.N_MESH)]


def _py_max(a: float, b: float) -> float:
    return b if b > a else a


def _flank(delta: float, b: float) -> int:
    return 1 if delta > b else (-1 if delta < -b else 0)


def _mesh_deltas(C: np.ndarray, u) -> list:
    """delta_mesh = N u: cos(beta) times the sum over mesh i's two halves."""
    cb = float(C[L.C_COSB])
    return [cb * float(u[x]) + cb * float(u[z]) for x, z in MESH_HALVES]


def _stiffness(C: np.ndarray, modes, k_mesh) -> list:
    """K = N^T diag(k in contact) N + T^T diag(k_u) T, assembled mesh by mesh (rows of lists)."""
    K = [[0.0] * L.N_DOF for _ in range(L.N_DOF)]
    cb = float(C[L.C_COSB])
    for i, (x, z) in enumerate(MESH_HALVES):
        k = k_mesh[i] * (1.0 if modes[i] != 0 else 0.0)
        K[x][x] += cb * k * cb
        K[x][z] += cb * k * cb
        K[z][x] += cb * k * cb
        K[z][z] += cb * k * cb
    for j, (x, z) in enumerate(TWIST_HALVES):
        k = float(C[L.C_KU + j])
        K[x][x] += k
        K[x][z] -= k
        K[z][x] -= k
        K[z][z] += k
    return K


def _equilibrium(C: np.ndarray, U: np.ndarray, k_mesh):
    """Static deflections u (u_b2 = 0) and contact modes under the start torques with mesh
    stiffnesses k_mesh.

    If the torques do not balance, the rigid-body mode accelerates; the deflections are then
    those of equilibrium in the accelerating frame (d'Alembert). The flank of each mesh is
    found by an active-set iteration: start on the drive flank (back flank for a negative
    input torque), move a mesh whose deflection contradicts its flank, repeat.
    """
    Q = [0.0] * L.N_DOF
    Q[L.A1] = float(U[L.U_TAU_L1]) / float(C[L.C_RA])
    Q[L.B2] = float(U[L.U_TAU_IN]) / float(C[L.C_RB])
    Q[L.C1] = float(U[L.U_TAU_L2]) / float(C[L.C_RC])
    m = [float(C[L.C_MASS + x]) for x in range(L.N_DOF)]
    n_Q, n_M_n = 0.0, 0.0
    for x in range(L.N_DOF):
        n_Q += _RIGID[x] * Q[x]
        n_M_n += _RIGID[x] * m[x] * _RIGID[x]
    accel = n_Q / n_M_n
    Q_rel = [Q[x] - accel * (m[x] * _RIGID[x]) for x in range(L.N_DOF)]
    cb = float(C[L.C_COSB])
    b = [float(C[L.C_B + i]) for i in range(L.N_MESH)]
    modes = [-1 if U[L.U_TAU_IN] < 0 else 1] * L.N_MESH
    for _ in range(ACTIVE_SET_ITERATIONS):
        rhs = list(Q_rel)
        for i, (x, z) in enumerate(MESH_HALVES):
            f = k_mesh[i] * (1.0 if modes[i] != 0 else 0.0) * float(modes[i]) * b[i]
            rhs[x] += cb * f
            rhs[z] += cb * f
        u = _solve_constrained(_stiffness(C, modes, k_mesh), rhs)
        delta = _mesh_deltas(C, u)
        consistent = []
        for i in range(L.N_MESH):
            # a mesh exactly at its boundary (zero torque: teeth just touching) keeps its flank
            touching = modes[i] != 0 and \
                abs(abs(delta[i]) - b[i]) <= 1e-12 * _py_max(b[i], 1e-9)
            consistent.append(modes[i] if touching else _flank(delta[i], b[i]))
        if consistent == modes:
            break
        modes = consistent
    return u, np.array(modes, dtype=np.int64)


def _solve_constrained(K: list, rhs: list) -> list:
    """K u = rhs with u_b2 = 0 (one row and column more carry the constraint), by Gaussian
    elimination with partial pivoting (the first of equal pivots); LinAlgError if the system
    is singular (a gear held by no mesh) or the solution not finite."""
    n = L.N_DOF
    A = [list(row) + [0.0] for row in K] + [[0.0] * _N_SYS]
    x_rhs = list(rhs) + [0.0]
    A[n][L.B2] = A[L.B2][n] = 1.0
    for j in range(_N_SYS):
        p = j
        for i in range(j + 1, _N_SYS):
            if abs(A[i][j]) > abs(A[p][j]):
                p = i
        if A[p][j] == 0.0:
            raise np.linalg.LinAlgError("Singular matrix")
        if p != j:
            A[j], A[p] = A[p], A[j]
            x_rhs[j], x_rhs[p] = x_rhs[p], x_rhs[j]
        for i in range(j + 1, _N_SYS):
            f = A[i][j] / A[j][j]
            row, pivot = A[i], A[j]
            for k in range(j, _N_SYS):
                row[k] -= f * pivot[k]
            x_rhs[i] -= f * x_rhs[j]
    x = [0.0] * _N_SYS
    for i in range(_N_SYS - 1, -1, -1):
        total = x_rhs[i]
        for k in range(i + 1, _N_SYS):
            total -= A[i][k] * x[k]
        x[i] = total / A[i][i]
    if not all(math.isfinite(v) for v in x[:n]):
        raise np.linalg.LinAlgError("the start equilibrium is not finite")
    return x[:n]


def static_mesh_forces(C: np.ndarray, U: np.ndarray) -> np.ndarray:
    """Normal mesh forces of the static state (with mean stiffness)."""
    y, modes = static_state(C, U, 0.0)
    delta = mesh_directions(C) @ y[:L.N_DOF]
    b = C[L.C_B:L.C_B + L.N_MESH]
    return C[L.C_K:L.C_K + L.N_MESH] * np.where(modes != 0, delta - modes * b, 0.0)


def energy(C: np.ndarray, y: np.ndarray, modes, k_now: np.ndarray) -> float:
    """Kinetic plus strain energy at state y with the present mesh stiffnesses k_now."""
    m = C[L.C_MASS:L.C_MASS + L.N_DOF]
    kinetic = 0.5 * np.sum(m * y[L.N_DOF:] ** 2)
    delta = mesh_directions(C) @ y[:L.N_DOF]
    b = C[L.C_B:L.C_B + L.N_MESH]
    f = np.where(np.asarray(modes) != 0, delta - np.asarray(modes) * b, 0.0)
    twist = twist_directions() @ y[:L.N_DOF]
    strain = (0.5 * np.sum(k_now * f ** 2)
              + 0.5 * np.sum(C[L.C_KU:L.C_KU + L.N_TWIST] * twist ** 2))
    return float(kinetic + strain)
