/* The FMI 2.0 co-simulation functions of the compiled component FMUs (PIGovernor, FanLoad,
 * WindowClock), shared by all three and knowing nothing of any: a component is its variable
 * table (component_build.h, generated) and its physics (model.h's functions, one C file).
 *
 * In the manner of modelica/Reference-FMUs and mirroring the pythonfmu slave
 * (fmu_src/components/slave_template.py), whose messages it words the same way:
 *
 * - every entry point returns a status and first checks its instance and arguments (a null
 *   pointer, an unknown value reference, a variable of another type: fmi2Error, logged with
 *   the argument, nothing changed) and the instance's mode: instantiated -> initialization
 *   mode -> step mode -> terminated, each call allowed where FMI 2.0's state machine allows it;
 * - a refused value (NaN or infinite, out of range, not an integer, a fixed parameter after
 *   initialization) is fmi2Error with a message naming the variable, the value and the allowed
 *   range, and the instance is *refused*: exitInitializationMode and doStep refuse until
 *   fmi2Reset or a valid FMU state is restored (pythonfmu 0.7 can only log the refusal and
 *   return fmi2OK; a C FMU returns what happened);
 * - a step that does not start at the model's time, is not positive or passes stopTime is
 *   fmi2Error; a step the physics cannot take is fmi2Discard with its reason, the state kept;
 * - outputs are computed lazily (a flag cleared by setters and steps); in initialization mode
 *   they are those of a model initialized aside from the present parameters and inputs;
 * - an FMU state is one plain struct with a header (magic, version, component id = the
 *   build's uid, size) checked on deserialization, and every value checked again when it is
 *   set, so a corrupt or foreign state is fmi2Error and the instance keeps its own. States are
 *   owned by the instance that made them (a list), so a pointer that is not one of them is
 *   refused instead of read.
 *
 * Messages of status warning and above always reach the logger: they explain a status the
 * call returns. Memory comes from calloc/free (canNotUseMemoryManagementFunctions="true").
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

_Static_assert(sizeof(fmi2Integer) == 4, "fmi2Integer holds the tables' integers");

static const Variable VARIABLES[N_VARIABLES] = VARIABLE_TABLE;

#define INSTANCE_MAGIC 0x43475449u   /* "CGTI": a live instance of this library */
#define STATE_MAGIC 0x43475453u      /* "CGTS" */
#define STATE_VERSION 1u

typedef enum {
    INSTANTIATED = 1 << 0,
    INITIALIZATION_MODE = 1 << 1,
    STEP_MODE = 1 << 2,
    TERMINATED = 1 << 3,
} Mode;

#define ANY_MODE (INSTANTIATED | INITIALIZATION_MODE | STEP_MODE | TERMINATED)
#define GET_MODES (INITIALIZATION_MODE | STEP_MODE | TERMINATED)
#define SET_MODES (INSTANTIATED | INITIALIZATION_MODE | STEP_MODE)

static const char *const CATEGORIES[] = {"logStatusWarning", "logStatusDiscard",
                                         "logStatusError", "logStatusFatal", "logAll"};
#define N_CATEGORIES (sizeof CATEGORIES / sizeof CATEGORIES[0])
#define LOG_ALL 4

/* What an FMU state holds: as the Python slave's state, the mode (whether initialized), the
 * start time, every value and the physics' state; not stopTime, the refusal or the logging. */
typedef struct {
    uint32_t magic;
    uint32_t version;
    uint64_t component_id;
    uint64_t size;
    int32_t mode;
    Model model;
} Snapshot;

typedef struct StateNode {
    struct StateNode *next;
    Snapshot snapshot;
} StateNode;

typedef struct {
    uint32_t magic;
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    bool logging_on;
    unsigned categories;         /* bit i: CATEGORIES[i] enabled */
    Mode mode;
    bool has_stop_time;
    double stop_time;
    bool outputs_valid;
    bool outputs_shown;          /* false: the outputs are 0 for want of a consistent state */
    bool refused;
    char refusal[MESSAGE_SIZE];  /* the first refused value */
    Model model;
    StateNode *states;
} Instance;

/* ---- messages -------------------------------------------------------------------------- */

void explain(char why[MESSAGE_SIZE], const char *format, ...) {
    va_list args;
    va_start(args, format);
    vsnprintf(why, MESSAGE_SIZE, format, args);
    va_end(args);
}

