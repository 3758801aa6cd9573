"""fill_outputs(): every docs/model.md §5 output from the state, by the slots of variables.py.

Port sign convention (docs/model.md §5): each shaft's positive sense is the one it turns in when a
positive input torque drives the train: w_in = theta_dot_b2, w_out1 = -theta_dot_a1,
w_out2 = -theta_dot_c1.
"""
import math

from numba import njit

from ._jit import JIT

from .layout import (A1, B2, C1, C_COSB, C_PITCH, C_RA, C_RB, C_RC, N_DOF, N_MESH, N_MODE, N_REL,
                     N_Y, O_BACK, O_CONTACT, O_F_MAX, O_F_MESH,
                     O_IMPACTS, O_K_MESH, O_KD, O_MEAN_U, O_MESH_FREQ, O_MESH_PHASE, O_MODE,
                     O_MODE_FRAC, O_P_IN,
                     O_P_MEAN_IN, O_P_MEAN_OUT1, O_P_MEAN_OUT2, O_P_MESH, O_P_OUT1, O_P_OUT2,
                     O_PHI_IN, O_PHI_OUT1, O_PHI_OUT2, O_RMS_U, O_SEP, O_STAT_TIME, O_U, O_V,
                     O_W_IN, O_W_OUT1, O_W_OUT2, S_PHASE, S_PITCHES, S_ST_BACK,
                     S_ST_D1, S_ST_D2, S_ST_FMAX, S_ST_IMP, S_ST_MODE, S_ST_REF, S_ST_SEP,
                     S_ST_TAU, S_ST_TIME, S_ST_W_IN, S_ST_W_OUT1, S_ST_W_OUT2, S_Y, U_TAU_IN,
                     U_F_MESH, U_TAU_L1, U_TAU_L2, C_SOURCE, C_ZB, C_PHI0, C_INV_RB,
                     O_STE_MESH, O_TRANSITION, O_TRANSITION_F, O_U_MIN, O_U_MAX, S_ST_DMIN,
                     S_ST_DMAX)
from .physics import (PINION_HALF, TWO_PI, W_D, W_DD, W_E, W_F, W_K, forces_at_state,
                      power_flow_mode)
from .variational import fill_transition


@njit(**JIT)
def fill_outputs(S, C, U, O):
    y = S[S_Y:S_Y + N_Y]
    s, W = forces_at_state(S, C, U)
    r_a, r_b, r_c = C[C_RA], C[C_RB], C[C_RC]
    turned = S[S_PITCHES] * C[C_PITCH]     # rigid-body displacement removed by rebasing

    O[O_W_IN] = y[N_DOF + B2] / r_b
    O[O_W_OUT1] = -y[N_DOF + A1] / r_a
    O[O_W_OUT2] = -y[N_DOF + C1] / r_c
    O[O_PHI_IN] = (y[B2] + turned) / r_b
    O[O_PHI_OUT1] = -(y[A1] - turned) / r_a
    O[O_PHI_OUT2] = -(y[C1] - turned) / r_c
    for i in range(N_MESH):
        O[O_F_MESH + i] = W[W_F, i]
        O[O_K_MESH + i] = W[W_K, i]
        O[O_CONTACT + i] = s[i]
        O[O_P_MESH + i] = W[W_F, i] * C[C_COSB] * y[N_DOF + PINION_HALF[i]]
        O[O_STE_MESH + i] = W[W_E, i]             # 0 without an error (scratch rows start 0)
    for i in range(N_REL):
        O[O_U + i] = W[W_D, i]
        O[O_V + i] = W[W_DD, i]
    O[O_MODE] = power_flow_mode(s[0], s[1], s[2], s[3])
    O[O_P_IN] = U[U_TAU_IN] * O[O_W_IN]
    O[O_P_OUT1] = U[U_TAU_L1] * O[O_W_OUT1]
    O[O_P_OUT2] = U[U_TAU_L2] * O[O_W_OUT2]
    _fill_mesh_phase(S, C, U, O)
    _fill_statistics(S, C, U, O, s, W)
    fill_transition(S, C, W, O, O_TRANSITION, O_TRANSITION_F)


@njit(**JIT)
def _fill_mesh_phase(S, C, U, O):
    """mesh_freq and mesh_phase[1..4] (docs/model.md §2, the two phase sources)."""
    y = S[S_Y:S_Y + N_Y]
    teeth_per_radius = C[C_ZB] * C[C_INV_RB]
    if C[C_SOURCE] == 0.0:
        O[O_MESH_FREQ] = U[U_F_MESH]
    else:
        O[O_MESH_FREQ] = teeth_per_radius * y[N_DOF + B2] / TWO_PI
    for i in range(N_MESH):
        if C[C_SOURCE] == 0.0:
            phase = S[S_PHASE] + C[C_PHI0 + i]
        else:   # u is rebased by whole pitches: z_b*theta_b moves by whole turns
            phase = teeth_per_radius * y[PINION_HALF[i]] + C[C_PHI0 + i]
        phase -= TWO_PI * math.floor(phase / TWO_PI)
        O[O_MESH_PHASE + i] = phase if phase < TWO_PI else 0.0   # round-off at 2 pi


@njit(**JIT)
def _fill_statistics(S, C, U, O, s, W):
    """Window statistics; an empty window reports the present instant."""
    T = S[S_ST_TIME]
    O[O_STAT_TIME] = T
    for i in range(N_REL):
        if T > 0.0:
            ref = S[S_ST_REF + i]
            m1 = S[S_ST_D1 + i] / T
            m2 = S[S_ST_D2 + i] / T
            O[O_MEAN_U + i] = ref + m1
            O[O_RMS_U + i] = math.sqrt(max(0.0, m2 + 2.0 * ref * m1 + ref * ref))
        else:
            O[O_MEAN_U + i] = W[W_D, i]
            O[O_RMS_U + i] = abs(W[W_D, i])
    tau_mean = S[S_ST_TAU] / T if T > 0.0 else U[U_TAU_IN]
    f_nom = tau_mean / (4.0 * C[C_RB] * C[C_COSB])
    for i in range(N_MESH):
        O[O_F_MAX + i] = S[S_ST_FMAX + i]
        O[O_KD + i] = S[S_ST_FMAX + i] / f_nom if f_nom != 0.0 else 0.0
        O[O_SEP + i] = S[S_ST_SEP + i] / T if T > 0.0 else (1.0 if s[i] == 0 else 0.0)
        O[O_BACK + i] = S[S_ST_BACK + i] / T if T > 0.0 else (1.0 if s[i] == -1 else 0.0)
        O[O_IMPACTS + i] = S[S_ST_IMP + i]
    for i in range(N_MESH):
        O[O_U_MIN + i] = S[S_ST_DMIN + i]
        O[O_U_MAX + i] = S[S_ST_DMAX + i]
    for m in range(N_MODE):
        O[O_MODE_FRAC + m] = S[S_ST_MODE + m] / T if T > 0.0 else 0.0
    if T > 0.0:
        O[O_P_MEAN_IN] = S[S_ST_W_IN] / T
        O[O_P_MEAN_OUT1] = S[S_ST_W_OUT1] / T
        O[O_P_MEAN_OUT2] = S[S_ST_W_OUT2] / T
    else:
        O[O_P_MEAN_IN] = O[O_P_IN]
        O[O_P_MEAN_OUT1] = O[O_P_OUT1]
        O[O_P_MEAN_OUT2] = O[O_P_OUT2]
    if T == 0.0:
        O[O_MODE_FRAC + int(O[O_MODE])] = 1.0
