/* advance(): one communication step of the adaptive integration, integrator.py operation for
 * operation (core.h), and split as it is: advance() takes the state out of S and puts it back,
 * integrate() runs the loop of steps, the helpers are integrator.py's of the same names, and
 * two blocks of its _integrate are functions here (first_event, step_statistics).
 * Dormand-Prince 5(4) with error control, contact events located on the dense output and
 * landed on by a shortened step, statistics over every accepted step, the sensitivities with
 * variational on. Every array lives on the stack: an instance's whole state is S, so two
 * instances can advance in two threads. */
#include <math.h>
#include <string.h>

#include "core.h"

enum { N_ALL = N_SENS * N_Y };           /* the sensitivities: N_SENS rows of N_Y, flat */

static int inputs_finite(const double *U)
{
    for (int n = 0; n < 4; n++)
        if (!isfinite(U[n]))
            return 0;
    return 1;
}

/* K[0] = f(y) and the force rates at y, where the step before gives no last stage to reuse */
static void first_stage(const double *y, const int64_t *s, const double *C, const double *U,
                        double phase, double *K, double *w, double *F, double *dF, double *R,
                        double *buf)
{
    rhs(y, s, C, U, phase, K, 0, w);
    force_rates(y, K, 0, s, C, U, w, F, dF, R, buf);
}

static double first_step_size(const double *S, const double *C)
{
    double h = S[S_H];
    if (h <= 0.0)
        h = FIRST_STEP_PERIODS * TWO_PI / C[C_W_N];
    return h;
}

/* The result code; *stop: end the loop (at t_end with OK, or with the code); else *h_try,
 * *truncated for the next trial step, counted in *steps. */
static int trial_step_size(double t, double t_end, double h, long long *steps, int *stop,
                           double *h_try, int *truncated)
{
    double remaining = t_end - t;
    *stop = 1;
    if (remaining <= 4e-16 * py_max(fabs(t_end), 1.0))
        return OK;
    *steps += 1;
    if (*steps > MAX_STEPS_PER_CALL)
        return TOO_MANY_STEPS;
    *truncated = h >= remaining;
    *h_try = *truncated ? remaining : h;
    if (*h_try <= 1e-15 * py_max(fabs(t), 1.0))
        return STEP_TOO_SMALL;
    *stop = 0;
    return OK;
}

/* The result code and *accepted; rejected, *h is the size to try again with; accepted,
 * *h_next the size after this step. */
static int step_size_control(double err, double err_sens, int variational, double h_try,
                             double *h, double *h_next, int truncated, int *accepted)
{
    if (variational)
        err = py_max(err, err_sens);
    *accepted = 0;
    if (!isfinite(err))
        return NOT_FINITE;
    if (err > 1.0) {
        *h = h_try * py_max(MIN_FACTOR, SAFETY * pow(err, ERROR_EXPONENT));
        return OK;
    }
    double factor = err == 0.0 ? MAX_FACTOR
                               : py_min(MAX_FACTOR, SAFETY * pow(err, ERROR_EXPONENT));
    *h_next = h_try * factor;
    if (truncated)
        *h_next = py_max(*h_next, *h);
    *accepted = 1;
    return OK;
}

/* Whether to land on the first event (then *h_try is the landing step's size); *theta_limit */
static int land_on_event(double theta_event, double *h_try, double *theta_limit)
{
    if (theta_event != NO_EVENT) {
        *theta_limit = theta_event + ROOT_TIME_TOL / *h_try;
        if (theta_event > 0.0) {
            *h_try = theta_event * *h_try;
            return 1;
        }
    }
    return 0;
}

/* The first event on the dense output Q of the trial step of h: its theta (NO_EVENT: none),
 * each mesh's in theta_mesh and the state it enters in next_state. All four meshes screened on
 * three samples, located only where one has crossed. This and step_statistics() are blocks of
 * integrator.py's _integrate, written out there because an inlined numba helper that takes
 * arrays and branches costs a reference count per call (its docstring); a C call costs none. */
