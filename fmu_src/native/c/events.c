/* Contact-boundary events |delta_i| = b_i on a step's dense output: events.py, operation for
 * operation (core.h). */
#include "core.h"

static double mesh_delta(const double *y0, const double *Q, double h, double theta,
                         const double *C, int i)
{
    int x = GEAR_HALF[i], z = PINION_HALF[i];
    double ux = y0[x] + h * theta * (Q[IDX(0, x, N_Y)] + theta * (Q[IDX(1, x, N_Y)] + theta * (
        Q[IDX(2, x, N_Y)] + theta * Q[IDX(3, x, N_Y)])));
    double uz = y0[z] + h * theta * (Q[IDX(0, z, N_Y)] + theta * (Q[IDX(1, z, N_Y)] + theta * (
        Q[IDX(2, z, N_Y)] + theta * Q[IDX(3, z, N_Y)])));
    return (ux + uz) * C[C_COSB];
}

double hysteresis(const double *C, int i)
{
    return HYSTERESIS * (C[C_ATOL] + C[C_RTOL] * C[C_B + i]);
}

static double indicator(const double *y0, const double *Q, double h, double theta,
                        const double *C, int i, double sigma, double target)
{
    return sigma * (mesh_delta(y0, Q, h, theta, C, i) - target) + hysteresis(C, i);
}

void sample_deltas(const double *y0, const double *Q, double h, const double *C, double *G)
{
    double cb = C[C_COSB];
    for (int row = 0; row < 3; row++) {
        double theta = 0.5 * (double)row;
        for (int i = 0; i < N_MESH; i++) {
            int x = GEAR_HALF[i], z = PINION_HALF[i];
            double ux = y0[x] + h * theta * (Q[IDX(0, x, N_Y)] + theta * (Q[IDX(1, x, N_Y)]
                + theta * (Q[IDX(2, x, N_Y)] + theta * Q[IDX(3, x, N_Y)])));
            double uz = y0[z] + h * theta * (Q[IDX(0, z, N_Y)] + theta * (Q[IDX(1, z, N_Y)]
                + theta * (Q[IDX(2, z, N_Y)] + theta * Q[IDX(3, z, N_Y)])));
            G[IDX(row, i, N_MESH)] = (ux + uz) * cb;
        }
    }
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
                   double sigma, double target, double ta, double ga, double tb, double gb)
{
    int side = 0;
    double tol = ROOT_TIME_TOL / h;
    for (int it = 0; it < MAX_ROOT_ITER; it++) {
        if (tb - ta <= tol)
            break;
        double tc = tb - gb * (tb - ta) / (gb - ga);
        if (!(ta < tc && tc < tb))
            tc = 0.5 * (ta + tb);
        double gc = indicator(y0, Q, h, tc, C, i, sigma, target);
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
                         double sigma, double target)
{
    double g0 = indicator(y0, Q, h, 0.0, C, i, sigma, target);
    if (g0 < 0.0)
        return 0.0;
    double g_mid = indicator(y0, Q, h, 0.5, C, i, sigma, target);
    if (g_mid < 0.0)
        return root(y0, Q, h, C, i, sigma, target, 0.0, g0, 0.5, g_mid);
    double g1 = indicator(y0, Q, h, 1.0, C, i, sigma, target);
    if (g1 < 0.0)
        return root(y0, Q, h, C, i, sigma, target, 0.5, g_mid, 1.0, g1);
    return NO_EVENT;
}

double mesh_event(const double *y0, const double *Q, double h, const double *C, int i,
                  int64_t s_i, int64_t *new_state)
{
    double b = C[C_B + i];
    if (s_i == 1) {
        *new_state = 0;
        return first_exit(y0, Q, h, C, i, 1.0, b);
    }
    if (s_i == -1) {
        *new_state = 0;
        return first_exit(y0, Q, h, C, i, -1.0, -b);
    }
    double up = first_exit(y0, Q, h, C, i, -1.0, b);
    double down = first_exit(y0, Q, h, C, i, 1.0, -b);
    if (up <= down) {
        *new_state = 1;
        return up;
    }
    *new_state = -1;
    return down;
}
