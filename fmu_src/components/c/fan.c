/* FanLoad's physics: fmu_src/components/fan.py operation for operation (its module
 * documentation is the model's). State: the shaft twist theta and the fan speed w_fan. */
#include <math.h>

#include "model.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846      /* math.pi (ISO C names no pi) */
#endif

enum { THETA, W_FAN, N_STATE };
_Static_assert(N_STATE <= STATE_MAX, "the fan's state fits Model.x");

#define P(name) (m->v[vr_##name])

static double drag(const Model *m, double s) {
    double d = P(K) * s * fabs(s);
    if (P(tau_0) != 0.0) d += P(tau_0) * tanh(s / P(w_eps));
    return d;
}

/* Fan.omega: the fastest rate of the linearized fan now (J > 0), may be inf. pow, not c*c:
 * Python's ** calls libm's pow (the build passes -fno-builtin-pow so gcc keeps the call). */
static double omega(const Model *m) {
    double w = P(w), wf = m->x[W_FAN];
    double slope = 2.0 * P(K) * py_max(fabs(w), fabs(wf));
    if (P(tau_0) != 0.0) {
        double near = w * wf > 0.0 ? py_min(fabs(w), fabs(wf)) : 0.0;   /* closest to zero */
        slope += P(tau_0) / P(w_eps) / pow(cosh(py_min(near / P(w_eps), 350.0)), 2.0);
    }
    double with_inertia = P(J) > 1e-300 ? 1.0 / P(J) : INFINITY;
    return py_max(sqrt(P(k_shaft) * with_inertia), (P(c_shaft) + slope) * with_inertia);
}

/* Fan.substeps: RK4 substeps for a step of h, each at most 1/20 of the natural period, at
 * least one (inf or more than MAX_SUBSTEPS: the step is refused). */
static double substeps(const Model *m, double h) {
    double need = SUBSTEPS_PER_PERIOD * h * omega(m) / (2.0 * M_PI);
    return isfinite(need) ? py_max(1.0, ceil(need)) : need;
}

static double accel(const Model *m, double w, double theta, double wf) {
    return (P(k_shaft) * theta + P(c_shaft) * (w - wf) - drag(m, wf)) / P(J);
}

bool model_check_parameters(const Model *m, char why[MESSAGE_SIZE]) {
    (void)m, (void)why;                  /* no rules beyond the ranges */
    return true;
}

bool model_initialize(Model *m, char why[MESSAGE_SIZE]) {
    (void)why;                           /* it always has a start state */
    m->t = m->start_time;
    if (P(J) > 0.0) {
        m->x[W_FAN] = P(w_start);
        m->x[THETA] = drag(m, P(w_start)) / P(k_shaft);
    } else {
        m->x[W_FAN] = P(w);
        m->x[THETA] = 0.0;
    }
    return true;
}

void model_set_inputs(Model *m) {
    if (P(J) == 0.0) m->x[W_FAN] = P(w);
}

void model_restored(Model *m) {
    (void)m;                             /* its state is all it needs */
}

void model_outputs(Model *m) {
    double w = P(w), tau;
    if (P(J) == 0.0) {
        tau = drag(m, w);
        P(w_fan) = w;
    } else {
        tau = P(k_shaft) * m->x[THETA] + P(c_shaft) * (w - m->x[W_FAN]);
        P(w_fan) = m->x[W_FAN];
    }
    P(tau) = tau;
    P(P) = tau * w;
}

StepResult model_do_step(Model *m, double t, double h, char why[MESSAGE_SIZE]) {
    model_set_inputs(m);
    if (P(J) == 0.0) {
        m->t = t + h;
        return STEP_TAKEN;
    }
    double n = substeps(m, h);
    if (!(n <= MAX_SUBSTEPS)) {
        explain(why, "a step of %s s needs %.3g RK4 substeps (each at most 1/20 of the fan's "
                "natural period %.3g s), more than %d: take a smaller communication step",
                repr(h).text, n, 2.0 * M_PI / omega(m), MAX_SUBSTEPS);
        return STEP_REFUSED;
    }
    int count = (int)n;
    double w = P(w), dt = h / count, theta = m->x[THETA], wf = m->x[W_FAN];
    for (int k = 0; k < count; k++) {
        double a1 = accel(m, w, theta, wf);
        double v1 = w - wf;
        double wf2 = wf + 0.5 * dt * a1;
        double a2 = accel(m, w, theta + 0.5 * dt * v1, wf2);
        double v2 = w - wf2;
        double wf3 = wf + 0.5 * dt * a2;
        double a3 = accel(m, w, theta + 0.5 * dt * v2, wf3);
        double v3 = w - wf3;
        double wf4 = wf + dt * a3;
        double a4 = accel(m, w, theta + dt * v3, wf4);
        double v4 = w - wf4;
        theta += dt / 6.0 * (v1 + 2.0 * v2 + 2.0 * v3 + v4);
        wf += dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
    }
    if (!(isfinite(theta) && isfinite(wf))) {
        explain(why, "the fan state became theta = %s rad, w_fan = %s rad/s", repr(theta).text,
                repr(wf).text);
        return STEP_REFUSED;
    }
    m->x[THETA] = theta;
    m->x[W_FAN] = wf;
    m->t = t + h;
    return STEP_TAKEN;
}

bool model_check_state(const Model *m, char why[MESSAGE_SIZE]) {
    if (!finite_field(m->x[THETA], "theta", why) || !finite_field(m->x[W_FAN], "w_fan", why))
        return false;
    if (P(J) == 0.0 && m->x[W_FAN] != P(w)) {
        explain(why, "state field w_fan = %s rad/s differs from w = %s rad/s, which J = 0 "
                "requires", repr(m->x[W_FAN]).text, repr(P(w)).text);
        return false;
    }
    return true;
}
