/* docs/model.md §2: relative displacements, backlash, time-varying mesh stiffness, forces and
 * the equations of motion in absolute 6-DOF base-circle coordinates: physics.py, operation for
 * operation (core.h); the static transmission error of §2.9 in the four meshes. */
#include <math.h>

#include "core.h"

void relative(const double *y, const double *C, double *R)
{
    double cb = C[C_COSB];
    R[IDX(0, 0, N_REL)] = (y[A1] + y[B1]) * cb;
    R[IDX(0, 1, N_REL)] = (y[A2] + y[B2]) * cb;
    R[IDX(0, 2, N_REL)] = (y[B1] + y[C1]) * cb;
    R[IDX(0, 3, N_REL)] = (y[B2] + y[C2]) * cb;
    R[IDX(0, 4, N_REL)] = y[A1] - y[A2];
    R[IDX(0, 5, N_REL)] = y[B1] - y[B2];
    R[IDX(0, 6, N_REL)] = y[C1] - y[C2];
    R[IDX(1, 0, N_REL)] = (y[N_DOF + A1] + y[N_DOF + B1]) * cb;
    R[IDX(1, 1, N_REL)] = (y[N_DOF + A2] + y[N_DOF + B2]) * cb;
    R[IDX(1, 2, N_REL)] = (y[N_DOF + B1] + y[N_DOF + C1]) * cb;
    R[IDX(1, 3, N_REL)] = (y[N_DOF + B2] + y[N_DOF + C2]) * cb;
    R[IDX(1, 4, N_REL)] = y[N_DOF + A1] - y[N_DOF + A2];
    R[IDX(1, 5, N_REL)] = y[N_DOF + B1] - y[N_DOF + B2];
    R[IDX(1, 6, N_REL)] = y[N_DOF + C1] - y[N_DOF + C2];
}

/* cos and sin of the mesh phase of the pinion halves b1, b2 (before each mesh's phi0_i). */
static void pinion_trig(double source, double teeth_per_radius, double base_phase,
                        double u_b1, double u_b2, double *c1, double *s1, double *c2,
                        double *s2)
{
    if (source == 0.0) {
        *c1 = cos(base_phase);
        *s1 = sin(base_phase);
        *c2 = *c1;
        *s2 = *s1;
    } else {
        *c1 = cos(teeth_per_radius * u_b1);
        *s1 = sin(teeth_per_radius * u_b1);
        *c2 = cos(teeth_per_radius * u_b2);
        *s2 = sin(teeth_per_radius * u_b2);
    }
}

/* d(phi)/dt of the pinion halves from the prescribed rate w_phase (source 0) or the speeds */
static void phase_rate_pair(double source, double teeth_per_radius, double w_phase,
                            double v_b1, double v_b2, double *w1, double *w2)
{
    if (source == 0.0) {
        *w1 = w_phase;
        *w2 = w_phase;
    } else {
        *w1 = teeth_per_radius * v_b1;
        *w2 = teeth_per_radius * v_b2;
    }
}

static void mesh_phase_rate(double source, double teeth_per_radius, double f_mesh,
                            double v_b1, double v_b2, double *w1, double *w2)
{
    phase_rate_pair(source, teeth_per_radius, TWO_PI * f_mesh, v_b1, v_b2, w1, w2);
}

void phase_rates(const double *y, const double *C, const double *U, double *w1, double *w2)
{
    mesh_phase_rate(C[C_SOURCE], C[C_ZB] * C[C_INV_RB], U[U_F_MESH], y[N_DOF + B1],
                    y[N_DOF + B2], w1, w2);
}

/* k_i = k_mean_i (1 + sum_j kappa_j cos(j phi + psi_j)) and dk_i/dphi, the harmonics by the
 * recurrence. */
static void mesh_stiffness(const double *C, int i, double cos_phi, double sin_phi,
                           double *k, double *k_slope)
{
    double total = 1.0, slope = 0.0, cj = cos_phi, sj = sin_phi;
    int n = (int)C[C_N_HARM];
    for (int j = 0; j < n; j++) {
        double kappa = C[C_KAPPA + j];
        double cp = C[C_COS_PSI + j], sp = C[C_SIN_PSI + j];
        total += kappa * (cj * cp - sj * sp);
        slope -= (double)(j + 1) * kappa * (sj * cp + cj * sp);
        double cn = cj * cos_phi - sj * sin_phi, sn = sj * cos_phi + cj * sin_phi;
        cj = cn;
        sj = sn;
    }
    *k = C[C_K + i] * total;
    *k_slope = C[C_K + i] * slope;
}