Repr repr(double x) {
    Repr r;
    if (isnan(x) || isinf(x)) {
        snprintf(r.text, sizeof r.text, "%s", isnan(x) ? "nan" : x > 0 ? "inf" : "-inf");
        return r;
    }
    char e[40];
    int digits;
    for (digits = 1; digits < 17; digits++) {       /* the fewest that read back as x */
        snprintf(e, sizeof e, "%.*e", digits - 1, x);
        if (strtod(e, NULL) == x) break;
    }
    snprintf(e, sizeof e, "%.*e", digits - 1, x);   /* [-]d[.ddd]e(+|-)XX */
    const char *p = e, *sign = "";
    if (*p == '-') {
        sign = "-";
        p++;
    }
    char d[24];
    int n = 0;
    for (; *p != 'e'; p++)
        if (*p != '.') d[n++] = *p;
    d[n] = '\0';
    int exponent = atoi(p + 1);
    /* Python writes fixed notation for decimal exponents -4..15, and a float with ".0" */
    if (exponent < -4 || exponent >= 16)
        snprintf(r.text, sizeof r.text, "%s%c%s%se%c%02d", sign, d[0], n > 1 ? "." : "", d + 1,
                 exponent < 0 ? '-' : '+', abs(exponent));
    else if (exponent < 0)
        snprintf(r.text, sizeof r.text, "%s0.%.*s%s", sign, -exponent - 1, "000", d);
    else if (n <= exponent + 1)
        snprintf(r.text, sizeof r.text, "%s%s%.*s.0", sign, d, exponent + 1 - n,
                 "000000000000000");
    else
        snprintf(r.text, sizeof r.text, "%s%.*s.%s", sign, exponent + 1, d, d + exponent + 1);
    return r;
}

bool finite_field(double x, const char *name, char why[MESSAGE_SIZE]) {
    if (isfinite(x)) return true;
    explain(why, "state field %s = %s is not a finite number", name, repr(x).text);
    return false;
}

/* pythonfmu's log categories, as its modelDescription declares them */
static unsigned category_of(fmi2Status status) {
    switch (status) {
        case fmi2Warning: return 0;
        case fmi2Discard: return 1;
        case fmi2Error: return 2;
        case fmi2Fatal: return 3;
        default: return LOG_ALL;
    }
}

/* The logger's message is a printf format: a '%' of ours is doubled. */
static void escape_percent(const char *text, char *out, size_t size) {
    size_t j = 0;
    for (size_t i = 0; text[i] && j + 2 < size; i++) {
        if (text[i] == '%') out[j++] = '%';
        out[j++] = text[i];
    }
    out[j] = '\0';
}

static void say(const Instance *s, fmi2Status status, const char *format, ...)
    PRINTF_LIKE(3, 4);