static double first_event(const double *y, const double *Q, double h, const double *C,
                          const double *E, double *G, const int64_t *s, const double *eps,
                          double phase, double w_phase, double *theta_mesh,
                          int64_t *next_state)
{
    sample_deltas(y, Q, h, C, E, G);
    double theta_event = NO_EVENT;
    for (int i = 0; i < N_MESH; i++) {
        theta_mesh[i] = NO_EVENT;
        next_state[i] = s[i] == 0 ? 1 : 0;
        if (may_leave(s[i], C[C_B + i], eps[i], G[IDX(0, i, N_MESH)], G[IDX(1, i, N_MESH)],
                      G[IDX(2, i, N_MESH)]))
            theta_mesh[i] = mesh_event(y, Q, h, C, i, s[i], phase, w_phase, &next_state[i]);
        theta_event = py_min(theta_event, theta_mesh[i]);
    }
    return theta_event;
}

/* The step of h taken from y added to the statistics, measured on y and its dense output Q
 * (so before y moves on); a block of _integrate (see first_event). */
static void step_statistics(double *S, const double *C, const double *U, const double *y,
                            const double *Q, double h, const int64_t *s, int mode, double phase,
                            double w_phase, const double *F0, const double *dF0,
                            const double *F1, const double *dF1, const double *E, double *EP,
                            double *EV, double *coef, double *vcoef, double *buf, double *R0,
                            double *peak_theta, double *w, int with_error, int energy)
{
    if (with_error)
        error_polynomial(E, h, EP, EV);
    accumulate(S, C, U, y, Q, h, s, mode, F0, dF0, F1, dF1, EP, EV, coef, vcoef, buf, R0,
               peak_theta);
    for (int i = 0; i < N_MESH; i++)
        if (peak_theta[i] > 0.0)
            S[S_ST_FMAX + i] = py_max(S[S_ST_FMAX + i], refined_peak(
                C, y, Q, h, s, phase, w_phase, i, peak_theta[i], buf, w));
    if (energy)
        energy_bookkeeping(S, C, U, y, Q, h, s, phase, w_phase, vcoef, buf, w);
}

/* integrator.py copies its unread one-row PH when variational is off (numba: no test) */
static void move_to_step_end(double *y, const double *y_new, double *K, double *F0,
                             double *dF0, const double *F1, const double *dF1, double *PH,
                             const double *PH_new, int variational)
{
    if (variational)
        memcpy(PH, PH_new, N_ALL * sizeof *PH);
    for (int n = 0; n < N_Y; n++) {
        y[n] = y_new[n];
        K[IDX(0, n, N_Y)] = K[IDX(N_STAGES, n, N_Y)];
    }
    for (int i = 0; i < N_MESH; i++) {
        F0[i] = F1[i];
        dF0[i] = dF1[i];
    }
}

static double advance_phase(double phase, double w_phase, double h)
{
    phase += w_phase * h;
    while (phase >= TWO_PI)
        phase -= TWO_PI;
    return phase;
}

static void rebase(double *y, double *S, double pitch)
{
    while (y[B2] > pitch || y[B2] < -pitch) {
        double sign = y[B2] > pitch ? 1.0 : -1.0;
        for (int x = 0; x < N_DOF; x++)
            y[x] += sign * RIGID_MODE[x] * pitch;
        S[S_PITCHES] += sign;
    }
}

/* Counts the event; returns the power-flow mode of the new contact states. */
static int switch_contacts(double *S, const double *C, const double *y, int64_t *s,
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
    S[S_N_EVENTS] += 1.0;
    return power_flow_mode(s[0], s[1], s[2], s[3]);
}

