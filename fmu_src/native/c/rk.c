/* Dormand-Prince 5(4) with its 4th-order dense output, and the error norm: rk.py, operation
 * for operation (core.h). */
#include <math.h>

#include "core.h"

void rk_step(const double *y, const int64_t *s, const double *C, const double *U,
             double phase0, double w_phase, double h, double *K, double *y_new,
             double *y_stage, double *W)
{
    for (int stage = 1; stage < N_STAGES; stage++) {
        for (int n = 0; n < N_Y; n++) {
            double total = y[n];
            for (int j = 0; j < stage; j++)
                total += (h * RK_A[stage][j]) * K[IDX(j, n, N_Y)];
            y_stage[n] = total;
        }
        rhs(y_stage, s, C, U, phase0 + w_phase * RK_C[stage] * h, K, stage, W);
    }
    for (int n = 0; n < N_Y; n++) {
        double total = y[n];
        for (int j = 0; j < N_STAGES; j++)
            total += (h * RK_B[j]) * K[IDX(j, n, N_Y)];
        y_new[n] = total;
    }
    rhs(y_new, s, C, U, phase0 + w_phase * h, K, N_STAGES, W);
}

double error_norm(const double *y, const double *y_new, const double *K, double h,
                  const double *C, double *e, double *R0, double *R1, double *RE)
{
    for (int n = 0; n < N_Y; n++) {
        double total = 0.0;
        for (int j = 0; j < N_STAGES + 1; j++)
            total += (h * RK_E[j]) * K[IDX(j, n, N_Y)];
        e[n] = total;
    }
    relative(y, C, R0);
    relative(y_new, C, R1);
    relative(e, C, RE);
    double rtol = C[C_RTOL], atol = C[C_ATOL], atol_v = C[C_ATOL_V];
    double total = 0.0;
    for (int i = 0; i < N_REL; i++) {
        double sc = atol + rtol * py_max(fabs(R0[IDX(0, i, N_REL)]), fabs(R1[IDX(0, i, N_REL)]));
        double q = RE[IDX(0, i, N_REL)] / sc;
        total += q * q;
        sc = atol_v + rtol * py_max(fabs(R0[IDX(1, i, N_REL)]), fabs(R1[IDX(1, i, N_REL)]));
        q = RE[IDX(1, i, N_REL)] / sc;
        total += q * q;
    }
    double sc = atol + rtol * C[C_PITCH];
    double q = e[B2] / sc;
    total += q * q;
    sc = atol_v + rtol * py_max(fabs(y[N_DOF + B2]), fabs(y_new[N_DOF + B2]));
    q = e[N_DOF + B2] / sc;
    total += q * q;
    return sqrt(total / N_NORM);
}

void dense_coefficients(const double *K, double *Q)
{
    for (int m = 0; m < N_DENSE; m++)
        for (int n = 0; n < N_Y; n++) {
            double total = 0.0;
            for (int j = 0; j < N_STAGES + 1; j++)
                total += RK_P[j][m] * K[IDX(j, n, N_Y)];
            Q[IDX(m, n, N_Y)] = total;
        }
}

void dense_eval(const double *y, const double *Q, double h, double theta, double *out)
{
    for (int n = 0; n < N_Y; n++)
        out[n] = y[n] + h * theta * (Q[IDX(0, n, N_Y)] + theta * (Q[IDX(1, n, N_Y)] + theta * (
            Q[IDX(2, n, N_Y)] + theta * Q[IDX(3, n, N_Y)])));
}
