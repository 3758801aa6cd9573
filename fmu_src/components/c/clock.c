/* WindowClock's physics: fmu_src/components/clock.py operation for operation (its module
 * documentation is the model's). State: the completed windows, the reset pulse, and whether a
 * step has passed a boundary without ending on it (warned once). */
#include <math.h>

#include "model.h"

enum { INDEX, RESET, CROSSED, N_STATE };
_Static_assert(N_STATE <= STATE_MAX, "the clock's state fits Model.x");

#define P(name) (m->v[vr_##name])

/* position(): completed windows after `elapsed` seconds, and whether on a boundary. Python's
 * round() rounds half to even, as nearbyint in the default rounding mode. */
static double position(double elapsed, double window, bool *on_boundary) {
    double x = elapsed / window;
    double k = nearbyint(x);
    *on_boundary = k >= 1 && fabs(x - k) <= REL_TOL * k;
    if (*on_boundary) return k;
    double completed = floor(x);
    return completed > 0 ? completed : 0.0;
}

bool model_check_parameters(const Model *m, char why[MESSAGE_SIZE]) {
    (void)m, (void)why;                  /* no rules beyond the range of window */
    return true;
}

bool model_initialize(Model *m, char why[MESSAGE_SIZE]) {
    (void)why;                           /* it always has a start state */
    m->t = m->start_time;
    m->x[INDEX] = 0.0;
    m->x[RESET] = 0.0;
    m->x[CROSSED] = 0.0;
    return true;
}

void model_set_inputs(Model *m) {
    (void)m;                             /* the clock has no inputs */
}

void model_restored(Model *m) {
    (void)m;                             /* its state is all it needs */
}

void model_outputs(Model *m) {
    P(reset) = m->x[RESET];
    P(window_index) = m->x[INDEX];
}

StepResult model_do_step(Model *m, double t, double h, char why[MESSAGE_SIZE]) {
    double end = t + h;
    bool on_boundary;
    double index = position(end - m->start_time, P(window), &on_boundary);
    if (!(index <= INDEX_MAX)) {         /* an infinite count too (Python: OverflowError) */
        explain(why, "window %.0f at t = %s s is past the largest window_index %d", index,
                repr(end).text, INDEX_MAX);
        return STEP_REFUSED;
    }
    double completed = py_max(index, m->x[INDEX]);
    StepResult result = STEP_TAKEN;
    if (completed > m->x[INDEX] && !on_boundary && m->x[CROSSED] == 0.0) {
        m->x[CROSSED] = 1.0;
        explain(why, "the step from t = %s s to %s s passes the window boundary at %s s "
                "without ending on it: reset cannot fire there (choose a step that divides "
                "window)", repr(t).text, repr(end).text,
                repr(m->start_time + completed * P(window)).text);
        result = STEP_TAKEN_WITH_WARNING;
    }
    m->x[RESET] = on_boundary && completed > m->x[INDEX] ? 1.0 : 0.0;
    m->x[INDEX] = completed;
    m->t = end;
    return result;
}

bool model_check_state(const Model *m, char why[MESSAGE_SIZE]) {
    double index = m->x[INDEX];
    if (!(index >= 0 && index <= INDEX_MAX && index == floor(index))) {
        explain(why, "state field index = %s is not a window count in [0, %d]",
                repr(index).text, INDEX_MAX);
        return false;
    }
    if (m->x[RESET] != 0.0 && m->x[RESET] != 1.0) {
        explain(why, "state field reset = %s is not true or false", repr(m->x[RESET]).text);
        return false;
    }
    if (m->x[CROSSED] != 0.0 && m->x[CROSSED] != 1.0) {
        explain(why, "state field crossed = %s is not true or false", repr(m->x[CROSSED]).text);
        return false;
    }
    if (m->t < m->start_time) {
        explain(why, "state field t = %s s is before the start time %s s", repr(m->t).text,
                repr(m->start_time).text);
        return false;
    }
    bool on_boundary;
    double expected = position(m->t - m->start_time, P(window), &on_boundary);
    if (index != expected) {
        explain(why, "state field index = %.0f disagrees with t = %s s: %.0f windows of %s s "
                "completed by then", index, repr(m->t).text, expected, repr(P(window)).text);
        return false;
    }
    return true;
}