double backlash(double delta, int64_t s, double b)
{
    if (s == 0)
        return 0.0;
    return delta - (double)s * b;
}

/* e = sum_j ste_j cos(j phi + chi_j), de/dphi and d2e/dphi2 (docs/model.md §2.9), the
 * harmonics by the recurrence as in mesh_stiffness(). */
static void transmission_error(const double *C, double cos_phi, double sin_phi,
                               double *e, double *e_slope, double *e_curvature)
{
    double value = 0.0, slope = 0.0, curvature = 0.0, cj = cos_phi, sj = sin_phi;
    int n = (int)C[C_N_STE];
    for (int j = 0; j < n; j++) {
        double amplitude = C[C_STE + j];
        double cx = C[C_COS_STE + j], sx = C[C_SIN_STE + j];
        double c = cj * cx - sj * sx;
        double order = (double)j + 1.0;
        value += amplitude * c;
        slope -= order * amplitude * (sj * cx + cj * sx);
        curvature -= order * order * amplitude * c;
        double cn = cj * cos_phi - sj * sin_phi, sn = sj * cos_phi + cj * sin_phi;
        cj = cn;
        sj = sn;
    }
    *e = value;
    *e_slope = slope;
    *e_curvature = curvature;
}

double error_at_phase(const double *C, int i, double pinion_phase)
{
    double c = cos(pinion_phase), s = sin(pinion_phase);
    double c0 = C[C_COS_PHI0 + i], s0 = C[C_SIN_PHI0 + i];
    double e, e_slope, e_curvature;
    transmission_error(C, c * c0 - s * s0, s * c0 + c * s0, &e, &e_slope, &e_curvature);
    return e;
}

double prescribed_rate(const double *C, const double *U)
{
    return C[C_SOURCE] == 0.0 ? TWO_PI * U[U_F_MESH] : 0.0;
}

/* The transmission error's part of mesh_forces(): e_i and its phase derivatives into W_E,
 * W_ES, W_ESS, the deflections and rates made d_i = delta_i - e_i and its rate, the forces
 * evaluated again on them (a loop of its own, so that a model without an error runs the
 * loop it always ran). */
static void error_forces(const double *y, const int64_t *s, const double *C, double w_phase,
                         double c1, double s1, double c2, double s2, double *W)
{
    double w1, w2;
    phase_rate_pair(C[C_SOURCE], C[C_ZB] * C[C_INV_RB], w_phase, y[N_DOF + B1], y[N_DOF + B2],
                    &w1, &w2);
    for (int i = 0; i < N_MESH; i++) {
        double cb = (i == 0 || i == 2) ? c1 : c2, sb = (i == 0 || i == 2) ? s1 : s2;
        double c0 = C[C_COS_PHI0 + i], s0 = C[C_SIN_PHI0 + i];
        double e, e_slope, e_curvature;
        transmission_error(C, cb * c0 - sb * s0, sb * c0 + cb * s0, &e, &e_slope, &e_curvature);
        W[IDX(W_E, i, N_REL)] = e;
        W[IDX(W_ES, i, N_REL)] = e_slope;
        W[IDX(W_ESS, i, N_REL)] = e_curvature;
        W[IDX(W_D, i, N_REL)] -= e;
        W[IDX(W_DD, i, N_REL)] -= e_slope * ((i == 0 || i == 2) ? w1 : w2);
        W[IDX(W_F, i, N_REL)] = W[IDX(W_K, i, N_REL)]
                                * backlash(W[IDX(W_D, i, N_REL)], s[i], C[C_B + i])
                                + C[C_CM + i] * W[IDX(W_DD, i, N_REL)];
    }
}

