/* docs/model.md §5.5 statistics over every accepted step: statistics.py, operation for
 * operation (core.h); with a static transmission error, of d_i = delta_i - e_i (§2.9). */
#include <math.h>

#include "core.h"

/* The quartic interpolant of e_i over the step (error_samples' E, 5 x 4) as coefficients in
 * theta (P, N_COEF x N_REL: the meshes' columns) and that of its rate (V, degree 3). */
void error_polynomial(const double *E, double h, double *P, double *V)
{
    for (int i = 0; i < N_MESH; i++) {
        for (int m = 0; m < N_COEF; m++) {
            double total = 0.0;
            for (int k = 0; k < N_COEF; k++)
                total += QUARTER_POINT_INTERPOLANT[m][k] * E[IDX(k, i, N_MESH)];
            P[IDX(m, i, N_REL)] = total;
        }
        for (int m = 0; m < N_COEF - 1; m++)
            V[IDX(m, i, N_REL)] = (double)(m + 1) * P[IDX(m + 1, i, N_REL)] / h;
    }
}

void reset_statistics(double *S, const double *C, const double *U)
{
    int64_t s[N_MESH];
    double W[N_W * N_REL];
    for (int n = S_ST_TIME; n < S_ST_PARAM + 1; n++)
        S[n] = 0.0;
    S[S_ST_ERROR_WORK] = 0.0;
    forces_at_state(S, C, U, s, W);
    for (int i = 0; i < N_REL; i++)
        S[S_ST_REF + i] = W[IDX(W_D, i, N_REL)];
    for (int i = 0; i < N_MESH; i++) {
        S[S_ST_FMAX + i] = W[IDX(W_F, i, N_REL)];
        S[S_ST_DMIN + i] = W[IDX(W_D, i, N_REL)];
        S[S_ST_DMAX + i] = W[IDX(W_D, i, N_REL)];
    }
}

/* R's mesh rates and accelerations made those of d_i = delta_i - e_i: d(d)/dt is W_DD,
 * d2e/dt2 = e'' phi'^2 + e' phi'' (phi'' from the pinion half's acceleration in rotation
 * mode, 0 prescribed). */
static void error_rates(const double *C, double *R, const double *W, const double *dy,
                        double w1, double w2)
{
    int rotation = C[C_SOURCE] != 0.0;
    double teeth_per_radius = C[C_ZB] * C[C_INV_RB];
    for (int i = 0; i < N_MESH; i++) {
        double phase_rate = (i == 0 || i == 2) ? w1 : w2;
        double phase_accel = rotation ? teeth_per_radius * dy[N_DOF + PINION_HALF[i]] : 0.0;
        R[IDX(0, i, N_REL)] = W[IDX(W_DD, i, N_REL)];
        R[IDX(1, i, N_REL)] -= W[IDX(W_ESS, i, N_REL)] * phase_rate * phase_rate
                               + W[IDX(W_ES, i, N_REL)] * phase_accel;
    }
}

void force_rates(const double *y, const double *K, int row, const int64_t *s, const double *C,
                 const double *U, const double *W, double *F_out, double *rate_out,
                 double *R, double *dy)
{
    for (int n = 0; n < N_Y; n++)
        dy[n] = K[IDX(row, n, N_Y)];
    relative(dy, C, R);
    double w1, w2;
    phase_rates(y, C, U, &w1, &w2);
    if (C[C_N_STE] > 0.0)
        error_rates(C, R, W, dy, w1, w2);
    for (int i = 0; i < N_MESH; i++) {
        double phase_rate = (i == 0 || i == 2) ? w1 : w2;
        double f = backlash(W[IDX(W_D, i, N_REL)], s[i], C[C_B + i]);
        double df = s[i] != 0 ? R[IDX(0, i, N_REL)] : 0.0;
        F_out[i] = W[IDX(W_F, i, N_REL)];
        rate_out[i] = (W[IDX(W_KS, i, N_REL)] * phase_rate * f + W[IDX(W_K, i, N_REL)] * df
                       + C[C_CM + i] * R[IDX(1, i, N_REL)]);
    }
}

static double mean_of_polynomial(const double *coef, int i)
{
    double total = 0.0;
    for (int m = 0; m < N_COEF; m++)
        total += coef[IDX(m, i, N_REL)] * MEAN_OF_POWER[m];
    return total;
}

static double mean_of_square(const double *coef, int i)
{
    double total = 0.0;
    for (int m = 0; m < N_COEF; m++) {
        total += coef[IDX(m, i, N_REL)] * coef[IDX(m, i, N_REL)] * MEAN_OF_PRODUCT[m][m];
        for (int n = m + 1; n < N_COEF; n++)
            total += 2.0 * coef[IDX(m, i, N_REL)] * coef[IDX(n, i, N_REL)]
                     * MEAN_OF_PRODUCT[m][n];
    }
    return total;
}

