/* docs/model.md §5.6 the variational equations: variational.py, operation for operation
 * (core.h). */
#include <math.h>

#include "core.h"

/* The outputs u[1..4], v[1..4] are d_i = delta_i - e_i(phi_i) and its rate; in rotation mode
 * phi_i moves with the pinion half's u_b: variational._error_output_terms. */
static void error_output_terms(const double *S, const double *C, const double *W, double *O,
                               int at)
{
    double teeth_per_radius = C[C_ZB] * C[C_INV_RB];
    for (int c = 0; c < N_X; c++) {
        int base = S_PHI + c * N_Y;
        for (int i = 0; i < N_MESH; i++) {
            int z = PINION_HALF[i];
            double du = S[base + z], dv = S[base + N_DOF + z];
            double phase_rate = teeth_per_radius * S[S_Y + N_DOF + z];
            O[at + i * N_X + c] -= W[IDX(W_ES, i, N_REL)] * teeth_per_radius * du;
            O[at + (5 + i) * N_X + c] -= (W[IDX(W_ESS, i, N_REL)] * teeth_per_radius
                                          * phase_rate * du
                                          + W[IDX(W_ES, i, N_REL)] * teeth_per_radius * dv);
        }
    }
}

void fill_transition(const double *S, const double *C, const double *W, double *O, int at,
                     int at_f)
{
    if (C[C_VARIATIONAL] == 0.0) {
        for (int k = 0; k < N_X * N_X; k++)
            O[at + k] = 0.0;
        for (int k = 0; k < N_X; k++)
            O[at_f + k] = 0.0;
        return;
    }
    double cb = C[C_COSB];
    static const int OFFSETS[2][2] = {{0, 0}, {N_DOF, 5}};
    for (int c = 0; c < N_SENS; c++) {
        int base = S_PHI + c * N_Y;
        for (int o = 0; o < 2; o++) {
            int offset = OFFSETS[o][0], first = OFFSETS[o][1];
            double rows[5] = {
                (S[base + offset + A1] + S[base + offset + B1]) * cb,
                (S[base + offset + A2] + S[base + offset + B2]) * cb,
                (S[base + offset + B1] + S[base + offset + C1]) * cb,
                (S[base + offset + B2] + S[base + offset + C2]) * cb,
                S[base + offset + B1] - S[base + offset + B2]};
            for (int k = 0; k < 5; k++) {
                if (c < N_X)
                    O[at + (first + k) * N_X + c] = rows[k];
                else
                    O[at_f + first + k] = rows[k];
            }
        }
    }
    if (C[C_N_STE] > 0.0 && C[C_SOURCE] != 0.0)
        error_output_terms(S, C, W, O, at);
}

static void jacobian_terms(const int64_t *s, const double *C, const double *W, double *k_eff,
                           double *k_phase)
{
    int rotation = C[C_SOURCE] != 0.0;
    double teeth_per_radius = C[C_ZB] * C[C_INV_RB];
    for (int i = 0; i < N_MESH; i++) {
        k_eff[i] = s[i] != 0 ? W[IDX(W_K, i, N_REL)] : 0.0;
        if (rotation)
            k_phase[i] = W[IDX(W_KS, i, N_REL)] * teeth_per_radius
                         * backlash(W[IDX(W_D, i, N_REL)], s[i], C[C_B + i]);
        else
            k_phase[i] = 0.0;
    }
}

/* The transmission error's part of the Jacobian (variational.py): in rotation mode added to
 * k_phase (dF_i/du_b) with c_phase = dF_i/dv_b; prescribed, the explicit dF_i/df_mesh into
 * f_force. */
static void error_jacobian_terms(const double *y, const double *C, const double *W,
                                 const double *k_eff, double *k_phase, double *c_phase,
                                 double *f_force)
{
    double teeth_per_radius = C[C_ZB] * C[C_INV_RB];
    for (int i = 0; i < N_MESH; i++) {
        if (C[C_SOURCE] != 0.0) {
            double phase_rate = teeth_per_radius * y[N_DOF + PINION_HALF[i]];
            k_phase[i] += teeth_per_radius * (-k_eff[i] * W[IDX(W_ES, i, N_REL)]
                                              - C[C_CM + i] * W[IDX(W_ESS, i, N_REL)]
                                                * phase_rate);
            c_phase[i] = -C[C_CM + i] * W[IDX(W_ES, i, N_REL)] * teeth_per_radius;
            f_force[i] = 0.0;
        } else {
            c_phase[i] = 0.0;
            f_force[i] = -C[C_CM + i] * W[IDX(W_ES, i, N_REL)] * TWO_PI;
        }
    }
}

