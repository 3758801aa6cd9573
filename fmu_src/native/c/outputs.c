/* Every docs/model.md §5 output from the state: outputs.py, operation for operation (core.h).
 * Port signs (docs/model.md §5.1): w_in = theta_dot_b2, w_out1 = -theta_dot_a1,
 * w_out2 = -theta_dot_c1. */
#include <math.h>

#include "core.h"

static void fill_mesh_phase(const double *S, const double *C, const double *U, double *O)
{
    const double *y = S + S_Y;
    double teeth_per_radius = C[C_ZB] * C[C_INV_RB];
    if (C[C_SOURCE] == 0.0)
        O[O_MESH_FREQ] = U[U_F_MESH];
    else
        O[O_MESH_FREQ] = teeth_per_radius * y[N_DOF + B2] / TWO_PI;
    for (int i = 0; i < N_MESH; i++) {
        double phase;
        if (C[C_SOURCE] == 0.0)
            phase = S[S_PHASE] + C[C_PHI0 + i];
        else
            phase = teeth_per_radius * y[PINION_HALF[i]] + C[C_PHI0 + i];
        phase -= TWO_PI * floor(phase / TWO_PI);
        O[O_MESH_PHASE + i] = phase < TWO_PI ? phase : 0.0;
    }
}

static void fill_statistics(const double *S, const double *C, const double *U, double *O,
                            const int64_t *s, const double *W)
{
    double T = S[S_ST_TIME];
    O[O_STAT_TIME] = T;
    for (int i = 0; i < N_REL; i++) {
        if (T > 0.0) {
            double ref = S[S_ST_REF + i];
            double m1 = S[S_ST_D1 + i] / T;
            double m2 = S[S_ST_D2 + i] / T;
            O[O_MEAN_U + i] = ref + m1;
            O[O_RMS_U + i] = sqrt(py_max(0.0, m2 + 2.0 * ref * m1 + ref * ref));
        } else {
            O[O_MEAN_U + i] = W[IDX(W_D, i, N_REL)];
            O[O_RMS_U + i] = fabs(W[IDX(W_D, i, N_REL)]);
        }
    }
    double tau_mean = T > 0.0 ? S[S_ST_TAU] / T : U[U_TAU_IN];
    double f_nom = tau_mean / (4.0 * C[C_RB] * C[C_COSB]);
    for (int i = 0; i < N_MESH; i++) {
        O[O_F_MAX + i] = S[S_ST_FMAX + i];
        O[O_KD + i] = f_nom != 0.0 ? S[S_ST_FMAX + i] / f_nom : 0.0;
        O[O_SEP + i] = T > 0.0 ? S[S_ST_SEP + i] / T : (s[i] == 0 ? 1.0 : 0.0);
        O[O_BACK + i] = T > 0.0 ? S[S_ST_BACK + i] / T : (s[i] == -1 ? 1.0 : 0.0);
        O[O_IMPACTS + i] = S[S_ST_IMP + i];
    }
    for (int i = 0; i < N_MESH; i++) {
        O[O_U_MIN + i] = S[S_ST_DMIN + i];
        O[O_U_MAX + i] = S[S_ST_DMAX + i];
    }
    for (int m = 0; m < N_MODE; m++)
        O[O_MODE_FRAC + m] = T > 0.0 ? S[S_ST_MODE + m] / T : 0.0;
    if (T > 0.0) {
        O[O_P_MEAN_IN] = S[S_ST_W_IN] / T;
        O[O_P_MEAN_OUT1] = S[S_ST_W_OUT1] / T;
        O[O_P_MEAN_OUT2] = S[S_ST_W_OUT2] / T;
    } else {
        O[O_P_MEAN_IN] = O[O_P_IN];
        O[O_P_MEAN_OUT1] = O[O_P_OUT1];
        O[O_P_MEAN_OUT2] = O[O_P_OUT2];
    }
    if (T == 0.0)
        O[O_MODE_FRAC + (int)O[O_MODE]] = 1.0;
}

void fill_outputs(const double *S, const double *C, const double *U, double *O)
{
    const double *y = S + S_Y;
    int64_t s[N_MESH];
    double W[N_W * N_REL];
    forces_at_state(S, C, U, s, W);
    double r_a = C[C_RA], r_b = C[C_RB], r_c = C[C_RC];
    double turned = S[S_PITCHES] * C[C_PITCH];

    O[O_W_IN] = y[N_DOF + B2] / r_b;
    O[O_W_OUT1] = -y[N_DOF + A1] / r_a;
    O[O_W_OUT2] = -y[N_DOF + C1] / r_c;
    O[O_PHI_IN] = (y[B2] + turned) / r_b;
    O[O_PHI_OUT1] = -(y[A1] - turned) / r_a;
    O[O_PHI_OUT2] = -(y[C1] - turned) / r_c;
    for (int i = 0; i < N_MESH; i++) {
        O[O_F_MESH + i] = W[IDX(W_F, i, N_REL)];
        O[O_K_MESH + i] = W[IDX(W_K, i, N_REL)];
        O[O_CONTACT + i] = (double)s[i];
        O[O_P_MESH + i] = W[IDX(W_F, i, N_REL)] * C[C_COSB] * y[N_DOF + PINION_HALF[i]];
        O[O_STE_MESH + i] = W[IDX(W_E, i, N_REL)];   /* 0 without an error */
    }
    for (int i = 0; i < N_REL; i++) {
        O[O_U + i] = W[IDX(W_D, i, N_REL)];
        O[O_V + i] = W[IDX(W_DD, i, N_REL)];
    }
    O[O_MODE] = power_flow_mode(s[0], s[1], s[2], s[3]);
    O[O_P_IN] = U[U_TAU_IN] * O[O_W_IN];
    O[O_P_OUT1] = U[U_TAU_L1] * O[O_W_OUT1];
    O[O_P_OUT2] = U[U_TAU_L2] * O[O_W_OUT2];
    fill_mesh_phase(S, C, U, O);
    fill_statistics(S, C, U, O, s, W);
    fill_transition(S, C, W, O, O_TRANSITION, O_TRANSITION_F);
}