static double mean_of(const double *y0, const double *Q, double h, int n)
{
    return y0[n] + h * (Q[IDX(0, n, N_Y)] * MEAN_OF_POWER[1] + Q[IDX(1, n, N_Y)] * MEAN_OF_POWER[2]
                        + Q[IDX(2, n, N_Y)] * MEAN_OF_POWER[3]
                        + Q[IDX(3, n, N_Y)] * MEAN_OF_POWER[4]);
}

static void polynomial_integrals(double *S, const double *C, const double *U, const double *y0,
                                 const double *Q, double h, const double *EP,
                                 const double *EV, double *coef, double *vcoef, double *R,
                                 double *buf)
{
    relative(y0, C, R);
    for (int i = 0; i < N_REL; i++) {
        coef[IDX(0, i, N_REL)] = R[IDX(0, i, N_REL)] - S[S_ST_REF + i];
        vcoef[IDX(0, i, N_REL)] = R[IDX(1, i, N_REL)];
    }
    for (int m = 0; m < N_DENSE; m++) {
        for (int n = 0; n < N_Y; n++)
            buf[n] = Q[IDX(m, n, N_Y)];
        relative(buf, C, R);
        for (int i = 0; i < N_REL; i++) {
            coef[IDX(m + 1, i, N_REL)] = h * R[IDX(0, i, N_REL)];
            vcoef[IDX(m + 1, i, N_REL)] = h * R[IDX(1, i, N_REL)];
        }
    }
    if (C[C_N_STE] > 0.0) {
        for (int m = 0; m < N_COEF; m++) {
            for (int i = 0; i < N_MESH; i++) {
                coef[IDX(m, i, N_REL)] -= EP[IDX(m, i, N_REL)];
                vcoef[IDX(m, i, N_REL)] -= EV[IDX(m, i, N_REL)];
            }
        }
    }
    for (int i = 0; i < N_REL; i++) {
        S[S_ST_D1 + i] += h * mean_of_polynomial(coef, i);
        S[S_ST_D2 + i] += h * mean_of_square(coef, i);
    }
    S[S_ST_W_IN] += h * U[U_TAU_IN] * C[C_INV_RB] * mean_of(y0, Q, h, N_DOF + B2);
    S[S_ST_W_OUT1] -= h * U[U_TAU_L1] * C[C_INV_RA] * mean_of(y0, Q, h, N_DOF + A1);
    S[S_ST_W_OUT2] -= h * U[U_TAU_L2] * C[C_INV_RC] * mean_of(y0, Q, h, N_DOF + C1);
}

/* (smallest, largest) of the quartic c0 + c1 t + ... + c4 t^4 on [0, 1] (statistics.py). */
static void step_extremes(double c0, double c1, double c2, double c3, double c4, double *lo,
                          double *hi)
{
    double p1 = c0 + c1 + c2 + c3 + c4;
    double g0 = c1;
    double g1 = c1 + 2.0 * c2 + 3.0 * c3 + 4.0 * c4;
    *lo = py_min(c0, p1);
    *hi = py_max(c0, p1);
    if (g0 * g1 < 0.0) {
        double t = g0 / (g0 - g1);
        for (int k = 0; k < 2; k++) {
            double g = c1 + t * (2.0 * c2 + t * (3.0 * c3 + t * 4.0 * c4));
            double gg = 2.0 * c2 + t * (6.0 * c3 + t * 12.0 * c4);
            if (gg != 0.0)
                t = py_min(py_max(t - g / gg, 0.0), 1.0);
        }
        double p = c0 + t * (c1 + t * (c2 + t * (c3 + t * c4)));
        *lo = py_min(*lo, p);
        *hi = py_max(*hi, p);
    }
}

static double peak_to_refine(double theta, double peak, double running_max)
{
    if (theta > 0.0 && peak > running_max - 1e-6 * fabs(peak))
        return theta;
    return -1.0;
}

static double hermite_value(double f0, double g0, double f1, double g1, double t)
{
    double t2 = t * t;
    double t3 = t2 * t;
    return ((2.0 * t3 - 3.0 * t2 + 1.0) * f0 + (t3 - 2.0 * t2 + t) * g0
            + (-2.0 * t3 + 3.0 * t2) * f1 + (t3 - t2) * g1);
}

static double hermite_peak(double f0, double g0, double f1, double g1)
{
    if (!(g0 > 0.0 && g1 < 0.0))
        return -1.0;
    double a = 6.0 * f0 + 3.0 * g0 - 6.0 * f1 + 3.0 * g1;
    double b = -6.0 * f0 - 4.0 * g0 + 6.0 * f1 - 2.0 * g1;
    double c = g0;
    if (fabs(a) < 1e-300)
        return b != 0.0 ? py_min(py_max(-c / b, 0.0), 1.0) : 0.5;
    double disc = py_max(b * b - 4.0 * a * c, 0.0);
    double root = sqrt(disc);
    double candidates[2] = {(-b - root) / (2.0 * a), (-b + root) / (2.0 * a)};
    for (int k = 0; k < 2; k++) {
        double t = candidates[k];
        if (0.0 <= t && t <= 1.0 && 2.0 * a * t + b <= 0.0)
            return t;
    }
    return 0.5;
}

