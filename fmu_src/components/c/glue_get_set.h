/* glue_get_set.h: a part of cosimulation.c, which #includes the parts in order into one
 * translation unit (static functions stay static; see cosimulation.c).
 *
 * fmi2Get* and fmi2Set*: each value through glue_values.h, the worst status returned. */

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