static void say(const Instance *s, fmi2Status status, const char *format, ...) {
    if (!s->logger) return;
    unsigned category = category_of(status);
    /* warnings and above explain the status a call returns: sent whether or not loggingOn */
    bool wanted = (s->categories & (1u << category | 1u << LOG_ALL)) &&
                  (status != fmi2OK || s->logging_on);
    if (!wanted) return;
    char text[MESSAGE_SIZE], escaped[2 * MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    escape_percent(text, escaped, sizeof escaped);
    s->logger(s->environment, s->name, status, CATEGORIES[category], escaped);
}

/* A refused value: fmi2Error logged, and the instance will not initialize or step. */
static fmi2Status refuse(Instance *s, const char *format, ...)
    PRINTF_LIKE(2, 3);

static fmi2Status refuse(Instance *s, const char *format, ...) {
    char text[MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    say(s, fmi2Error, "%s", text);
    if (!s->refused) {
        s->refused = true;
        memcpy(s->refusal, text, sizeof text);
    }
    return fmi2Error;
}

/* ---- instances, modes and arguments ------------------------------------------------------ */

static Instance *instance_of(fmi2Component c) {
    Instance *s = (Instance *)c;
    return s && s->magic == INSTANCE_MAGIC ? s : NULL;
}

static const char *mode_name(Mode mode) {
    switch (mode) {
        case INSTANTIATED: return "instantiated";
        case INITIALIZATION_MODE: return "initialization mode";
        case STEP_MODE: return "step mode";
        default: return "terminated";
    }
}

static void allowed_modes(unsigned allowed, char *out, size_t size) {
    out[0] = '\0';
    for (unsigned m = INSTANTIATED; m <= TERMINATED; m <<= 1) {
        if (!(allowed & m)) continue;
        size_t used = strlen(out);
        snprintf(out + used, size - used, "%s%s", used ? ", " : "", mode_name((Mode)m));
    }
}

/* The instance behind c if `function` may be called in its mode; NULL (logged) otherwise. */
static Instance *enter(fmi2Component c, unsigned allowed, const char *function) {
    Instance *s = instance_of(c);
    if (!s || (s->mode & allowed)) return s;
    char modes[128];
    allowed_modes(allowed, modes, sizeof modes);
    say(s, fmi2Error, "%s called in %s: allowed only in %s (nothing done)", function,
        mode_name(s->mode), modes);
    return NULL;
}

/* An array argument of n values, or a pointer argument (n = 1), is there; logged if not. */
static bool given(const Instance *s, const void *pointer, size_t n, const char *what,
                  const char *function) {
    if (pointer || n == 0) return true;
    if (n == 1)
        say(s, fmi2Error, "%s: %s is NULL", function, what);
    else
        say(s, fmi2Error, "%s: %s is NULL (with %zu values)", function, what, n);
    return false;
}

static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean"};

/* The variable of value reference vr if it has `type`; NULL (logged) otherwise. */
static const Variable *variable(const Instance *s, fmi2ValueReference vr, VariableType type,
                                const char *function) {
    if (vr < N_VARIABLES && VARIABLES[vr].type == type) return &VARIABLES[vr];
    if (vr < N_VARIABLES)
        say(s, fmi2Error, "%s: value reference %u is %s, not a %s (this FMU's value references "
            "are 0..%d)", function, vr, VARIABLES[vr].name, TYPE_NAMES[type], N_VARIABLES - 1);
    else
        say(s, fmi2Error, "%s: value reference %u is no variable (this FMU's value references "
            "are 0..%d)", function, vr, N_VARIABLES - 1);
    return NULL;
}

/* ---- values ------------------------------------------------------------------------------- */

static void range_text(const Variable *var, char *out, size_t size) {
    snprintf(out, size, "[%g, %g]%s%s", var->min, var->max, *var->unit ? " " : "", var->unit);
}

static Repr value_text(const Variable *var, double value) {
    Repr r;
    if (var->type != TYPE_REAL && value == floor(value) && fabs(value) < 1e15)
        snprintf(r.text, sizeof r.text, "%.0f", value);
    else
        r = repr(value);
    return r;
}

/* As table.Variable.check: false with the message naming the variable, value and range.
 * The range is written only for a refusal: a master sets values every step. */
static bool check_value(const Variable *var, double value, char why[MESSAGE_SIZE]) {
    char range[96];
    if (var->type == TYPE_BOOLEAN) {
        if (value == 0.0 || value == 1.0) return true;
        explain(why, "%s: expected a Boolean, got %s", var->name, value_text(var, value).text);
        return false;
    }
    if (isfinite(value) && (var->type != TYPE_INTEGER || value == floor(value)) &&
        var->min <= value && value <= var->max)
        return true;
    range_text(var, range, sizeof range);
    if (!isfinite(value)) {
        explain(why, "%s = %s: expected a finite number in %s", var->name, repr(value).text,
                range);
        return false;
    }
    if (var->type == TYPE_INTEGER && value != floor(value)) {
        explain(why, "%s = %s: expected an integer in %s", var->name, repr(value).text, range);
        return false;
    }
    explain(why, "%s = %s%s%s is out of range: allowed %s", var->name,
            value_text(var, value).text, *var->unit ? " " : "", var->unit, range);
#ifdef RPM_PER_RAD_S
    /* a model whose speeds are often typed in rpm (the gear's w_in_start): its Python
     * table's hint, RPM_PER_RAD_S = its RPM factor */
    if (strcmp(var->unit, "rad/s") == 0) {
        size_t used = strlen(why);
        snprintf(why + used, MESSAGE_SIZE - used, " (the unit is rad/s; if %s was meant in rpm, "
                 "give %.6g rad/s)", value_text(var, value).text, value * RPM_PER_RAD_S);
    }
#endif
    return false;
}

static void zero_outputs(Model *m) {
    for (int vr = 0; vr < N_VARIABLES; vr++)
        if (VARIABLES[vr].causality == CAUSALITY_OUTPUT) m->v[vr] = 0.0;
}

/* Initialization mode: the outputs of a model initialized aside from the present parameters
 * and inputs (the instance itself initializes at exitInitializationMode). False when there
 * is no consistent state to show (0 shown). */
static bool provisional_outputs(Instance *s) {
    if (s->refused) {
        say(s, fmi2Warning, "the initial outputs are not computed (0 shown): %s", s->refusal);
        zero_outputs(&s->model);
        return false;
    }
    char why[MESSAGE_SIZE];
    if (!model_check_parameters(&s->model, why)) {
        say(s, fmi2Warning, "cannot compute the initial outputs (0 shown): %s", why);
        zero_outputs(&s->model);
        return false;
    }
    Model trial = s->model;
    if (!model_initialize(&trial, why)) {
        say(s, fmi2Warning, "cannot compute the initial outputs (0 shown): %s", why);
        zero_outputs(&s->model);
        return false;
    }
    model_outputs(&trial);
    for (int vr = 0; vr < N_VARIABLES; vr++)
        if (VARIABLES[vr].causality == CAUSALITY_OUTPUT) s->model.v[vr] = trial.v[vr];
    return true;
}

/* The outputs now, computed once after each change; false: 0 shown (provisional_outputs). */
static bool refresh_outputs(Instance *s) {
    if (s->outputs_valid) return s->outputs_shown;
    if (s->mode & (STEP_MODE | TERMINATED)) {
        model_outputs(&s->model);
        s->outputs_shown = true;
    } else {
        s->outputs_shown = provisional_outputs(s);
    }
    s->outputs_valid = true;
    return s->outputs_shown;
}

/* The value of vr for a getter of `type`: fmi2OK, fmi2Warning when an output is shown as 0
 * (the parameters break a rule, or a value was refused), fmi2Error (logged, *value = 0) when
 * vr is not one. */
static fmi2Status read_value(Instance *s, fmi2ValueReference vr, VariableType type,
                             const char *function, double *value) {
    const Variable *var = variable(s, vr, type, function);
    if (!var) {
        *value = 0.0;
        return fmi2Error;
    }
    bool shown = var->causality != CAUSALITY_OUTPUT || refresh_outputs(s);
    *value = s->model.v[vr];
    return shown ? fmi2OK : fmi2Warning;
}

static fmi2Status worse(fmi2Status a, fmi2Status b) { return b > a ? b : a; }

/* Set vr to value if it may be set now and the value is valid; fmi2Error (logged) if not. */
static fmi2Status write_value(Instance *s, fmi2ValueReference vr, VariableType type,
                              double value, const char *function) {
    const Variable *var = variable(s, vr, type, function);
    if (!var) return fmi2Error;
    if (var->causality == CAUSALITY_OUTPUT) {
        say(s, fmi2Error, "%s is an output: it cannot be set (nothing set)", var->name);
        return fmi2Error;
    }
    if (var->causality == CAUSALITY_PARAMETER && s->mode == STEP_MODE)
        return refuse(s, "refused: %s is a fixed parameter: it can only be set before "
                      "initialization", var->name);
    char why[MESSAGE_SIZE];
    if (!check_value(var, value, why)) return refuse(s, "refused: %s", why);
    s->model.v[vr] = value;
    return fmi2OK;
}

static void values_changed(Instance *s) {
    if (s->mode == STEP_MODE) model_set_inputs(&s->model);
    s->outputs_valid = false;
}

/* ---- FMU states --------------------------------------------------------------------------- */

static void take_snapshot(const Instance *s, Snapshot *snap) {
    memset(snap, 0, sizeof *snap);
    snap->magic = STATE_MAGIC;
    snap->version = STATE_VERSION;
    snap->component_id = COMPONENT_ID;
    snap->size = sizeof *snap;
    /* a terminated instance restores to step mode, as the Python slave's */
    snap->mode = s->mode == TERMINATED ? STEP_MODE : (int32_t)s->mode;
    snap->model = s->model;
}

static bool check_header(const Snapshot *snap, char why[MESSAGE_SIZE]) {
    if (snap->magic != STATE_MAGIC || snap->version != STATE_VERSION) {
        explain(why, "not a %s FMU state of version %u: magic 0x%08x, version %u", MODEL_NAME,
                STATE_VERSION, snap->magic, snap->version);
        return false;
    }
    if (snap->component_id != COMPONENT_ID) {
        explain(why, "the state was taken from another FMU or build (component id %012llx; "
                "this is %s build %s)", (unsigned long long)snap->component_id, MODEL_NAME,
                BUILD_UID);
        return false;
    }
    if (snap->size != sizeof *snap) {
        explain(why, "the state says it has %llu bytes, a %s state has %zu",
                (unsigned long long)snap->size, MODEL_NAME, sizeof *snap);
        return false;
    }
    return true;
}

/* Everything of a state checked as the Python slave's _restore does: its header, the mode,
 * the start time, every parameter and input, and, when initialized, the rules between the
 * parameters, the time and the physics' own numbers. */
static bool check_snapshot(const Snapshot *snap, char why[MESSAGE_SIZE]) {
    if (!check_header(snap, why)) return false;
    const Model *m = &snap->model;
    if (snap->mode != INSTANTIATED && snap->mode != INITIALIZATION_MODE &&
        snap->mode != STEP_MODE) {
        explain(why, "state field mode = %d is not instantiated, initialization or step mode",
                (int)snap->mode);
        return false;
    }
    if (!isfinite(m->start_time)) {
        explain(why, "start time %s is not a finite number", repr(m->start_time).text);
        return false;
    }
    for (int vr = 0; vr < N_VARIABLES; vr++)
        if (VARIABLES[vr].causality != CAUSALITY_OUTPUT &&
            !check_value(&VARIABLES[vr], m->v[vr], why))
            return false;
    if (snap->mode != STEP_MODE) return true;
    return model_check_parameters(m, why) && finite_field(m->t, "t", why) &&
           model_check_state(m, why);
}

/* The state behind pointer `state` if this instance made it; NULL otherwise. */
static StateNode *owned(const Instance *s, const void *state) {
    for (StateNode *node = s->states; node; node = node->next)
        if (node == state) return node;
    return NULL;
}

static StateNode *new_state(Instance *s) {
    StateNode *node = calloc(1, sizeof *node);
    if (!node) return NULL;
    node->next = s->states;
    s->states = node;
    return node;
}

static void free_state(Instance *s, StateNode *node) {
    for (StateNode **link = &s->states; *link; link = &(*link)->next) {
        if (*link == node) {
            *link = node->next;
            free(node);
            return;
        }
    }
}

/* The state an FMUstate argument names, or NULL (logged). */
static StateNode *state_argument(const Instance *s, fmi2FMUstate state, const char *function) {
    StateNode *node = owned(s, state);
    if (!node)
        say(s, fmi2Error, "%s: FMUstate %p is not a state of this instance (one that its "
            "fmi2GetFMUstate or fmi2DeSerializeFMUstate made and fmi2FreeFMUstate has not "
            "freed)", function, state);
    return node;
}

/* ---- life cycle --------------------------------------------------------------------------- */

/* The instance as fmi2Instantiate leaves it: the build's start values, no refusal. */
static void start_over(Instance *s) {
    memset(&s->model, 0, sizeof s->model);
    for (int vr = 0; vr < N_VARIABLES; vr++) s->model.v[vr] = VARIABLES[vr].start;
    s->mode = INSTANTIATED;
    s->has_stop_time = false;
    s->stop_time = 0.0;
    s->outputs_valid = false;
    s->refused = false;
    s->refusal[0] = '\0';
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions) return NULL;         /* nothing to report through */
    Instance reporter = {.name = (char *)(instanceName ? instanceName : "?"),
                         .logger = functions->logger,
                         .environment = functions->componentEnvironment,
                         .categories = ~0u};
    if (!instanceName || !*instanceName) {
        say(&reporter, fmi2Error, "fmi2Instantiate: instanceName is NULL or empty");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        say(&reporter, fmi2Error, "fmi2Instantiate: fmuType %d: %s is a co-simulation FMU "
            "only", (int)fmuType, MODEL_NAME);
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0) {
        say(&reporter, fmi2Error, "fmi2Instantiate: fmuGUID %s is not this build's %s",
            fmuGUID ? fmuGUID : "NULL", MODEL_GUID);
        return NULL;
    }
    Instance *s = calloc(1, sizeof *s);
    char *name = malloc(strlen(instanceName) + 1);
    if (!s || !name) {
        free(s);
        free(name);
        say(&reporter, fmi2Error, "fmi2Instantiate: out of memory");
        return NULL;
    }
    strcpy(name, instanceName);
    *s = reporter;
    s->magic = INSTANCE_MAGIC;
    s->name = name;
    s->logging_on = loggingOn != fmi2False;
    start_over(s);
    return s;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *s = instance_of(c);
    if (!s) return;
    while (s->states) free_state(s, s->states);
    s->magic = 0;                        /* a later call with this pointer is refused */
    free(s->name);
    free(s);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *s = enter(c, ANY_MODE, "fmi2SetDebugLogging");
    if (!s || !given(s, categories, nCategories, "categories", "fmi2SetDebugLogging"))
        return fmi2Error;
    unsigned enabled = nCategories ? 0u : ~0u;
    for (size_t i = 0; i < nCategories; i++) {
        unsigned bit = 0;
        for (unsigned k = 0; k < N_CATEGORIES; k++)
            if (categories[i] && strcmp(categories[i], CATEGORIES[k]) == 0) bit = 1u << k;
        if (!bit) {
            say(s, fmi2Error, "fmi2SetDebugLogging: no log category %s (the categories are "
                "logStatusWarning, logStatusDiscard, logStatusError, logStatusFatal, logAll)",
                categories[i] ? categories[i] : "NULL");
            return fmi2Error;
        }
        enabled |= bit;
    }
    s->logging_on = loggingOn != fmi2False;
    s->categories = enabled;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                               fmi2Real tolerance, fmi2Real startTime,
                               fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    Instance *s = enter(c, INSTANTIATED, "fmi2SetupExperiment");
    if (!s) return fmi2Error;
    if (!isfinite(startTime))
        return refuse(s, "setupExperiment: start time %s is not a finite number",
                      repr(startTime).text);
    if (stopTimeDefined && !isfinite(stopTime))
        return refuse(s, "setupExperiment: stop time %s is not a finite number",
                      repr(stopTime).text);
    s->model.start_time = startTime;
    s->has_stop_time = stopTimeDefined != fmi2False;
    s->stop_time = s->has_stop_time ? stopTime : 0.0;
    s->outputs_valid = false;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *s = enter(c, INSTANTIATED, "fmi2EnterInitializationMode");
    if (!s) return fmi2Error;
    s->mode = INITIALIZATION_MODE;
    s->outputs_valid = false;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *s = enter(c, INITIALIZATION_MODE, "fmi2ExitInitializationMode");
    if (!s) return fmi2Error;
    if (s->refused) {
        say(s, fmi2Error, "not initialized: %s", s->refusal);
        return fmi2Error;
    }
    char why[MESSAGE_SIZE];
    if (!model_check_parameters(&s->model, why) || !model_initialize(&s->model, why))
        return refuse(s, "initialization failed: %s", why);
    s->mode = STEP_MODE;
    s->outputs_valid = false;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *s = enter(c, STEP_MODE, "fmi2Terminate");
    if (!s) return fmi2Error;
    s->mode = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *s = enter(c, ANY_MODE, "fmi2Reset");
    if (!s) return fmi2Error;
    start_over(s);                       /* its FMU states stay valid until freed */
    return fmi2OK;
}

/* ---- get and set -------------------------------------------------------------------------- */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    Instance *s = enter(c, GET_MODES, "fmi2GetReal");
    if (!s || !given(s, vr, nvr, "vr", "fmi2GetReal") ||
        !given(s, value, nvr, "value", "fmi2GetReal"))
        return fmi2Error;
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < nvr; i++)
        status = worse(status, read_value(s, vr[i], TYPE_REAL, "fmi2GetReal", &value[i]));
    return status;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    Instance *s = enter(c, GET_MODES, "fmi2GetInteger");
    if (!s || !given(s, vr, nvr, "vr", "fmi2GetInteger") ||
        !given(s, value, nvr, "value", "fmi2GetInteger"))
        return fmi2Error;
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < nvr; i++) {
        double x;
        status = worse(status, read_value(s, vr[i], TYPE_INTEGER, "fmi2GetInteger", &x));
        value[i] = (fmi2Integer)x;       /* within the table's range, below 2^31 */
    }
    return status;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    Instance *s = enter(c, GET_MODES, "fmi2GetBoolean");
    if (!s || !given(s, vr, nvr, "vr", "fmi2GetBoolean") ||
        !given(s, value, nvr, "value", "fmi2GetBoolean"))
        return fmi2Error;
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < nvr; i++) {
        double x;
        status = worse(status, read_value(s, vr[i], TYPE_BOOLEAN, "fmi2GetBoolean", &x));
        value[i] = x != 0.0 ? fmi2True : fmi2False;
    }
    return status;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    Instance *s = enter(c, GET_MODES, "fmi2GetString");
    if (!s || !given(s, vr, nvr, "vr", "fmi2GetString") ||
        !given(s, value, nvr, "value", "fmi2GetString"))
        return fmi2Error;
    for (size_t i = 0; i < nvr; i++) value[i] = "";
    if (nvr == 0) return fmi2OK;
    say(s, fmi2Error, "fmi2GetString: this FMU has no String variables (value reference %u "
        "and %zu more)", vr[0], nvr - 1);
    return fmi2Error;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    Instance *s = enter(c, SET_MODES, "fmi2SetReal");
    if (!s || !given(s, vr, nvr, "vr", "fmi2SetReal") ||
        !given(s, value, nvr, "value", "fmi2SetReal"))
        return fmi2Error;
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < nvr; i++)
        status = worse(status, write_value(s, vr[i], TYPE_REAL, value[i], "fmi2SetReal"));
    values_changed(s);
    return status;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    Instance *s = enter(c, SET_MODES, "fmi2SetInteger");
    if (!s || !given(s, vr, nvr, "vr", "fmi2SetInteger") ||
        !given(s, value, nvr, "value", "fmi2SetInteger"))
        return fmi2Error;
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < nvr; i++)
        status = worse(status,
                       write_value(s, vr[i], TYPE_INTEGER, value[i], "fmi2SetInteger"));
    values_changed(s);
    return status;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    Instance *s = enter(c, SET_MODES, "fmi2SetBoolean");
    if (!s || !given(s, vr, nvr, "vr", "fmi2SetBoolean") ||
        !given(s, value, nvr, "value", "fmi2SetBoolean"))
        return fmi2Error;
    fmi2Status status = fmi2OK;
    for (size_t i = 0; i < nvr; i++)
        status = worse(status,
                       write_value(s, vr[i], TYPE_BOOLEAN, value[i], "fmi2SetBoolean"));
    values_changed(s);
    return status;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    Instance *s = enter(c, SET_MODES, "fmi2SetString");
    if (!s || !given(s, vr, nvr, "vr", "fmi2SetString") ||
        !given(s, value, nvr, "value", "fmi2SetString"))
        return fmi2Error;
    if (nvr == 0) return fmi2OK;
    say(s, fmi2Error, "fmi2SetString: this FMU has no String variables (value reference %u "
        "and %zu more; nothing set)", vr[0], nvr - 1);
    return fmi2Error;
}

