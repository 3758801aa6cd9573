"""The reduced equations: five relative coordinates, rigid-body mode eliminated (docs/model.md §2, §6).

Absolute coordinates u = (u_a1, u_a2, u_b1, u_b2, u_c1, u_c2) [m], relative displacements
delta = D u (7 of them), equations M u'' + D^T F = Q. D has rank 5; its null space is the
rigid-body mode n = (1, 1, -1, -1, 1, 1). Independent coordinates q = (delta1..4, delta6);
the other two follow from

    delta5 = (delta1 - delta2)/cos(beta) - delta6,   delta7 = (delta3 - delta4)/cos(beta) - delta6,

so delta = E q. With u = T (q, s), s the rigid coordinate, the projected equations are

    [M_qq M_qs; M_sq M_ss] (q'', s'') + (E^T F, 0) = T^T Q        (D T = [E, 0])

and eliminating s'' by its own (cyclic) equation leaves the Schur complement

    M_red q'' + E^T F(delta, delta') = Q_red,
    M_red = M_qq - M_qs M_sq / M_ss,   Q_red = Q_q - M_qs Q_s / M_ss.

Normalisation (docs/model.md §6): tau = omega_n t, x = q / b_c, omega_n = sqrt(k_mean1 / m_e1).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .parameters import B_C, N_MESH, GearTrain, Torques

RIGID_MODE = np.array([1.0, 1.0, -1.0, -1.0, 1.0, 1.0])
INDEPENDENT = (0, 1, 2, 3, 5)      # delta1..4 and delta6 are the coordinates q
MESH_HALVES = ((0, 2), (1, 3), (2, 4), (3, 5))   # a1-b1, a2-b2, b1-c1, b2-c2
TWIST_HALVES = ((0, 1), (2, 3), (4, 5))          # a1-a2, b1-b2, c1-c2


def relative_map(beta: float) -> np.ndarray:
    """D (7 x 6): delta = D u."""
    c = np.cos(beta)
    d = np.zeros((7, 6))
    for i, (x, y) in enumerate(MESH_HALVES):
        d[i, x] = d[i, y] = c
    for j, (x, y) in enumerate(TWIST_HALVES):
        d[N_MESH + j, x], d[N_MESH + j, y] = 1.0, -1.0
    return d


def coordinate_map(beta: float) -> np.ndarray:
    """E (7 x 5): delta = E q, the two compatibility conditions written out."""
    c = np.cos(beta)
    e = np.zeros((7, 5))
    e[:4, :4] = np.eye(4)
    e[5, 4] = 1.0
    e[4] = [1 / c, -1 / c, 0.0, 0.0, -1.0]
    e[6] = [0.0, 0.0, 1 / c, -1 / c, -1.0]
    return e


def equivalent_masses(train: GearTrain) -> np.ndarray:
    return train.inertia / train.radius ** 2


def pair_masses(m: np.ndarray, pairs) -> np.ndarray:
    return np.array([m[x] * m[y] / (m[x] + m[y]) for x, y in pairs])


def generalized_forces(train: GearTrain, torques: Torques) -> np.ndarray:
    q = np.zeros(6)
    q[0] = torques.tau_load1 / train.radius[0]
    q[3] = torques.tau_in / train.radius[3]
    q[4] = torques.tau_load2 / train.radius[4]
    return q


def absolute_transform(train: GearTrain) -> np.ndarray:
    """T (6 x 6): u = T (q, s), s the rigid coordinate s = n^T M u / n^T M n."""
    m = equivalent_masses(train)
    rows = relative_map(train.beta)[list(INDEPENDENT)]
    s_row = RIGID_MODE * m / (RIGID_MODE @ (m * RIGID_MODE))
    return np.linalg.inv(np.vstack([rows, s_row]))


@dataclass(frozen=True)
class ReducedModel:
    """Reduced equations in SI and their normalised coefficients."""
    E: np.ndarray            # (7, 5) delta = E q
    M: np.ndarray            # (5, 5) M_red [kg]
    stiffness: np.ndarray    # (7,) k_mean 1..4, k_twist 1..3 [N/m]
    damping: np.ndarray      # (7,) c_1..4, c_u1..3 [N.s/m]
    load: np.ndarray         # (5,) Q_red [N]
    omega_n: float           # rad/s
    k_norm: np.ndarray       # (5, 7) M^-1 E^T diag(stiffness) / omega_n^2
    c_norm: np.ndarray       # (5, 7) M^-1 E^T diag(damping) / omega_n
    load_norm: np.ndarray    # (5,)  M^-1 Q_red / (b_c omega_n^2)
    backlash_norm: np.ndarray  # (4,) b_i / b_c

    @property
    def K(self) -> np.ndarray:
        """Mean stiffness matrix of the reduced coordinates, all meshes in contact."""
        return self.E.T @ (self.stiffness[:, None] * self.E)


def reduce(train: GearTrain, torques: Torques) -> ReducedModel:
    m = equivalent_masses(train)
    t = absolute_transform(train)
    m_t = t.T @ (m[:, None] * t)
    q_t = t.T @ generalized_forces(train, torques)
    m_red = m_t[:5, :5] - np.outer(m_t[:5, 5], m_t[5, :5]) / m_t[5, 5]
    load = q_t[:5] - m_t[:5, 5] * q_t[5] / m_t[5, 5]
    stiffness = np.concatenate([train.k_mean, train.k_twist])
    pair_m = np.concatenate([pair_masses(m, MESH_HALVES), pair_masses(m, TWIST_HALVES)])
    zeta = np.array([train.zeta_mesh] * 4 + [train.zeta_twist] * 3)
    damping = 2.0 * zeta * np.sqrt(stiffness * pair_m)
    omega_n = float(np.sqrt(train.k_mean[0] / pair_m[0]))
    e = coordinate_map(train.beta)
    m_inv_et = np.linalg.solve(m_red, e.T)
    return ReducedModel(
        E=e, M=m_red, stiffness=stiffness, damping=damping, load=load, omega_n=omega_n,
        k_norm=m_inv_et * stiffness / omega_n ** 2,
        c_norm=m_inv_et * damping / omega_n,
        load_norm=np.linalg.solve(m_red, load) / (B_C * omega_n ** 2),
        backlash_norm=train.backlash / B_C,
    )
