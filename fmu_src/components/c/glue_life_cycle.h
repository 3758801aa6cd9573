/* glue_life_cycle.h: a part of cosimulation.c, which #includes the parts in order into one
 * translation unit (static functions stay static; see cosimulation.c).
 *
 * The life cycle: fmi2Instantiate to fmi2Reset, FMI 2.0's state machine of modes. */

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
