/* The interface between the FMI glue (cosimulation.c) and one component's physics
 * (governor.c, fan.c, clock.c), in the manner of modelica/Reference-FMUs: the physics knows
 * nothing of FMI, the glue nothing of any component.
 *
 * A component's C file mirrors its Python module (fmu_src/components/<name>.py) operation for
 * operation, so that the compiled FMU reproduces the pythonfmu one to rounding: the same
 * formulas in the same order, Python's min/max written as the same comparisons, the same libm
 * calls. component_build.h is generated at build time from the Python VARIABLES table
 * (fmu_src/components/c_header.py): value references, types, ranges, the build's start values
 * and the physics constants, so nothing of the table is written twice.
 */
#ifndef CROSSGEAR_COMPONENT_MODEL_H
#define CROSSGEAR_COMPONENT_MODEL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

/* printf-style arguments checked by the compiler. On mingw-w64 "printf" means msvcrt's
 * format (no %zu) while -std=c11 gives its C99 stdio, whose archetype stdio.h names
 * __MINGW_PRINTF_FORMAT (gnu_printf); elsewhere printf. */
#ifdef __MINGW_PRINTF_FORMAT
#define PRINTF_LIKE(fmt, first) __attribute__((format(__MINGW_PRINTF_FORMAT, fmt, first)))
#else
#define PRINTF_LIKE(fmt, first) __attribute__((format(printf, fmt, first)))
#endif

typedef enum { TYPE_REAL, TYPE_INTEGER, TYPE_BOOLEAN } VariableType;
typedef enum { CAUSALITY_PARAMETER, CAUSALITY_INPUT, CAUSALITY_OUTPUT } Causality;

typedef struct {
    const char *name;
    VariableType type;
    Causality causality;
    const char *unit;       /* "" when dimensionless */
    double min, max;        /* -INFINITY / INFINITY where the table gives no bound */
    double start;           /* the build's start value; 0 for an output */
} Variable;

#include "component_build.h"

#ifndef STATE_MAX            /* component_build.h may give a model a larger state */
#define STATE_MAX 4          /* numbers of a component's own state (named in its C file) */
#endif
#define MESSAGE_SIZE 1024

/* Everything a component computes with. Every variable's value sits in v by value reference;
 * Integers and Booleans are held exactly in a double (the tables' integers are below 2^31),
 * so one array is the whole set of values and an FMU state is one plain struct. */
typedef struct {
    double v[N_VARIABLES];
    double x[STATE_MAX];
    double t;                /* the model's time */
    double start_time;       /* setupExperiment's startTime */
} Model;

typedef enum { STEP_TAKEN, STEP_TAKEN_WITH_WARNING, STEP_REFUSED } StepResult;

/* ---- what each component's C file defines ---- */

/* The rules between parameters (each value is already in its range); false: `why` names the
 * offending ones. */
bool model_check_parameters(const Model *m, char why[MESSAGE_SIZE]);
/* The start state from the parameters, the inputs and m->start_time (the rules hold); false:
 * `why` says why there is none (a gear train whose torques leave a gear held by no mesh). */
bool model_initialize(Model *m, char why[MESSAGE_SIZE]);
/* An input changed on an initialized model. */
void model_set_inputs(Model *m);
/* A state was restored (fmi2SetFMUstate): it is not a start. */
void model_restored(Model *m);
/* The output slots of m->v from the parameters, the inputs and the state. */
void model_outputs(Model *m);
/* One step from the master's t by h, the inputs held; the state is unchanged unless the step
 * is taken. STEP_TAKEN_WITH_WARNING and STEP_REFUSED say why. */
StepResult model_do_step(Model *m, double t, double h, char why[MESSAGE_SIZE]);
/* A restored state's own numbers (parameters, inputs and t already checked); false: why. */
bool model_check_state(const Model *m, char why[MESSAGE_SIZE]);

/* ---- what the glue offers the physics ---- */

/* Python's repr() of a float ("0.001", "1e-05", "100.0", "nan"), for messages worded as the
 * Python slave's. A struct so that several can be formatted in one call. */
typedef struct { char text[48]; } Repr;
Repr repr(double x);
/* printf into why[MESSAGE_SIZE]. */
void explain(char why[MESSAGE_SIZE], const char *format, ...)
    PRINTF_LIKE(2, 3);
/* false with "state field NAME = VALUE is not a finite number" unless x is finite. */
bool finite_field(double x, const char *name, char why[MESSAGE_SIZE]);

/* Python's max(a, b) and min(a, b): the first argument unless the second is strictly
 * larger (smaller). fmax/fmin treat signed zeros and NaN differently. */
#ifndef CROSSGEAR_PY_MIN_MAX       /* core.h and model.h both define them */
#define CROSSGEAR_PY_MIN_MAX
static inline double py_max(double a, double b) { return b > a ? b : a; }
static inline double py_min(double a, double b) { return b < a ? b : a; }
#endif

#endif
