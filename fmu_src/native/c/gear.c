/* The gear train as a model of the shared FMI glue (fmu_src/components/c/model.h,
 * cosimulation.c): fmu_src/crossgear_core/model.py's GearTrain and the thin part of its
 * pythonfmu slave (fmu_src/slave_template.py) in C, on the C core (core.h, core_start.h).
 *
 * The values of the FMU's variables sit in m->v by value reference; the core computes on its
 * flat arrays P, U, S, C, O (layout.py), gathered from v and scattered back through the slot
 * tables of component_build.h (PARAMETER_VR, INPUT_VR, OUTPUT_VR: slot -> value reference,
 * generated from variables.py). m->x holds what the Python model keeps besides the values:
 * the integrator state S, the constants C derived at initialization, the inputs the start
 * state was computed for and whether the first step still has to compare them. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "core_start.h"
#include "model.h"

enum {
    X_S = 0,                              /* S: the integrator state, N_S numbers */
    X_C = X_S + N_S,                      /* C: derive_constants(P) at initialization */
    X_START_U = X_C + N_C,                /* U at initialization */
    X_CHECK_START = X_START_U + N_INPUTS, /* 1 until the first step compared the inputs */
    X_END
};
_Static_assert(X_END <= STATE_MAX, "the gear's state fits Model.x");
_Static_assert(sizeof PARAMETER_VR / sizeof PARAMETER_VR[0] == N_PARAMETERS &&
               sizeof INPUT_VR / sizeof INPUT_VR[0] == N_INPUTS &&
               sizeof OUTPUT_VR / sizeof OUTPUT_VR[0] == N_OUTPUTS,
               "component_build.h's slot tables are those of core_tables.h");

static void gather_parameters(const Model *m, double *P) {
    for (int k = 0; k < N_PARAMETERS; k++) P[k] = m->v[PARAMETER_VR[k]];
}

static void gather_inputs(const Model *m, double *U) {
    for (int k = 0; k < N_INPUTS; k++) U[k] = m->v[INPUT_VR[k]];
}

/* model.py's _derived_constants for the FMU: no energy bookkeeping */
static bool constants_of(const Model *m, double *C, char why[MESSAGE_SIZE]) {
    double P[N_PARAMETERS];
    gather_parameters(m, P);
    if (!derive_constants(P, C, why, MESSAGE_SIZE)) return false;
    C[C_ENERGY_BOOKKEEPING] = 0.0;
    return true;
}

bool model_check_parameters(const Model *m, char why[MESSAGE_SIZE]) {
    double C[N_C];
    return constants_of(m, C, why);
}

/* GearTrain.initialize: the start state of docs/model.md §4 under the present inputs */
bool model_initialize(Model *m, char why[MESSAGE_SIZE]) {
    double P[N_PARAMETERS], U[N_INPUTS], y[N_Y], phase = 0.0;
    double *S = m->x + X_S, *C = m->x + X_C;
    int64_t modes[N_MESH];
    if (!constants_of(m, C, why)) return false;
    gather_parameters(m, P);
    gather_inputs(m, U);
    memset(S, 0, sizeof(double) * N_S);
    S[S_T] = m->start_time;
    int found = 1;
    if (P[P_START_STATE] == 0)
        found = static_state(C, U, P[P_W_START], y, modes);
    else if (P[P_START_STATE] == 1)
        found = quasi_static_state(C, U, P[P_W_START], U[U_F_MESH], y, modes);
    else
        given_state(C, P, U[U_F_MESH], y, modes, &phase);
    if (!found) {
        explain(why, "no static start equilibrium under tau_in = %g, tau_load1 = %g, "
                "tau_load2 = %g N.m: a gear would be held by no mesh (every mesh of it "
                "separates); set torques that load the teeth before exitInitializationMode",
                U[U_TAU_IN], U[U_TAU_L1], U[U_TAU_L2]);
        return false;
    }
    memcpy(S + S_Y, y, sizeof y);
    for (int i = 0; i < N_MESH; i++) S[S_MODE + i] = (double)modes[i];
    S[S_PHASE] = phase;
    if (C[C_VARIATIONAL] != 0.0) start_sensitivities(S, C, U);
    reset_statistics(S, C, U);
    memcpy(m->x + X_START_U, U, sizeof U);
    m->x[X_CHECK_START] = 1.0;
    m->t = S[S_T];
    return true;
}

void model_set_inputs(Model *m) {
    (void)m;                              /* the inputs are read where they are held, in v */
}

void model_restored(Model *m) {
    m->x[X_CHECK_START] = 0.0;            /* a restored state is not a start */
}

void model_outputs(Model *m) {
    double U[N_INPUTS], O[N_OUTPUTS];
    gather_inputs(m, U);
    memset(O, 0, sizeof O);
    fill_outputs(m->x + X_S, m->x + X_C, U, O);
    for (int k = 0; k < N_OUTPUTS; k++) m->v[OUTPUT_VR[k]] = O[k];
}

/* GearTrain.inputs_changed_since_start, as the slave's warning: the inputs the start state
 * depends on that differ now from their values at initialization; false if none did. */