/* The loop of steps on the state y, s, PH; the result code, and t, phase, h, n_rhs in out[]. */
static int integrate(double *S, const double *C, const double *U, double t_end, double *y,
                     int64_t *s, double *PH, int variational, double out[4])
{
    double K[(N_STAGES + 1) * N_Y], Q[N_DENSE * N_Y], y_new[N_Y], y_stage[N_Y], e[N_Y];
    double buf[N_Y], w[N_W * N_REL] = {0.0}, R0[2 * N_REL], R1[2 * N_REL], RE[2 * N_REL];
    double F0[N_MESH], dF0[N_MESH], F1[N_MESH], dF1[N_MESH], peak_theta[N_MESH];
    double coef[N_COEF * N_REL], vcoef[N_COEF * N_REL], EP[N_COEF * N_REL] = {0.0};
    double EV[N_COEF * N_REL] = {0.0}, G[3 * N_MESH], theta_mesh[N_MESH], eps[N_MESH];
    double E[N_ERROR_SAMPLES * N_MESH] = {0.0}, PH_new[N_ALL], KP[(N_STAGES + 1) * N_ALL];
    double z_sens[N_ALL], w_sens[N_W * N_REL] = {0.0}, k_eff[N_MESH], k_phase[N_MESH];
    double c_phase[N_MESH] = {0.0}, f_force[N_MESH] = {0.0};
    int64_t next_state[N_MESH];
    for (int i = 0; i < N_MESH; i++)
        eps[i] = hysteresis(C, i);
    double t = S[S_T], phase = S[S_PHASE], h = first_step_size(S, C), pitch = C[C_PITCH];
    int mode = power_flow_mode(s[0], s[1], s[2], s[3]);
    double w_phase = prescribed_rate(C, U);
    int energy = C[C_ENERGY_BOOKKEEPING] != 0.0, with_error = C[C_N_STE] > 0.0;
    first_stage(y, s, C, U, phase, K, w, F0, dF0, R0, buf);
    double n_rhs = 1, err_sens = 0.0, h_try = h, h_next = h;
    double theta_event = NO_EVENT, theta_limit = 0.0;
    int status = OK, landing = 0, truncated = 0, stop, accepted;
    long long steps = 0;
    while (t < t_end) {
        if (!landing) {
            status = trial_step_size(t, t_end, h, &steps, &stop, &h_try, &truncated);
            if (stop) break;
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
            status = step_size_control(err, err_sens, variational, h_try, &h, &h_next,
                                       truncated, &accepted);
            if (status != OK) break;
            if (!accepted) {
                S[S_N_REJECT] += 1.0;
                continue;
            }
        }
        dense_coefficients(K, Q);
        if (with_error)
            error_samples(y, Q, h_try, C, phase, w_phase, E);
        if (!landing) {
            theta_event = first_event(y, Q, h_try, C, E, G, s, eps, phase, w_phase,
                                      theta_mesh, next_state);
            landing = land_on_event(theta_event, &h_try, &theta_limit);
            if (landing) continue;
        }
        double h_taken = (theta_event == NO_EVENT || landing) ? h_try : 0.0;
        if (h_taken > 0.0) {
            step_statistics(S, C, U, y, Q, h_taken, s, mode, phase, w_phase, F0, dF0, F1, dF1,
                            E, EP, EV, coef, vcoef, buf, R0, peak_theta, w, with_error, energy);
            move_to_step_end(y, y_new, K, F0, dF0, F1, dF1, PH, PH_new, variational);
        }
        landing = 0;
        if (theta_event != NO_EVENT)
            mode = switch_contacts(S, C, y, s, theta_mesh, next_state, theta_limit,
                                   phase + w_phase * h_taken);
        t = (truncated && theta_event == NO_EVENT) ? t_end : t + h_taken;
        phase = advance_phase(phase, w_phase, h_taken);
        if (y[B2] > pitch || y[B2] < -pitch)
            rebase(y, S, pitch);
        if (theta_event != NO_EVENT) {
            first_stage(y, s, C, U, phase, K, w, F0, dF0, R0, buf);
            n_rhs += 1;
        }
        h = h_next;
        S[S_N_STEPS] += 1.0;
    }
    out[0] = t, out[1] = phase, out[2] = h, out[3] = n_rhs;
    return status;
}

int advance(double *S, const double *C, const double *U, double t_end)
{
    if (!inputs_finite(U))
        return BAD_INPUT;
    double y[N_Y];
    memcpy(y, S + S_Y, sizeof y);
    int64_t s[N_MESH];
    for (int i = 0; i < N_MESH; i++)
        s[i] = (int64_t)S[S_MODE + i];
    int variational = C[C_VARIATIONAL] != 0.0;
    double PH[N_ALL], out[4];
    if (variational)
        memcpy(PH, S + S_PHI, sizeof PH);
    int status = integrate(S, C, U, t_end, y, s, PH, variational, out);
    S[S_T] = out[0];
    memcpy(S + S_Y, y, sizeof y);
    for (int i = 0; i < N_MESH; i++)
        S[S_MODE + i] = (double)s[i];
    S[S_PHASE] = out[1];
    S[S_H] = out[2];
    if (variational)
        memcpy(S + S_PHI, PH, sizeof PH);
    S[S_N_RHS] += out[3];
    return status;
}
