/* glue_messages.h: a part of cosimulation.c, which #includes the parts in order into one
 * translation unit (static functions stay static; see cosimulation.c).
 *
 * Messages: printf into a reason (explain), Python's repr of a float, the logger's
 * categories, say() (what reaches the logger, and when) and refuse() (a refused value: logged,
 * and the instance will not initialize or step). */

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
