"""Constants derived once from the parameters: equivalent masses, damping, pitch, tolerances.

Cross-parameter rules that no single range can express are checked here, with messages that
name the parameters involved.
"""
import math

import numpy as np

from . import layout as L
from . import variables as V

# Halves of each mesh and coupling (indices into u = [a1, a2, b1, b2, c1, c2]).
MESH_HALVES = ((L.A1, L.B1), (L.A2, L.B2), (L.B1, L.C1), (L.B2, L.C2))
TWIST_HALVES = ((L.A1, L.A2), (L.B1, L.B2), (L.C1, L.C2))


def _reduced_mass(m, pair):
    x, y = pair
    return m[x] * m[y] / (m[x] + m[y])


def _check_base_pitch(P: np.ndarray, r) -> None:
    problem = V.base_pitch_mismatch(P[L.P_Z_A], P[L.P_Z_B], P[L.P_Z_C], *r)
    if problem:
        raise ValueError(problem)


def derive_constants(P: np.ndarray) -> np.ndarray:
    """C array (layout.py) from the parameter array P; ValueError on inconsistent values."""
    kappa = P[list(L.P_KAPPA)]
    if kappa.sum() >= 1.0:
        raise ValueError(f"kappa[1..5] sum to {kappa.sum():g}: the mesh stiffness "
                         "k_mean*(1 + sum kappa_j cos(...)) would reach zero; allowed sum < 1")
    r = (P[L.P_R_A], P[L.P_R_B], P[L.P_R_C])
    _check_base_pitch(P, r)
    radius_of_half = (r[0], r[0], r[1], r[1], r[2], r[2])
    C = np.zeros(L.N_C)
    m = np.array([P[j] / radius_of_half[x] ** 2 for x, j in enumerate(L.P_J)])
    C[L.C_MASS:L.C_MASS + L.N_DOF] = m
    C[L.C_INV_MASS:L.C_INV_MASS + L.N_DOF] = 1.0 / m
    C[L.C_COSB] = math.cos(P[L.P_BETA])
    zeta_m, zeta_t = P[L.P_ZETA_MESH], P[L.P_ZETA_TWIST]
    for i, pair in enumerate(MESH_HALVES):
        k = P[L.P_K_MEAN[i]]
        C[L.C_K + i] = k
        C[L.C_CM + i] = 2.0 * zeta_m * math.sqrt(k * _reduced_mass(m, pair))
        C[L.C_B + i] = P[L.P_B[i]]
        C[L.C_PHI0 + i] = P[L.P_PHI0[i]]
    for j, pair in enumerate(TWIST_HALVES):
        k = P[L.P_K_TWIST[j]]
        C[L.C_KU + j] = k
        C[L.C_CU + j] = 2.0 * zeta_t * math.sqrt(k * _reduced_mass(m, pair))
    C[L.C_KAPPA:L.C_KAPPA + L.N_HARM] = kappa
    psi = P[list(L.P_PSI)]
    C[L.C_PSI:L.C_PSI + L.N_HARM] = psi
    C[L.C_COS_PSI:L.C_COS_PSI + L.N_HARM] = np.cos(psi)
    C[L.C_SIN_PSI:L.C_SIN_PSI + L.N_HARM] = np.sin(psi)
    phi0 = C[L.C_PHI0:L.C_PHI0 + L.N_MESH]
    C[L.C_COS_PHI0:L.C_COS_PHI0 + L.N_MESH] = np.cos(phi0)
    C[L.C_SIN_PHI0:L.C_SIN_PHI0 + L.N_MESH] = np.sin(phi0)
    nonzero = np.nonzero(kappa)[0]
    C[L.C_N_HARM] = 0 if len(nonzero) == 0 else nonzero[-1] + 1
    C[L.C_RA], C[L.C_RB], C[L.C_RC] = r
    C[L.C_INV_RA], C[L.C_INV_RB], C[L.C_INV_RC] = (1.0 / x for x in r)
    C[L.C_ZB] = P[L.P_Z_B]
    C[L.C_SOURCE] = P[L.P_SOURCE]
    C[L.C_PITCH] = 2.0 * math.pi * r[1] / P[L.P_Z_B]
    w_n = math.sqrt(C[L.C_K] / _reduced_mass(m, MESH_HALVES[0]))
    C[L.C_W_N] = w_n
    C[L.C_RTOL] = P[L.P_RTOL]
    C[L.C_ATOL] = P[L.P_ATOL]
    C[L.C_ATOL_V] = P[L.P_ATOL] * w_n
    C[L.C_VARIATIONAL] = 1.0 if P[L.P_VARIATIONAL] != 0.0 else 0.0
    ste = P[list(L.P_STE)]
    C[L.C_STE:L.C_STE + L.N_HARM] = ste
    chi = P[list(L.P_STE_PHASE)]
    C[L.C_STE_PHASE:L.C_STE_PHASE + L.N_HARM] = chi
    C[L.C_COS_STE:L.C_COS_STE + L.N_HARM] = [math.cos(x) for x in chi]   # libm's, as the
    C[L.C_SIN_STE:L.C_SIN_STE + L.N_HARM] = [math.sin(x) for x in chi]   # C core's
    nonzero = np.nonzero(ste)[0]
    C[L.C_N_STE] = 0 if len(nonzero) == 0 else nonzero[-1] + 1
    return C