/* ---- stepping ----------------------------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *s = enter(c, STEP_MODE, "fmi2DoStep");
    if (!s) return fmi2Error;
    if (s->refused) {
        say(s, fmi2Error, "doStep not taken: %s", s->refusal);
        return fmi2Error;
    }
    double now = s->model.t;
    if (!(isfinite(h) && h > 0.0)) {
        say(s, fmi2Error, "doStep from t = %s s by %s s refused: communication step size must "
            "be positive and finite, got %s", repr(t).text, repr(h).text, repr(h).text);
        return fmi2Error;
    }
    /* the Python slave's tolerance: ecos sums t += h, libcosim rounds to nanoseconds */
    if (!isfinite(t) || fabs(t - now) > 1e-9 * py_max(1.0, fabs(now)) + 1e-3 * h) {
        say(s, fmi2Error, "doStep from t = %s s by %s s refused: the step starts at t = %s s "
            "but the model is at t = %s s", repr(t).text, repr(h).text, repr(t).text,
            repr(now).text);
        return fmi2Error;
    }
    if (s->has_stop_time && t + h > s->stop_time * (1.0 + 1e-12) + 1e-12) {
        say(s, fmi2Error, "doStep to t = %s s passes the stopTime %s s given to "
            "setupExperiment", repr(t + h).text, repr(s->stop_time).text);
        return fmi2Error;
    }
    /* the master's t, not the model's: the model's time then follows the master's
     * communication points exactly, with no drift from accumulated round-off */
    char why[MESSAGE_SIZE];
    StepResult result = model_do_step(&s->model, t, h, why);
    s->outputs_valid = false;
    if (result == STEP_TAKEN_WITH_WARNING) {
        say(s, fmi2Warning, "%s", why);
        return fmi2Warning;
    }
    if (result == STEP_REFUSED) {
        say(s, fmi2Discard, "doStep from t = %s s by %s s refused: %s", repr(t).text,
            repr(h).text, why);
        return fmi2Discard;
    }
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    Instance *s = enter(c, ANY_MODE, "fmi2CancelStep");
    if (!s) return fmi2Error;
    say(s, fmi2Error, "fmi2CancelStep: doStep never runs asynchronously: there is no step to "
        "cancel");
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    Instance *s = enter(c, ANY_MODE, "fmi2SetRealInputDerivatives");
    if (!s) return fmi2Error;
    say(s, fmi2Error, "fmi2SetRealInputDerivatives: canInterpolateInputs is false");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[],
                                        fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    Instance *s = enter(c, ANY_MODE, "fmi2GetRealOutputDerivatives");
    if (!s) return fmi2Error;
    say(s, fmi2Error, "fmi2GetRealOutputDerivatives: maxOutputDerivativeOrder is 0");
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown[],
                                        size_t nUnknown, const fmi2ValueReference vKnown[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown, (void)nUnknown, (void)vKnown, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    Instance *s = enter(c, ANY_MODE, "fmi2GetDirectionalDerivative");
    if (!s) return fmi2Error;
    say(s, fmi2Error, "fmi2GetDirectionalDerivative: providesDirectionalDerivative is false");
    return fmi2Error;
}

