/* glue_stepping.h: a part of cosimulation.c, which #includes the parts in order into one
 * translation unit (static functions stay static; see cosimulation.c).
 *
 * fmi2DoStep (a step that does not start at the model's time, is not positive or passes
 * stopTime is fmi2Error; one the physics cannot take is fmi2Discard), and the calls this FMU
 * answers with a refusal: cancelling a step, input and output derivatives, the status
 * queries. */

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
