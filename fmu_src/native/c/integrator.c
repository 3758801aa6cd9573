/* advance(): one communication step of the adaptive integration, integrator.py operation for
 * operation (core.h): Dormand-Prince 5(4) with error control, contact events located on the
 * dense output and landed on by a shortened step, statistics over every accepted step, the
 * sensitivities with variational on. Every array lives on the stack: an instance's whole
 * state is S, so two instances can advance in two threads. */
#include <math.h>
#include <string.h>

#include "core.h"

static void rebase(double *y, double *S, double pitch)
{
    while (y[B2] > pitch || y[B2] < -pitch) {
        double sign = y[B2] > pitch ? 1.0 : -1.0;
        for (int x = 0; x < N_DOF; x++)
            y[x] += sign * RIGID_MODE[x] * pitch;
        S[S_PITCHES] += sign;
    }
}

static void switch_contacts(double *S, const double *C, const double *y, int64_t *s,
                            const double *theta_mesh, const int64_t *next_state,
                            double theta_limit, double phase)
{
    double no_step[N_DENSE * N_Y];
    memset(no_step, 0, sizeof no_step);
    for (int i = 0; i < N_MESH; i++) {
        int64_t new_state = next_state[i];
        if (theta_mesh[i] > theta_limit) {
            double theta_i = mesh_event(y, no_step, 1.0, C, i, s[i], phase, 0.0, &new_state);
            if (theta_i != 0.0)
                continue;
        }
        if (s[i] == 0)
            S[S_ST_IMP + i] += 1.0;
        s[i] = new_state;
    }
}