void mesh_forces(const double *y, const int64_t *s, const double *C, double base_phase,
                 double w_phase, double *W)
{
    double c1, s1, c2, s2;
    relative(y, C, W);
    double source = C[C_SOURCE], teeth_per_radius = C[C_ZB] * C[C_INV_RB];
    pinion_trig(source, teeth_per_radius, base_phase, y[B1], y[B2], &c1, &s1, &c2, &s2);
    for (int i = 0; i < N_MESH; i++) {
        double cb = (i == 0 || i == 2) ? c1 : c2, sb = (i == 0 || i == 2) ? s1 : s2;
        double c0 = C[C_COS_PHI0 + i], s0 = C[C_SIN_PHI0 + i];
        double k, k_slope;
        mesh_stiffness(C, i, cb * c0 - sb * s0, sb * c0 + cb * s0, &k, &k_slope);
        W[IDX(W_K, i, N_REL)] = k;
        W[IDX(W_KS, i, N_REL)] = k_slope;
        W[IDX(W_F, i, N_REL)] = k * backlash(W[IDX(W_D, i, N_REL)], s[i], C[C_B + i])
                                + C[C_CM + i] * W[IDX(W_DD, i, N_REL)];
    }
    if (C[C_N_STE] > 0.0)
        error_forces(y, s, C, w_phase, c1, s1, c2, s2, W);
}

void rhs(const double *y, const int64_t *s, const double *C, const double *U,
         double base_phase, double *K, int row, double *W)
{
    mesh_forces(y, s, C, base_phase, prescribed_rate(C, U), W);
    double cb = C[C_COSB];
    double g1 = C[C_KU] * W[IDX(W_D, 4, N_REL)] + C[C_CU] * W[IDX(W_DD, 4, N_REL)];
    double g2 = C[C_KU + 1] * W[IDX(W_D, 5, N_REL)] + C[C_CU + 1] * W[IDX(W_DD, 5, N_REL)];
    double g3 = C[C_KU + 2] * W[IDX(W_D, 6, N_REL)] + C[C_CU + 2] * W[IDX(W_DD, 6, N_REL)];
    double F0 = W[IDX(W_F, 0, N_REL)], F1 = W[IDX(W_F, 1, N_REL)];
    double F2 = W[IDX(W_F, 2, N_REL)], F3 = W[IDX(W_F, 3, N_REL)];
    double q_a1 = U[U_TAU_L1] * C[C_INV_RA];
    double q_b2 = U[U_TAU_IN] * C[C_INV_RB];
    double q_c1 = U[U_TAU_L2] * C[C_INV_RC];
    double *k = K + row * N_Y;
    for (int x = 0; x < N_DOF; x++)
        k[x] = y[N_DOF + x];
    k[N_DOF + A1] = (q_a1 - F0 * cb - g1) * C[C_INV_MASS + A1];
    k[N_DOF + A2] = (g1 - F1 * cb) * C[C_INV_MASS + A2];
    k[N_DOF + B1] = (-(F0 + F2) * cb - g2) * C[C_INV_MASS + B1];
    k[N_DOF + B2] = (q_b2 - (F1 + F3) * cb + g2) * C[C_INV_MASS + B2];
    k[N_DOF + C1] = (q_c1 - F2 * cb - g3) * C[C_INV_MASS + C1];
    k[N_DOF + C2] = (g3 - F3 * cb) * C[C_INV_MASS + C2];
}

int power_flow_mode(int64_t s1, int64_t s2, int64_t s3, int64_t s4)
{
    int side_a = (s1 != 0) + (s2 != 0);
    int side_c = (s3 != 0) + (s4 != 0);
    int n = side_a + side_c;
    if (n == 0)
        return 0;
    if (n == 1)
        return 1;
    if (n == 2)
        return side_a == 1 ? 3 : 2;
    if (n == 3)
        return 4;
    return 5;
}

void forces_at_state(const double *S, const double *C, const double *U, int64_t *s,
                     double *W)
{
    for (int i = 0; i < N_MESH; i++)
        s[i] = (int64_t)S[S_MODE + i];
    for (int n = 0; n < N_W * N_REL; n++)
        W[n] = 0.0;
    mesh_forces(S + S_Y, s, C, S[S_PHASE], prescribed_rate(C, U), W);
}