/* Add the accelerations of extra mesh forces F0..F3 to KP[stage, v + x]. */
static void add_mesh_forces(double *KP, int stage, int v, int n_all, const double *C,
                            double F0, double F1, double F2, double F3)
{
    double cb = C[C_COSB];
    KP[IDX(stage, v + A1, n_all)] -= F0 * cb * C[C_INV_MASS + A1];
    KP[IDX(stage, v + A2, n_all)] -= F1 * cb * C[C_INV_MASS + A2];
    KP[IDX(stage, v + B1, n_all)] -= (F0 + F2) * cb * C[C_INV_MASS + B1];
    KP[IDX(stage, v + B2, n_all)] -= (F1 + F3) * cb * C[C_INV_MASS + B2];
    KP[IDX(stage, v + C1, n_all)] -= F2 * cb * C[C_INV_MASS + C1];
    KP[IDX(stage, v + C2, n_all)] -= F3 * cb * C[C_INV_MASS + C2];
}

static void linear_rhs(const double *Z, int at, const double *C, const double *k_eff,
                       const double *k_phase, double *KP, int stage, int n_all)
{
    double cb = C[C_COSB];
    int v = at + N_DOF;
    double d1 = (Z[at + A1] + Z[at + B1]) * cb;
    double d2 = (Z[at + A2] + Z[at + B2]) * cb;
    double d3 = (Z[at + B1] + Z[at + C1]) * cb;
    double d4 = (Z[at + B2] + Z[at + C2]) * cb;
    double r1 = (Z[v + A1] + Z[v + B1]) * cb;
    double r2 = (Z[v + A2] + Z[v + B2]) * cb;
    double r3 = (Z[v + B1] + Z[v + C1]) * cb;
    double r4 = (Z[v + B2] + Z[v + C2]) * cb;
    double F0 = k_eff[0] * d1 + C[C_CM] * r1 + k_phase[0] * Z[at + PINION_HALF[0]];
    double F1 = k_eff[1] * d2 + C[C_CM + 1] * r2 + k_phase[1] * Z[at + PINION_HALF[1]];
    double F2 = k_eff[2] * d3 + C[C_CM + 2] * r3 + k_phase[2] * Z[at + PINION_HALF[2]];
    double F3 = k_eff[3] * d4 + C[C_CM + 3] * r4 + k_phase[3] * Z[at + PINION_HALF[3]];
    double g1 = C[C_KU] * (Z[at + A1] - Z[at + A2]) + C[C_CU] * (Z[v + A1] - Z[v + A2]);
    double g2 = C[C_KU + 1] * (Z[at + B1] - Z[at + B2])
                + C[C_CU + 1] * (Z[v + B1] - Z[v + B2]);
    double g3 = C[C_KU + 2] * (Z[at + C1] - Z[at + C2])
                + C[C_CU + 2] * (Z[v + C1] - Z[v + C2]);
    double *k = KP + stage * n_all;
    for (int x = 0; x < N_DOF; x++)
        k[at + x] = Z[v + x];
    k[v + A1] = (-F0 * cb - g1) * C[C_INV_MASS + A1];
    k[v + A2] = (g1 - F1 * cb) * C[C_INV_MASS + A2];
    k[v + B1] = (-(F0 + F2) * cb - g2) * C[C_INV_MASS + B1];
    k[v + B2] = (-(F1 + F3) * cb + g2) * C[C_INV_MASS + B2];
    k[v + C1] = (-F2 * cb - g3) * C[C_INV_MASS + C1];
    k[v + C2] = (g3 - F3 * cb) * C[C_INV_MASS + C2];
}

static double scaled(double v, int at, int column, double w_n)
{
    return v * (column >= 5 ? w_n : 1.0) / (at >= N_DOF ? w_n : 1.0);
}

