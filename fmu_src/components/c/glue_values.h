/* glue_values.h: a part of cosimulation.c, which #includes the parts in order into one
 * translation unit (static functions stay static; see cosimulation.c).
 *
 * Values: a value checked against its variable (type, range; the message naming both),
 * the outputs computed once after each change (in initialization mode those of a model
 * initialized aside), and the reads and writes of the getters and setters. */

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
