/* Contact-boundary events |d_i| = b_i, d_i = delta_i - e_i (docs/model.md §2.9), on a step's
 * dense output: events.py, operation for operation (core.h). */
#include "core.h"

/* u of the gear half z on the dense output at theta (dense_eval's one coordinate) */
static double position(const double *y0, const double *Q, double h, double theta, int z)
{
    return y0[z] + h * theta * (Q[IDX(0, z, N_Y)] + theta * (Q[IDX(1, z, N_Y)] + theta * (
        Q[IDX(2, z, N_Y)] + theta * Q[IDX(3, z, N_Y)])));
}

static double pinion_phase(const double *C, double phase0, double w_phase, double theta,
                           double h, double u_pinion)
{
    if (C[C_SOURCE] == 0.0)
        return phase0 + w_phase * theta * h;
    return C[C_ZB] * C[C_INV_RB] * u_pinion;
}

static double mesh_delta(const double *y0, const double *Q, double h, double theta,
                         const double *C, int i, double phase0, double w_phase)
{
    double uz = position(y0, Q, h, theta, PINION_HALF[i]);
    double ux = position(y0, Q, h, theta, GEAR_HALF[i]);
    double delta = (ux + uz) * C[C_COSB];
    if (C[C_N_STE] > 0.0)
        delta -= error_at_phase(C, i, pinion_phase(C, phase0, w_phase, theta, h, uz));
    return delta;
}

void error_samples(const double *y0, const double *Q, double h, const double *C, double phase0,
                   double w_phase, double *E)
{
    for (int k = 0; k < N_ERROR_SAMPLES; k++) {
        double theta = 0.25 * (double)k;
        double u1 = position(y0, Q, h, theta, B1);
        double u2 = position(y0, Q, h, theta, B2);
        for (int i = 0; i < N_MESH; i++) {
            double u_pinion = (i == 0 || i == 2) ? u1 : u2;
            E[IDX(k, i, N_MESH)] = error_at_phase(C, i, pinion_phase(C, phase0, w_phase, theta,
                                                                     h, u_pinion));
        }
    }
}

double hysteresis(const double *C, int i)
{
    return HYSTERESIS * (C[C_ATOL] + C[C_RTOL] * C[C_B + i]);
}

static double indicator(const double *y0, const double *Q, double h, double theta,
                        const double *C, int i, double sigma, double target, double phase0,
                        double w_phase)
{
    return sigma * (mesh_delta(y0, Q, h, theta, C, i, phase0, w_phase) - target)
           + hysteresis(C, i);
}

void sample_deltas(const double *y0, const double *Q, double h, const double *C,
                   const double *E, double *G)
{
    double cb = C[C_COSB];
    for (int row = 0; row < 3; row++) {
        double theta = 0.5 * (double)row;
        for (int i = 0; i < N_MESH; i++)
            G[IDX(row, i, N_MESH)] = (position(y0, Q, h, theta, GEAR_HALF[i])
                                      + position(y0, Q, h, theta, PINION_HALF[i])) * cb;
    }
    if (C[C_N_STE] > 0.0)
        for (int row = 0; row < 3; row++)
            for (int i = 0; i < N_MESH; i++)
                G[IDX(row, i, N_MESH)] -= E[IDX(2 * row, i, N_MESH)];
}

static double min3(double a, double b, double c) { return py_min(py_min(a, b), c); }
static double max3(double a, double b, double c) { return py_max(py_max(a, b), c); }

int may_leave(int64_t s_i, double b, double eps, double d0, double d_mid, double d1)
{
    if (s_i == 1)
        return min3(d0, d_mid, d1) - b + eps < 0.0;
    if (s_i == -1)
        return -(max3(d0, d_mid, d1) - (-b)) + eps < 0.0;
    return (-(max3(d0, d_mid, d1) - b) + eps < 0.0) || (min3(d0, d_mid, d1) - (-b) + eps < 0.0);
}

/* Illinois regula falsi on [ta, tb] with ga >= 0 > gb; the far-side end. */
static double root(const double *y0, const double *Q, double h, const double *C, int i,
                   double sigma, double target, double phase0, double w_phase, double ta,
                   double ga, double tb, double gb)
{
    int side = 0;
    double tol = ROOT_TIME_TOL / h;
    for (int it = 0; it < MAX_ROOT_ITER; it++) {
        if (tb - ta <= tol)
            break;
        double tc = tb - gb * (tb - ta) / (gb - ga);
        if (!(ta < tc && tc < tb))
            tc = 0.5 * (ta + tb);
        double gc = indicator(y0, Q, h, tc, C, i, sigma, target, phase0, w_phase);
        if (gc < 0.0) {
            tb = tc;
            gb = gc;
            if (side == -1)
                ga *= 0.5;
            side = -1;
        } else {
            ta = tc;
            ga = gc;
            if (side == 1)
                gb *= 0.5;
            side = 1;
        }
    }
    return tb;
}

static double first_exit(const double *y0, const double *Q, double h, const double *C, int i,
                         double sigma, double target, double phase0, double w_phase)
{
    double g0 = indicator(y0, Q, h, 0.0, C, i, sigma, target, phase0, w_phase);
    if (g0 < 0.0)
        return 0.0;
    double g_mid = indicator(y0, Q, h, 0.5, C, i, sigma, target, phase0, w_phase);
    if (g_mid < 0.0)
        return root(y0, Q, h, C, i, sigma, target, phase0, w_phase, 0.0, g0, 0.5, g_mid);
    double g1 = indicator(y0, Q, h, 1.0, C, i, sigma, target, phase0, w_phase);
    if (g1 < 0.0)
        return root(y0, Q, h, C, i, sigma, target, phase0, w_phase, 0.5, g_mid, 1.0, g1);
    return NO_EVENT;
}

double mesh_event(const double *y0, const double *Q, double h, const double *C, int i,
                  int64_t s_i, double phase0, double w_phase, int64_t *new_state)
{
    double b = C[C_B + i];
    if (s_i == 1) {
        *new_state = 0;
        return first_exit(y0, Q, h, C, i, 1.0, b, phase0, w_phase);
    }
    if (s_i == -1) {
        *new_state = 0;
        return first_exit(y0, Q, h, C, i, -1.0, -b, phase0, w_phase);
    }
    double up = first_exit(y0, Q, h, C, i, -1.0, b, phase0, w_phase);
    double down = first_exit(y0, Q, h, C, i, 1.0, -b, phase0, w_phase);
    if (up <= down) {
        *new_state = 1;
        return up;
    }
    *new_state = -1;
    return down;
}