static double sensitivity_error(const double *PH, const double *PH_new, const double *KP,
                                double h, const double *C, double *E, int n_all)
{
    int n_x = N_X * N_Y;
    for (int n = 0; n < n_x; n++) {
        double total = 0.0;
        for (int j = 0; j < N_STAGES + 1; j++)
            total += (h * RK_E[j]) * KP[IDX(j, n, n_all)];
        E[n] = total;
    }
    double rtol = C[C_RTOL], w_n = C[C_W_N], cb = C[C_COSB];
    double total = 0.0, largest = 0.0;
    for (int c = 0; c < N_X; c++) {
        int base = c * N_Y;
        for (int o = 0; o < 2; o++) {
            int offset = o == 0 ? 0 : N_DOF;
            for (int i = 0; i < 7; i++) {
                int x = RELATIVE_PAIRS[i][0], z = RELATIVE_PAIRS[i][1];
                double weight = i < 4 ? cb : 1.0;
                double sign = i < 4 ? 1.0 : -1.0;
                double e = weight * (E[base + offset + x] + sign * E[base + offset + z]);
                double p0 = weight * (PH[base + offset + x] + sign * PH[base + offset + z]);
                double p1 = weight * (PH_new[base + offset + x]
                                      + sign * PH_new[base + offset + z]);
                double size = py_max(fabs(scaled(p0, offset, c, w_n)),
                                     fabs(scaled(p1, offset, c, w_n)));
                largest = py_max(largest, size);
                double q = scaled(e, offset, c, w_n) / (rtol * (1.0 + size));
                total += q * q;
            }
        }
    }
    if (!(largest <= CONTROL_LIMIT))
        return 0.0;
    return sqrt(total / (N_X * 14));
}

double sensitivity_step(const double *y, const double *y_new, const double *K,
                        const int64_t *s, const double *C, const double *U, double phase0,
                        double w_phase, double h, const double *PH, double *PH_new,
                        double *KP, double *ys, double *Z, double *W, double *k_eff,
                        double *k_phase, double *c_phase, double *f_force)
{
    int with_error = C[C_N_STE] > 0.0;
    int prescribed = C[C_SOURCE] == 0.0;
    double inv_f = (prescribed && U[U_F_MESH] > 0.0) ? 1.0 / U[U_F_MESH] : 0.0;
    int n_all = N_SENS * N_Y;
    int f_at = F_COLUMN * N_Y;
    for (int stage = 0; stage < N_STAGES + 1; stage++) {
        if (stage < N_STAGES) {
            for (int n = 0; n < N_Y; n++) {
                double total = y[n];
                for (int j = 0; j < stage; j++)
                    total += (h * RK_A[stage][j]) * K[IDX(j, n, N_Y)];
                ys[n] = total;
            }
            for (int n = 0; n < n_all; n++)
                Z[n] = PH[n];
            for (int j = 0; j < stage; j++) {
                double a = h * RK_A[stage][j];
                for (int n = 0; n < n_all; n++)
                    Z[n] += a * KP[IDX(j, n, n_all)];
            }
            mesh_forces(ys, s, C, phase0 + w_phase * RK_C[stage] * h, w_phase, W);
        } else {
            for (int n = 0; n < n_all; n++) {
                double total = PH[n];
                for (int j = 0; j < N_STAGES; j++)
                    total += (h * RK_B[j]) * KP[IDX(j, n, n_all)];
                PH_new[n] = total;
                Z[n] = total;
            }
            mesh_forces(y_new, s, C, phase0 + w_phase * h, w_phase, W);
        }
        jacobian_terms(s, C, W, k_eff, k_phase);
        if (with_error)
            error_jacobian_terms(stage < N_STAGES ? ys : y_new, C, W, k_eff, k_phase, c_phase,
                                 f_force);
        for (int c = 0; c < N_SENS; c++)
            linear_rhs(Z, c * N_Y, C, k_eff, k_phase, KP, stage, n_all);
        for (int n = 0; n < N_Y; n++)
            KP[IDX(stage, f_at + n, n_all)] -= K[IDX(stage, n, N_Y)] * inv_f;
        if (with_error) {
            for (int c = 0; c < N_SENS; c++) {
                int v = c * N_Y + N_DOF;
                add_mesh_forces(KP, stage, v, n_all, C, c_phase[0] * Z[v + PINION_HALF[0]],
                                c_phase[1] * Z[v + PINION_HALF[1]],
                                c_phase[2] * Z[v + PINION_HALF[2]],
                                c_phase[3] * Z[v + PINION_HALF[3]]);
            }
            add_mesh_forces(KP, stage, f_at + N_DOF, n_all, C, f_force[0], f_force[1],
                            f_force[2], f_force[3]);
        }
    }
    return sensitivity_error(PH, PH_new, KP, h, C, Z, n_all);
}
