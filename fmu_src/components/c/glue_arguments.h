/* glue_arguments.h: a part of cosimulation.c, which #includes the parts in order into one
 * translation unit (static functions stay static; see cosimulation.c).
 *
 * The checks every entry point makes first: the instance behind a pointer, the modes a
 * call is allowed in, a pointer argument given, a value reference of the right type; each
 * logs what it refuses. */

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
