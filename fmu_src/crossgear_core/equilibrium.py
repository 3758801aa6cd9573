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
    mean stiffness, rigid-body speed from w_in_start, u_b2 = 0 (start_state = 0).

    With a transmission error (docs/model.md §2.9) the meshes' deflections d = delta - e are
    the static ones, e at the start phases (in rotation mode those move with the deflections
    they produce: the fixed point of quasi_static_state); the train is at rest, so the
    dampers see d' = -e'."""
    k_mean = [float(C[L.C_K + i]) for i in range(L.N_MESH)]
    if _has_error(C):
        u, modes, _ = _equilibrium_at_start_phases(C, U, lambda phase: k_mean)
    else:
        u, modes = _equilibrium(C, U, k_mean)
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
    u, modes, phase = _equilibrium_at_start_phases(
        C, U, lambda phase: _stiffness_at_phase(C, phase)[0])
    k, dk_dphi = _stiffness_at_phase(C, phase)
    rate = 2.0 * math.pi * f_mesh if C[L.C_SOURCE] == 0.0 else float(C[L.C_ZB]) * w_in_start
    cb = float(C[L.C_COSB])
    delta = _mesh_deltas(C, u)
    with_error = _has_error(C)
    if with_error:       # K u' = -N^T diag(dk/dt) f + N^T diag(k) e' (in contact)
        e, de_dphi, _ = _error_at_phase(C, phase)
        delta = [delta[i] - e[i] for i in range(L.N_MESH)]
    rhs = [0.0] * L.N_DOF
    for i, (x, z) in enumerate(MESH_HALVES):
        touching = 1.0 if modes[i] != 0 else 0.0
        f = delta[i] - float(modes[i]) * float(C[L.C_B + i]) if modes[i] != 0 else 0.0
        load = -(dk_dphi[i] * rate * touching * f)
        if with_error:
            load += k[i] * touching * de_dphi[i] * rate
        rhs[x] += cb * load
        rhs[z] += cb * load
    u_rate = _solve_constrained(_stiffness(C, modes, k), rhs)
    y = np.zeros(L.N_Y)
    y[:L.N_DOF] = u
    y[L.N_DOF:] = np.array(u_rate) - RIGID_MODE * w_in_start * C[L.C_RB]
    return y, modes


def _equilibrium_at_start_phases(C: np.ndarray, U: np.ndarray, stiffness):
    """(u, modes, phases): _equilibrium() with the stiffness (stiffness(phases)) and the
    transmission error at the meshes' start phases; in rotation mode those depend on the
    deflections they produce (phi = z_b u_b / r_b + phi0): a fixed point, contracting by
    ~1e-4 per pass."""
    with_error = _has_error(C)
    phase = _start_phases(C, [0.0] * L.N_DOF)
    for _ in range(PHASE_ITERATIONS):
        k = stiffness(phase)
        if with_error:
            u, modes = _equilibrium(C, U, k, _error_at_phase(C, phase)[0])
        else:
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
    return u, modes, phase


def given_state(C: np.ndarray, P: np.ndarray, f_mesh: float):
    """y, contact modes and the base phase of start_state = 2 (docs/model.md §4.1): the
    vibration state of the start_* parameters, placed on the rigid rotation.

    The five independent relative coordinates delta_1..4 and delta_6 fix the six absolute ones
    with u_b2 = 0 (delta_5 and delta_7 follow): u_b1 = delta_6, u_a1 = delta_1/cos(beta) -
    delta_6, u_a2 = delta_2/cos(beta), u_c1 = delta_3/cos(beta) - delta_6, u_c2 =
    delta_4/cos(beta); the rates likewise, plus the rigid-body speed of w_in_start. Each
    mesh's flank is that of its given deflection start_mesh (_given_flank). In rotation mode
    the rigid offset is then moved so that z_b*u_b2/r_b = start_phase (a rigid rotation deflects
    nothing); in prescribed mode start_phase is the base phase itself. With a transmission
    error the start_mesh values are the deflections d = delta - e (the outputs u[1..4]), and
    their rates those of d: delta = d + e at the start phases, delta' = d' + e' phi'.
    """
    y, phase = _given_coordinates(C, P, [[P[k] for k in L.P_START_MESH],
                                         [P[k] for k in L.P_START_MESH_RATE]])
    if _has_error(C):
        # the pinion halves' coordinates do not depend on the meshes': their phases, and so
        # e, come from the first placement
        pinion_phase = (phase, phase) if C[L.C_SOURCE] == 0.0 else tuple(
            float(C[L.C_ZB]) / float(C[L.C_RB]) * float(y[x]) for x in (L.B1, L.B2))
        rate = ((2.0 * math.pi * f_mesh,) * 2 if C[L.C_SOURCE] == 0.0 else tuple(
            float(C[L.C_ZB]) / float(C[L.C_RB]) * float(y[L.N_DOF + x]) for x in (L.B1, L.B2)))
        mesh_phase = [pinion_phase[i % 2] + float(C[L.C_PHI0 + i]) for i in range(L.N_MESH)]
        e, de_dphi, _ = _error_at_phase(C, mesh_phase)
        d = [P[k] + e[i] for i, k in enumerate(L.P_START_MESH)]
        d_rate = [P[k] + de_dphi[i] * rate[i % 2] for i, k in enumerate(L.P_START_MESH_RATE)]
        y, phase = _given_coordinates(C, P, [d, d_rate])
    modes = np.array([_given_flank(P[k], float(C[L.C_B + i]))
                      for i, k in enumerate(L.P_START_MESH)], dtype=np.int64)
    return y, modes, phase


def _given_flank(d: float, b: float) -> int:
    """The flank of a given start deflection d: separated only strictly inside the backlash
    (|d| < b), so teeth given exactly touching start in contact (drive flank at d = b, back at
    d = -b; at b = 0, d = 0 on the drive flank, the side the input torque loads). The force
    is zero there on either reading (docs/model.md §2), but a mesh read as separated would
    move force-free through the hysteresis band before its first contact event. Read from
    the parameter itself, not the deflection recomputed from the placed coordinates, whose
    last bit can fall either side of b."""
    return 1 if d >= b else (-1 if d <= -b else 0)


def _given_coordinates(C: np.ndarray, P: np.ndarray, meshes):
    """(y, base phase) of given_state() with the meshes' relative displacements and rates
    meshes[0], meshes[1]."""
    cb = C[L.C_COSB]
    y = np.zeros(L.N_Y)
    for offset, d, twist in ((0, meshes[0], L.P_START_TWIST),
                             (L.N_DOF, meshes[1], L.P_START_TWIST_RATE)):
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
    return y, phase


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


def _has_error(C: np.ndarray) -> bool:
    return C[L.C_N_STE] > 0.0


def _error_at_phase(C, phase):
    """e_i(phi_i) = sum_j ste_j cos(j phi_i + chi_j) and its first and second phase
    derivatives (docs/model.md §2.9), as lists."""
    e, de, d2e = [], [], []
    for i in range(L.N_MESH):
        value, slope, curvature = 0.0, 0.0, 0.0
        for j in range(L.N_HARM):
            arg = phase[i] * float(j + 1) + float(C[L.C_STE_PHASE + j])
            amplitude = float(C[L.C_STE + j])
            value += amplitude * math.cos(arg)
            slope -= float(j + 1) * amplitude * math.sin(arg)
            curvature -= float(j + 1) * float(j + 1) * amplitude * math.cos(arg)
        e.append(value)
        de.append(slope)
        d2e.append(curvature)
    return e, de, d2e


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


def _equilibrium(C: np.ndarray, U: np.ndarray, k_mesh, error=None):
    """Static deflections u (u_b2 = 0) and contact modes under the start torques with mesh
    stiffnesses k_mesh, and the meshes' transmission errors `error` (None: none; then the
    meshes' deflections are delta - error, the force k (delta - error - s b)).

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
            shift = float(modes[i]) * b[i]
            if error is not None:
                shift += error[i]
            f = k_mesh[i] * (1.0 if modes[i] != 0 else 0.0) * shift
            rhs[x] += cb * f
            rhs[z] += cb * f
        u = _solve_constrained(_stiffness(C, modes, k_mesh), rhs)
        delta = _mesh_deltas(C, u)
        if error is not None:
            delta = [delta[i] - error[i] for i in range(L.N_MESH)]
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
    """Normal mesh forces of the static state (with mean stiffness; the transmission error
    at the start phases)."""
    y, modes = static_state(C, U, 0.0)
    delta = mesh_directions(C) @ y[:L.N_DOF]
    if _has_error(C):
        delta = delta - np.array(_error_at_phase(C, _start_phases(C, y[:L.N_DOF]))[0])
    b = C[L.C_B:L.C_B + L.N_MESH]
    return C[L.C_K:L.C_K + L.N_MESH] * np.where(modes != 0, delta - modes * b, 0.0)


def energy(C: np.ndarray, y: np.ndarray, modes, k_now: np.ndarray, error=None) -> float:
    """Kinetic plus strain energy at state y with the present mesh stiffnesses k_now and the
    meshes' transmission errors `error` now (the springs then hold d = delta - e)."""
    m = C[L.C_MASS:L.C_MASS + L.N_DOF]
    kinetic = 0.5 * np.sum(m * y[L.N_DOF:] ** 2)
    delta = mesh_directions(C) @ y[:L.N_DOF]
    if error is not None:
        delta = delta - np.asarray(error)
    b = C[L.C_B:L.C_B + L.N_MESH]
    f = np.where(np.asarray(modes) != 0, delta - np.asarray(modes) * b, 0.0)
    twist = twist_directions() @ y[:L.N_DOF]
    strain = (0.5 * np.sum(k_now * f ** 2)
              + 0.5 * np.sum(C[L.C_KU:L.C_KU + L.N_TWIST] * twist ** 2))
    return float(kinetic + strain)