static fmi2Status no_status(fmi2Component c, const void *value, const char *function) {
    Instance *s = enter(c, ANY_MODE, function);
    if (!s || !given(s, value, 1, "value", function)) return fmi2Error;
    say(s, fmi2Discard, "%s: no such status: doStep never returns fmi2Pending", function);
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Status *value) {
    (void)kind;
    return no_status(c, value, "fmi2GetStatus");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real *value) {
    Instance *s = instance_of(c);
    if (s && value && kind == fmi2LastSuccessfulTime && (s->mode & (STEP_MODE | TERMINATED))) {
        *value = s->model.t;
        return fmi2OK;
    }
    return no_status(c, value, "fmi2GetRealStatus");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind kind,
                                fmi2Integer *value) {
    (void)kind;
    return no_status(c, value, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind kind,
                                fmi2Boolean *value) {
    Instance *s = instance_of(c);
    if (s && value && kind == fmi2Terminated) {
        *value = fmi2False;              /* the slave never asks to end the simulation */
        return fmi2OK;
    }
    return no_status(c, value, "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind kind,
                               fmi2String *value) {
    (void)kind;
    return no_status(c, value, "fmi2GetStringStatus");
}

/* ---- FMU state ---------------------------------------------------------------------------- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *s = enter(c, ANY_MODE, "fmi2GetFMUstate");
    if (!s || !given(s, FMUstate, 1, "FMUstate", "fmi2GetFMUstate")) return fmi2Error;
    /* a state of ours is updated in place; NULL asks for a new one */
    StateNode *node = *FMUstate ? state_argument(s, *FMUstate, "fmi2GetFMUstate")
                                : new_state(s);
    if (!node) {
        if (!*FMUstate) say(s, fmi2Error, "fmi2GetFMUstate: out of memory");
        return fmi2Error;
    }
    take_snapshot(s, &node->snapshot);
    *FMUstate = node;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    Instance *s = enter(c, ANY_MODE, "fmi2SetFMUstate");
    if (!s) return fmi2Error;
    StateNode *node = state_argument(s, FMUstate, "fmi2SetFMUstate");
    if (!node) return fmi2Error;
    char why[MESSAGE_SIZE];
    if (!check_snapshot(&node->snapshot, why)) {
        say(s, fmi2Error, "setFMUstate: %s; the instance keeps its state", why);
        return fmi2Error;
    }
    s->model = node->snapshot.model;
    s->mode = (Mode)node->snapshot.mode;
    model_restored(&s->model);
    s->refused = false;      /* the restored state is consistent: the instance may step */
    s->outputs_valid = false;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *s = enter(c, ANY_MODE, "fmi2FreeFMUstate");
    if (!s || !given(s, FMUstate, 1, "FMUstate", "fmi2FreeFMUstate")) return fmi2Error;
    if (!*FMUstate) return fmi2OK;       /* nothing to free */
    StateNode *node = state_argument(s, *FMUstate, "fmi2FreeFMUstate");
    if (!node) return fmi2Error;
    free_state(s, node);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    Instance *s = enter(c, ANY_MODE, "fmi2SerializedFMUstateSize");
    if (!s || !given(s, size, 1, "size", "fmi2SerializedFMUstateSize") ||
        !state_argument(s, FMUstate, "fmi2SerializedFMUstateSize"))
        return fmi2Error;
    *size = sizeof(Snapshot);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size) {
    Instance *s = enter(c, ANY_MODE, "fmi2SerializeFMUstate");
    if (!s || !given(s, serializedState, 1, "serializedState", "fmi2SerializeFMUstate"))
        return fmi2Error;
    StateNode *node = state_argument(s, FMUstate, "fmi2SerializeFMUstate");
    if (!node) return fmi2Error;
    if (size < sizeof(Snapshot)) {
        say(s, fmi2Error, "fmi2SerializeFMUstate: size %zu is less than the state's %zu bytes "
            "(fmi2SerializedFMUstateSize)", size, sizeof(Snapshot));
        return fmi2Error;
    }
    memcpy(serializedState, &node->snapshot, sizeof(Snapshot));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate) {
    Instance *s = enter(c, ANY_MODE, "fmi2DeSerializeFMUstate");
    if (!s || !given(s, serializedState, 1, "serializedState", "fmi2DeSerializeFMUstate") ||
        !given(s, FMUstate, 1, "FMUstate", "fmi2DeSerializeFMUstate"))
        return fmi2Error;
    if (size != sizeof(Snapshot)) {
        say(s, fmi2Error, "fmi2DeSerializeFMUstate: %zu bytes are not a %s FMU state (%zu "
            "bytes)", size, MODEL_NAME, sizeof(Snapshot));
        return fmi2Error;
    }
    Snapshot snap;
    memcpy(&snap, serializedState, sizeof snap);     /* the bytes need not be aligned */
    char why[MESSAGE_SIZE];
    if (!check_header(&snap, why)) {
        say(s, fmi2Error, "fmi2DeSerializeFMUstate: %s", why);
        return fmi2Error;
    }
    StateNode *node = *FMUstate ? owned(s, *FMUstate) : NULL;
    if (!node) node = new_state(s);      /* anything but a state of ours: a new one */
    if (!node) {
        say(s, fmi2Error, "fmi2DeSerializeFMUstate: out of memory");
        return fmi2Error;
    }
    node->snapshot = snap;
    *FMUstate = node;
    return fmi2OK;
}
