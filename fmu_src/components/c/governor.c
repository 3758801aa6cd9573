/* PIGovernor's physics: fmu_src/components/governor.py operation for operation (its module
 * documentation is the model's). State: the integrator I and the filtered speed w_f. */
#include <math.h>

#include "model.h"

enum { I, W_F, N_STATE };
_Static_assert(N_STATE <= STATE_MAX, "the governor's state fits Model.x");

#define P(name) (m->v[vr_##name])

/* Schedule.__call__: w_set(t), piecewise linear, constant outside, right-continuous. */
static double w_set_at(const Model *m, double t) {
    const double *ts = &m->v[vr_t_sched(1)], *ws = &m->v[vr_w_sched(1)];
    int n = (int)P(n_points);
    if (t < ts[0]) return ws[0];
    int j = n - 1;
    while (ts[j] > t) j--;               /* the last point at or before t */
    if (j == n - 1) return ws[j];
    double t0 = ts[j], t1 = ts[j + 1];   /* t1 > t >= t0 */
    return ws[j] + (ws[j + 1] - ws[j]) * ((t - t0) / (t1 - t0));
}

/* Schedule.integral: the midpoint rule on each linear piece of [a, b] between the
 * schedule's distinct times, summed left to right from 0.0 as Python 3.11's sum() does. */
static double w_set_integral(const Model *m, double a, double b) {
    const double *ts = &m->v[vr_t_sched(1)];
    int n = (int)P(n_points);
    double sum = 0.0, p = a;
    for (int i = 0; i < n; i++) {
        double x = ts[i];
        if ((i > 0 && x == ts[i - 1]) || !(a < x && x < b)) continue;   /* a cut once */
        sum += (x - p) * w_set_at(m, 0.5 * (p + x));
        p = x;
    }
    return sum + (b - p) * w_set_at(m, 0.5 * (p + b));
}

/* _measured: what the controller sees, w_f, or w_meas itself without a filter. */
static double measured(const Model *m) {
    return P(T_filter) > 0.0 ? m->x[W_F] : P(w_meas);
}

static double controller(const Model *m, double w_set) {
    return P(Kp) * (w_set - measured(m)) + m->x[I];
}

bool model_check_parameters(const Model *m, char why[MESSAGE_SIZE]) {
    if (P(tau_min) > P(tau_max)) {
        explain(why, "tau_min = %s N.m is above tau_max = %s N.m", repr(P(tau_min)).text,
                repr(P(tau_max)).text);
        return false;
    }
    if (!(P(tau_min) <= P(tau_start) && P(tau_start) <= P(tau_max))) {
        explain(why, "tau_start = %s N.m is outside [tau_min, tau_max] = [%s, %s] N.m",
                repr(P(tau_start)).text, repr(P(tau_min)).text, repr(P(tau_max)).text);
        return false;
    }
    int n = (int)P(n_points);
    for (int i = 2; i <= n; i++) {
        double prev = m->v[vr_t_sched(i - 1)], now = m->v[vr_t_sched(i)];
        if (now < prev) {
            explain(why, "t_sched[%d] = %s s is before t_sched[%d] = %s s: the schedule times "
                    "must not decrease over the first n_points = %d points", i, repr(now).text,
                    i - 1, repr(prev).text, n);
            return false;
        }
    }
    return true;
}

bool model_initialize(Model *m, char why[MESSAGE_SIZE]) {
    (void)why;                           /* it always has a start state */
    m->x[W_F] = P(w_meas);               /* the filter starts settled on the start speed */
    m->x[I] = P(tau_start);
    m->t = m->start_time;
    return true;
}

void model_set_inputs(Model *m) {
    (void)m;                             /* w_meas is read where it is held, in v */
}

void model_restored(Model *m) {
    (void)m;                             /* its state is all it needs */
}

void model_outputs(Model *m) {
    double w_set = w_set_at(m, m->t);
    P(tau) = py_min(py_max(controller(m, w_set), P(tau_min)), P(tau_max));
    P(w_set) = w_set;
    P(w_error) = w_set - measured(m);
}

StepResult model_do_step(Model *m, double t, double h, char why[MESSAGE_SIZE]) {
    double u = controller(m, w_set_at(m, t));
    double T = P(T_filter), w = P(w_meas), measured_integral, w_f;
    if (T > 0.0) {
        double decay = exp(-h / T);
        /* exact for w_meas held: w_f(s) = w + (w_f0 - w)*exp(-s/T) */
        measured_integral = w * h + (m->x[W_F] - w) * T * (1.0 - decay);
        w_f = w + (m->x[W_F] - w) * decay;
    } else {
        measured_integral = w * h;
        w_f = w;
    }
    double E = w_set_integral(m, t, t + h) - measured_integral;
    bool held = (u >= P(tau_max) && E > 0.0) || (u <= P(tau_min) && E < 0.0);
    if (!held) {
        double integrator = m->x[I] + P(Ki) * E;
        if (!isfinite(integrator)) {
            explain(why, "the integrator state became %s", repr(integrator).text);
            return STEP_REFUSED;
        }
        m->x[I] = integrator;
    }
    m->x[W_F] = w_f;
    m->t = t + h;
    return STEP_TAKEN;
}

bool model_check_state(const Model *m, char why[MESSAGE_SIZE]) {
    return finite_field(m->x[I], "I", why) && finite_field(m->x[W_F], "w_f", why);
}
