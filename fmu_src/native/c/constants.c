/* The constants derived once from the parameters, and the rules between parameters that no
 * single range can express: constants.py, operation for operation, its messages word for
 * word (core_start.h). */
#include <math.h>
#include <stdio.h>

#include "core_start.h"

#define PITCH_RTOL 1e-6   /* variables.py: meshing gears share one base pitch to 1e-6 */

static const int MESH_HALVES[4][2] = {{A1, B1}, {A2, B2}, {B1, C1}, {B2, C2}};
static const int TWIST_HALVES[3][2] = {{A1, A2}, {B1, B2}, {C1, C2}};

static double reduced_mass(const double *m, const int pair[2])
{
    return m[pair[0]] * m[pair[1]] / (m[pair[0]] + m[pair[1]]);
}

/* variables.base_pitch_mismatch: false with its message if the gears do not share a pitch */
static int base_pitch(double z_a, double z_b, double z_c, double r_a, double r_b, double r_c,
                      char *why, size_t size)
{
    double pinion = r_b / z_b;
    const char gears[2] = {'a', 'c'};
    double zs[2] = {z_a, z_c}, rs[2] = {r_a, r_c};
    for (int g = 0; g < 2; g++) {
        double z = zs[g], radius = rs[g];
        if (fabs(radius / z - pinion) > PITCH_RTOL * pinion) {
            snprintf(why, size, "z_%c = %g teeth on r_%c = %g m does not mesh with the pinion "
                     "(z_b = %g on r_b = %g m): meshing gears share one base pitch, r/z equal "
                     "to %g relative; give r_%c = %.9g m or z_%c = %.6g", gears[g], z, gears[g],
                     radius, z_b, r_b, PITCH_RTOL, gears[g], z * pinion, gears[g],
                     radius / pinion);
            return 0;
        }
    }
    return 1;
}

int derive_constants(const double *P, double *C, char *why, size_t size)
{
    double kappa_sum = 0.0;
    for (int j = 0; j < N_HARM; j++)
        kappa_sum += P[P_KAPPA[j]];
    if (kappa_sum >= 1.0) {
        snprintf(why, size, "kappa[1..5] sum to %g: the mesh stiffness k_mean*(1 + sum "
                 "kappa_j cos(...)) would reach zero; allowed sum < 1", kappa_sum);
        return 0;
    }
    double r[3] = {P[P_R_A], P[P_R_B], P[P_R_C]};
    if (!base_pitch(P[P_Z_A], P[P_Z_B], P[P_Z_C], r[0], r[1], r[2], why, size))
        return 0;
    const double radius_of_half[N_DOF] = {r[0], r[0], r[1], r[1], r[2], r[2]};
    for (int n = 0; n < N_C; n++)
        C[n] = 0.0;
    double m[N_DOF];
    for (int x = 0; x < N_DOF; x++)
        m[x] = P[P_J[x]] / pow(radius_of_half[x], 2.0);
    for (int x = 0; x < N_DOF; x++) {
        C[C_MASS + x] = m[x];
        C[C_INV_MASS + x] = 1.0 / m[x];
    }
    C[C_COSB] = cos(P[P_BETA]);
    double zeta_m = P[P_ZETA_MESH], zeta_t = P[P_ZETA_TWIST];
    for (int i = 0; i < N_MESH; i++) {
        double k = P[P_K_MEAN[i]];
        C[C_K + i] = k;
        C[C_CM + i] = 2.0 * zeta_m * sqrt(k * reduced_mass(m, MESH_HALVES[i]));
        C[C_B + i] = P[P_B[i]];
        C[C_PHI0 + i] = P[P_PHI0[i]];
    }
    for (int j = 0; j < N_TWIST; j++) {
        double k = P[P_K_TWIST[j]];
        C[C_KU + j] = k;
        C[C_CU + j] = 2.0 * zeta_t * sqrt(k * reduced_mass(m, TWIST_HALVES[j]));
    }
    int n_harm = 0;
    for (int j = 0; j < N_HARM; j++) {
        double kappa = P[P_KAPPA[j]], psi = P[P_PSI[j]];
        C[C_KAPPA + j] = kappa;
        C[C_PSI + j] = psi;
        C[C_COS_PSI + j] = cos(psi);
        C[C_SIN_PSI + j] = sin(psi);
        if (kappa != 0.0)
            n_harm = j + 1;
    }
    for (int i = 0; i < N_MESH; i++) {
        C[C_COS_PHI0 + i] = cos(C[C_PHI0 + i]);
        C[C_SIN_PHI0 + i] = sin(C[C_PHI0 + i]);
    }
    C[C_N_HARM] = n_harm;
    C[C_RA] = r[0];
    C[C_RB] = r[1];
    C[C_RC] = r[2];
    C[C_INV_RA] = 1.0 / r[0];
    C[C_INV_RB] = 1.0 / r[1];
    C[C_INV_RC] = 1.0 / r[2];
    C[C_ZB] = P[P_Z_B];
    C[C_SOURCE] = P[P_SOURCE];
    C[C_PITCH] = TWO_PI * r[1] / P[P_Z_B];      /* 2.0 * math.pi * r_b / z_b */
    double w_n = sqrt(C[C_K] / reduced_mass(m, MESH_HALVES[0]));
    C[C_W_N] = w_n;
    C[C_RTOL] = P[P_RTOL];
    C[C_ATOL] = P[P_ATOL];
    C[C_ATOL_V] = P[P_ATOL] * w_n;
    C[C_VARIATIONAL] = P[P_VARIATIONAL] != 0.0 ? 1.0 : 0.0;
    int n_ste = 0;
    for (int j = 0; j < N_HARM; j++) {
        double ste = P[P_STE[j]], chi = P[P_STE_PHASE[j]];
        C[C_STE + j] = ste;
        C[C_STE_PHASE + j] = chi;
        C[C_COS_STE + j] = cos(chi);
        C[C_SIN_STE + j] = sin(chi);
        if (ste != 0.0)
            n_ste = j + 1;
    }
    C[C_N_STE] = n_ste;
    return 1;
}