int advance(double *S, const double *C, const double *U, double t_end)
{
    for (int n = 0; n < 4; n++)
        if (!isfinite(U[n]))
            return BAD_INPUT;
    double t = S[S_T];
    double y[N_Y];
    memcpy(y, S + S_Y, sizeof y);
    int64_t s[N_MESH];
    for (int i = 0; i < N_MESH; i++)
        s[i] = (int64_t)S[S_MODE + i];
    int mode = power_flow_mode(s[0], s[1], s[2], s[3]);
    double phase = S[S_PHASE];
    double w_phase = prescribed_rate(C, U);
    double pitch = C[C_PITCH];

    double K[(N_STAGES + 1) * N_Y], Q[N_DENSE * N_Y], y_new[N_Y], y_stage[N_Y], e[N_Y];
    double buf[N_Y], w[N_W * N_REL], R0[2 * N_REL], R1[2 * N_REL], RE[2 * N_REL];
    double G[3 * N_MESH], theta_mesh[N_MESH], peak_theta[N_MESH];
    double F0[N_MESH], dF0[N_MESH], F1[N_MESH], dF1[N_MESH];
    double coef[N_COEF * N_REL], vcoef[N_COEF * N_REL], eps[N_MESH];
    int64_t next_state[N_MESH];
    memset(w, 0, sizeof w);
    for (int i = 0; i < N_MESH; i++)
        eps[i] = hysteresis(C, i);
    int energy = C[C_ENERGY_BOOKKEEPING] != 0.0;
    /* the transmission error on the dense output (events, statistics): zeros without one */
    int with_error = C[C_N_STE] > 0.0;
    double E[N_ERROR_SAMPLES * N_MESH], EP[N_COEF * N_REL], EV[N_COEF * N_REL];
    memset(E, 0, sizeof E);
    memset(EP, 0, sizeof EP);
    memset(EV, 0, sizeof EV);
    int variational = C[C_VARIATIONAL] != 0.0;
    enum { N_ALL = N_SENS * N_Y };
    double PH[N_ALL], PH_new[N_ALL], KP[(N_STAGES + 1) * N_ALL], z_sens[N_ALL];
    double k_eff[N_MESH], k_phase[N_MESH], w_sens[N_W * N_REL];
    double c_phase[N_MESH] = {0.0}, f_force[N_MESH] = {0.0};
    double err_sens = 0.0;
    memset(w_sens, 0, sizeof w_sens);
    if (variational)
        memcpy(PH, S + S_PHI, sizeof PH);

    double h = S[S_H];
    if (h <= 0.0)
        h = FIRST_STEP_PERIODS * TWO_PI / C[C_W_N];
    rhs(y, s, C, U, phase, K, 0, w);
    force_rates(y, K, 0, s, C, U, w, F0, dF0, R0, buf);
    double n_rhs = 1;
    int status = OK;
    long long steps = 0;
    int landing = 0, truncated = 0;
    double h_try = h, h_next = h, theta_event = NO_EVENT, theta_limit = 0.0;
    while (t < t_end) {
        if (landing) {
            h_try = theta_event * h_try;
        } else {
            double remaining = t_end - t;
            if (remaining <= 4e-16 * py_max(fabs(t_end), 1.0))
                break;
            steps += 1;
            if (steps > MAX_STEPS_PER_CALL) {
                status = TOO_MANY_STEPS;
                break;
            }
            truncated = h >= remaining;
            h_try = truncated ? remaining : h;
            if (h_try <= 1e-15 * py_max(fabs(t), 1.0)) {
                status = STEP_TOO_SMALL;
                break;
            }
        }
        rk_step(y, s, C, U, phase, w_phase, h_try, K, y_new, y_stage, w);
        force_rates(y_new, K, N_STAGES, s, C, U, w, F1, dF1, R0, buf);
        n_rhs += N_STAGES;
        if (variational)
            err_sens = sensitivity_step(y, y_new, K, s, C, U, phase, w_phase, h_try, PH,
                                        PH_new, KP, y_stage, z_sens, w_sens, k_eff, k_phase,
                                        c_phase, f_force);
        if (!landing) {
            double err = error_norm(y, y_new, K, h_try, C, e, R0, R1, RE);
            if (variational)
                err = py_max(err, err_sens);
            if (!isfinite(err)) {
                status = NOT_FINITE;
                break;
            }
            if (err > 1.0) {
                h = h_try * py_max(MIN_FACTOR, SAFETY * pow(err, ERROR_EXPONENT));
                S[S_N_REJECT] += 1.0;
                continue;
            }
            double factor = err == 0.0 ? MAX_FACTOR
                                       : py_min(MAX_FACTOR, SAFETY * pow(err, ERROR_EXPONENT));
            h_next = h_try * factor;
            if (truncated)
                h_next = py_max(h_next, h);
        }

        dense_coefficients(K, Q);
        if (with_error)
            error_samples(y, Q, h_try, C, phase, w_phase, E);
        if (!landing) {
            sample_deltas(y, Q, h_try, C, E, G);
            theta_event = NO_EVENT;
            for (int i = 0; i < N_MESH; i++) {
                theta_mesh[i] = NO_EVENT;
                next_state[i] = s[i] == 0 ? 1 : 0;
                if (may_leave(s[i], C[C_B + i], eps[i], G[IDX(0, i, N_MESH)],
                              G[IDX(1, i, N_MESH)], G[IDX(2, i, N_MESH)]))
                    theta_mesh[i] = mesh_event(y, Q, h_try, C, i, s[i], phase, w_phase,
                                               &next_state[i]);
                theta_event = py_min(theta_event, theta_mesh[i]);
            }
            if (theta_event != NO_EVENT) {
                theta_limit = theta_event + ROOT_TIME_TOL / h_try;
                if (theta_event > 0.0) {
                    landing = 1;
                    continue;
                }
            }
        }
        double h_taken = (theta_event == NO_EVENT || landing) ? h_try : 0.0;
        if (h_taken > 0.0) {
            if (with_error)
                error_polynomial(E, h_taken, EP, EV);
            accumulate(S, C, U, y, Q, h_taken, s, mode, F0, dF0, F1, dF1, EP, EV, coef, vcoef,
                       buf, R0, peak_theta);
            for (int i = 0; i < N_MESH; i++)
                if (peak_theta[i] > 0.0)
                    S[S_ST_FMAX + i] = py_max(S[S_ST_FMAX + i], refined_peak(
                        C, y, Q, h_taken, s, phase, w_phase, i, peak_theta[i], buf, w));
            if (energy)
                energy_bookkeeping(S, C, U, y, Q, h_taken, s, phase, w_phase, vcoef, buf, w);
            if (variational)
                memcpy(PH, PH_new, sizeof PH);
            for (int n = 0; n < N_Y; n++) {
                y[n] = y_new[n];
                K[IDX(0, n, N_Y)] = K[IDX(N_STAGES, n, N_Y)];
            }
            for (int i = 0; i < N_MESH; i++) {
                F0[i] = F1[i];
                dF0[i] = dF1[i];
            }
        }
        landing = 0;
        if (theta_event != NO_EVENT) {
            switch_contacts(S, C, y, s, theta_mesh, next_state, theta_limit,
                            phase + w_phase * h_taken);
            mode = power_flow_mode(s[0], s[1], s[2], s[3]);
            S[S_N_EVENTS] += 1.0;
        }
        t = (truncated && theta_event == NO_EVENT) ? t_end : t + h_taken;
        phase += w_phase * h_taken;
        while (phase >= TWO_PI)
            phase -= TWO_PI;
        if (y[B2] > pitch || y[B2] < -pitch)
            rebase(y, S, pitch);
        if (theta_event != NO_EVENT) {
            rhs(y, s, C, U, phase, K, 0, w);
            force_rates(y, K, 0, s, C, U, w, F0, dF0, R0, buf);
            n_rhs += 1;
        }
        h = h_next;
        S[S_N_STEPS] += 1.0;
    }

    S[S_T] = t;
    memcpy(S + S_Y, y, sizeof y);
    for (int i = 0; i < N_MESH; i++)
        S[S_MODE + i] = (double)s[i];
    S[S_PHASE] = phase;
    S[S_H] = h;
    if (variational)
        memcpy(S + S_PHI, PH, sizeof PH);
    S[S_N_RHS] += n_rhs;
    return status;
}
