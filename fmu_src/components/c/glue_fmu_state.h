/* glue_fmu_state.h: a part of cosimulation.c, which #includes the parts in order into one
 * translation unit (static functions stay static; see cosimulation.c).
 *
 * The FMU state calls: get, set, free, serialize and deserialize a state
 * (glue_snapshots.h). */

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