void accumulate(double *S, const double *C, const double *U, const double *y0,
                const double *Q, double h, const int64_t *s, int mode, const double *F0,
                const double *dF0, const double *F1, const double *dF1, const double *EP,
                const double *EV, double *coef, double *vcoef, double *buf, double *R,
                double *peak_theta)
{
    polynomial_integrals(S, C, U, y0, Q, h, EP, EV, coef, vcoef, R, buf);
    for (int i = 0; i < N_MESH; i++) {
        double ref = S[S_ST_REF + i], lo, hi;
        step_extremes(coef[IDX(0, i, N_REL)], coef[IDX(1, i, N_REL)], coef[IDX(2, i, N_REL)],
                      coef[IDX(3, i, N_REL)], coef[IDX(4, i, N_REL)], &lo, &hi);
        S[S_ST_DMIN + i] = py_min(S[S_ST_DMIN + i], ref + lo);
        S[S_ST_DMAX + i] = py_max(S[S_ST_DMAX + i], ref + hi);
    }
    for (int i = 0; i < N_MESH; i++) {
        double theta = hermite_peak(F0[i], h * dF0[i], F1[i], h * dF1[i]);
        double peak = hermite_value(F0[i], h * dF0[i], F1[i], h * dF1[i], theta);
        peak_theta[i] = peak_to_refine(theta, peak, S[S_ST_FMAX + i]);
        S[S_ST_FMAX + i] = py_max(S[S_ST_FMAX + i], F1[i]);
    }
    S[S_ST_TIME] += h;
    S[S_ST_TAU] += h * U[U_TAU_IN];
    for (int i = 0; i < N_MESH; i++) {
        S[S_ST_SEP + i] += h * (double)(s[i] == 0);
        S[S_ST_BACK + i] += h * (double)(s[i] == -1);
    }
    S[S_ST_MODE + mode] += h;
}

static double force_at(const double *C, const double *y0, const double *Q, double h,
                       const int64_t *s, double phase0, double w_phase, int i, double theta,
                       double *buf, double *W)
{
    dense_eval(y0, Q, h, theta, buf);
    mesh_forces(buf, s, C, phase0 + w_phase * theta * h, w_phase, W);
    return W[IDX(W_F, i, N_REL)];
}

double refined_peak(const double *C, const double *y0, const double *Q, double h,
                    const int64_t *s, double phase0, double w_phase, int i, double theta,
                    double *buf, double *W)
{
    double lo = py_max(theta - PEAK_PROBE, 0.0);
    double hi = py_min(theta + PEAK_PROBE, 1.0);
    double mid = 0.5 * (lo + hi);
    double f_lo = force_at(C, y0, Q, h, s, phase0, w_phase, i, lo, buf, W);
    double f_mid = force_at(C, y0, Q, h, s, phase0, w_phase, i, mid, buf, W);
    double f_hi = force_at(C, y0, Q, h, s, phase0, w_phase, i, hi, buf, W);
    double best = py_max(py_max(f_lo, f_mid), f_hi);
    double curvature = f_lo - 2.0 * f_mid + f_hi;
    if (curvature < 0.0) {
        double vertex = mid + 0.5 * (hi - lo) * 0.5 * (f_lo - f_hi) / curvature;
        if (0.0 <= vertex && vertex <= 1.0)
            best = py_max(best, force_at(C, y0, Q, h, s, phase0, w_phase, i, vertex, buf, W));
    }
    return best;
}

void energy_bookkeeping(double *S, const double *C, const double *U, const double *y0,
                        const double *Q, double h, const int64_t *s, double phase0,
                        double w_phase, const double *vcoef, double *buf, double *W)
{
    double damp = 0.0;
    for (int i = 0; i < N_REL; i++) {
        double damping = i < N_MESH ? C[C_CM + i] : C[C_CU + i - N_MESH];
        damp += damping * mean_of_square(vcoef, i);
    }
    S[S_ST_DAMP] += h * damp;
    double total = 0.0, error_work = 0.0;
    for (int g = 0; g < 2; g++) {
        double theta = GAUSS2_THETA[g];
        dense_eval(y0, Q, h, theta, buf);
        mesh_forces(buf, s, C, phase0 + w_phase * theta * h, w_phase, W);
        double w1, w2;
        phase_rates(buf, C, U, &w1, &w2);
        for (int i = 0; i < N_MESH; i++) {
            double f = backlash(W[IDX(W_D, i, N_REL)], s[i], C[C_B + i]);
            double phase_rate = (i == 0 || i == 2) ? w1 : w2;
            total += 0.25 * W[IDX(W_KS, i, N_REL)] * phase_rate * f * f;
            if (C[C_N_STE] > 0.0)
                error_work += 0.5 * W[IDX(W_F, i, N_REL)] * W[IDX(W_ES, i, N_REL)] * phase_rate;
        }
    }
    S[S_ST_PARAM] += h * total;
    S[S_ST_ERROR_WORK] += h * error_work;
}
