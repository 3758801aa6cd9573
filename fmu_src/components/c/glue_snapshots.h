/* glue_snapshots.h: a part of cosimulation.c, which #includes the parts in order into one
 * translation unit (static functions stay static; see cosimulation.c).
 *
 * FMU states as the instance keeps them: a snapshot taken, a snapshot's header and
 * values checked as the Python slave checks a restored state, and the instance's list of
 * the states it made (a pointer that is not one of them is refused, not read). */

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