static bool start_inputs_changed(const Model *m, const double *U, char why[MESSAGE_SIZE]) {
    static const char *const NAMES[4] = {"tau_in", "tau_load1", "tau_load2", "f_mesh"};
    const int SLOTS[4] = {U_TAU_IN, U_TAU_L1, U_TAU_L2, U_F_MESH};
    const double *start = m->x + X_START_U;
    bool prescribed_quasi_static = m->v[PARAMETER_VR[P_START_STATE]] == 1 &&
                                   m->v[PARAMETER_VR[P_SOURCE]] == 0;
    char names[128] = "";
    for (int k = 0; k < (prescribed_quasi_static ? 4 : 3); k++) {
        if (U[SLOTS[k]] == start[SLOTS[k]]) continue;
        size_t used = strlen(names);
        snprintf(names + used, sizeof names - used, "%s%s", used ? ", " : "", NAMES[k]);
    }
    if (!names[0]) return false;
    explain(why, "%s changed between exitInitializationMode and the first doStep: the start "
            "state was computed for the earlier values, so the train starts out of "
            "equilibrium (an impact); set these inputs before exitInitializationMode", names);
    return true;
}

/* integrator.status_message */
static void integrator_failure(int status, double t, char why[MESSAGE_SIZE]) {
    switch (status) {
        case STEP_TOO_SMALL:
            explain(why, "the integrator's step size fell below round-off at t = %.9g s "
                    "(tolerances too tight, or the state diverged)", t);
            break;
        case NOT_FINITE:
            explain(why, "the state became non-finite at t = %.9g s", t);
            break;
        case TOO_MANY_STEPS:
            explain(why, "more than 5e7 internal steps in one communication step at "
                    "t = %.9g s", t);
            break;
        case BAD_INPUT:
            explain(why, "an input is not finite at t = %.9g s", t);
            break;
        default:
            explain(why, "integrator status %d", status);
    }
}

/* GearTrain.do_step from the master's t (checked by the glue against m->t) by h */
StepResult model_do_step(Model *m, double t, double h, char why[MESSAGE_SIZE]) {
    double U[N_INPUTS], *S = m->x + X_S;
    const double *C = m->x + X_C;
    gather_inputs(m, U);
    bool warned = false;
    if (m->x[X_CHECK_START] != 0.0) {
        m->x[X_CHECK_START] = 0.0;
        warned = start_inputs_changed(m, U, why);
    }
    if (U[U_RESET] != 0.0) reset_statistics(S, C, U);
    double before[N_S];
    memcpy(before, S, sizeof before);
    /* to the master's t + h, not now + h: the model's time then follows the master's
     * communication points exactly, with no drift from accumulated round-off */
    int status = advance(S, C, U, t + h);
    if (status != OK) {
        char failure[MESSAGE_SIZE];
        integrator_failure(status, S[S_T], failure);
        memcpy(S, before, sizeof before);  /* back to the step's start, for a retry */
        if (warned) {
            char warning[MESSAGE_SIZE];
            memcpy(warning, why, sizeof warning);
            explain(why, "%s (and: %s)", failure, warning);
        } else {
            memcpy(why, failure, MESSAGE_SIZE);
        }
        return STEP_REFUSED;
    }
    m->t = S[S_T];
    return warned ? STEP_TAKEN_WITH_WARNING : STEP_TAKEN;
}

/* model.py's _check_integrator_state, and what the FMU state holds besides S: the bounds
 * advance() relies on (a phase of 1e300 would wrap one turn at a time), the constants those
 * of the parameters (never trusted from the state), the time the glue holds that of S. */
bool model_check_state(const Model *m, char why[MESSAGE_SIZE]) {
    const double *S = m->x + X_S, *C = m->x + X_C;
    for (int k = 0; k < X_END; k++) {
        if (!isfinite(m->x[k])) {
            /* named by what x holds: S (the integrator state), C, the start inputs, a flag */
            const char *field = k < X_C ? "S" : k < X_START_U ? "C"
                                : k < X_CHECK_START ? "start_U" : "check_start";
            int first = k < X_C ? X_S : k < X_START_U ? X_C
                        : k < X_CHECK_START ? X_START_U : X_CHECK_START;
            explain(why, "state field %s[%d] = %s is not a finite number", field, k - first,
                    repr(m->x[k]).text);
            return false;
        }
    }
    double derived[N_C];
    if (!constants_of(m, derived, why)) return false;
    if (memcmp(derived, C, sizeof derived) != 0) {
        explain(why, "state: its derived constants are not those of its parameters");
        return false;
    }
    if (m->t != S[S_T]) {
        explain(why, "state: t = %s s is not the integrator's time %s s", repr(m->t).text,
                repr(S[S_T]).text);
        return false;
    }
    if (!(0.0 <= S[S_PHASE] && S[S_PHASE] < TWO_PI)) {
        explain(why, "state: mesh phase %s rad is outside [0, 2 pi)", repr(S[S_PHASE]).text);
        return false;
    }
    for (int i = 0; i < N_MESH; i++) {
        double mode = S[S_MODE + i];
        if (mode != -1.0 && mode != 0.0 && mode != 1.0) {
            explain(why, "state: contact modes [%s, %s, %s, %s] are not -1, 0 or 1",
                    repr(S[S_MODE]).text, repr(S[S_MODE + 1]).text, repr(S[S_MODE + 2]).text,
                    repr(S[S_MODE + 3]).text);
            return false;
        }
    }
    double pitch = C[C_PITCH];
    if (fabs(S[S_Y + B2]) > pitch * (1.0 + 1e-9)) {
        explain(why, "state: pinion coordinate %s m is more than a pitch (%g m) from the "
                "origin", repr(S[S_Y + B2]).text, pitch);
        return false;
    }
    if (m->x[X_CHECK_START] != 0.0 && m->x[X_CHECK_START] != 1.0) {
        explain(why, "state: the first-step flag is %s, not 0 or 1",
                repr(m->x[X_CHECK_START]).text);
        return false;
    }
    return true;
}
