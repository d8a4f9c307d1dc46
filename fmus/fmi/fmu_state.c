/* Shared FMI layer: the FMU state, a snapshot of every variable, the model memory and the
 * time: get, set, free, and serialized bytes checked before they are let in (see instance.h). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

typedef struct {
    char token[sizeof INSTANTIATION_TOKEN];
    double v[N_VARIABLES];
#if MODEL_MEMORY > 0
    double mem[MODEL_MEMORY];
#endif
    double time;
    int outputs_stale, initialized;
} Snapshot;

static const unsigned int SNAPSHOT_STATES = ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED;

static Status check_state_pointer(Instance *inst, const char *function, const void *p) {
    if (p) return STATUS_OK;
    inst_log(inst, STATUS_ERROR, "%s: NULL FMU state.", function);
    return inst_fail(inst, STATUS_ERROR);
}

static void take(const Instance *inst, Snapshot *snap) {
    memset(snap, 0, sizeof *snap); /* padding too: serialized bytes hold nothing but the state */
    memcpy(snap->token, INSTANTIATION_TOKEN, sizeof snap->token);
    memcpy(snap->v, inst->v, sizeof snap->v);
#if MODEL_MEMORY > 0
    memcpy(snap->mem, inst->mem, sizeof snap->mem);
#endif
    snap->time = inst->time;
    snap->outputs_stale = inst->outputs_stale;
    snap->initialized = inst->initialized;
}

Status inst_get_fmu_state(Instance *inst, const char *function, void **state) {
    Snapshot *snap;
    if (inst_check_state(inst, function, SNAPSHOT_STATES) != STATUS_OK) return STATUS_ERROR;
    if (check_state_pointer(inst, function, state) != STATUS_OK) return STATUS_ERROR;
    snap = *state ? (Snapshot *)*state : malloc(sizeof *snap);
    if (!snap) {
        inst_log(inst, STATUS_ERROR, "%s: out of memory.", function);
        return inst_fail(inst, STATUS_ERROR);
    }
    take(inst, snap);
    *state = snap;
    return STATUS_OK;
}

Status inst_set_fmu_state(Instance *inst, const char *function, const void *state) {
    const Snapshot *snap = state;
    if (inst_check_state(inst, function, SNAPSHOT_STATES) != STATUS_OK) return STATUS_ERROR;
    if (check_state_pointer(inst, function, state) != STATUS_OK) return STATUS_ERROR;
    memcpy(inst->v, snap->v, sizeof inst->v);
#if MODEL_MEMORY > 0
    memcpy(inst->mem, snap->mem, sizeof snap->mem);
#endif
    inst->time = snap->time;
    inst->outputs_stale = snap->outputs_stale;
    inst->initialized = snap->initialized;
    return STATUS_OK;
}

Status inst_free_fmu_state(Instance *inst, const char *function, void **state) {
    if (inst_check_state(inst, function, SNAPSHOT_STATES | ST_ERROR) != STATUS_OK) return STATUS_ERROR;
    if (check_state_pointer(inst, function, state) != STATUS_OK) return STATUS_ERROR;
    free(*state);
    *state = NULL;
    return STATUS_OK;
}

Status inst_fmu_state_size(Instance *inst, const char *function, size_t *size) {
    if (inst_check_state(inst, function, SNAPSHOT_STATES) != STATUS_OK) return STATUS_ERROR;
    if (check_state_pointer(inst, function, size) != STATUS_OK) return STATUS_ERROR;
    *size = sizeof(Snapshot);
    return STATUS_OK;
}

Status inst_serialize_fmu_state(Instance *inst, const char *function, const void *state, unsigned char *bytes, size_t size) {
    if (inst_check_state(inst, function, SNAPSHOT_STATES) != STATUS_OK) return STATUS_ERROR;
    if (check_state_pointer(inst, function, state) != STATUS_OK || check_state_pointer(inst, function, bytes) != STATUS_OK)
        return STATUS_ERROR;
    if (size != sizeof(Snapshot)) {
        inst_log(inst, STATUS_ERROR, "%s: size must be %zu bytes, got %zu.", function, sizeof(Snapshot), size);
        return inst_fail(inst, STATUS_ERROR);
    }
    memcpy(bytes, state, sizeof(Snapshot));
    return STATUS_OK;
}

/* Could an instance of this model have been in the state `snap`? Bytes that only carry the
 * right token must not bring in what the checked setters refuse: a parameter or input out
 * of its range or not finite, an Integer that is no int32 (converting it is undefined
 * behaviour), a non-finite time or flags other than 0 and 1. */
static Status check_snapshot(Instance *inst, const char *function, const Snapshot *snap) {
    if (!isfinite(snap->time) || (snap->outputs_stale & ~1) || (snap->initialized & ~1)) {
        inst_log(inst, STATUS_ERROR, "%s: the serialized state has a non-finite time or corrupted flags.", function);
        return STATUS_ERROR;
    }
    for (size_t i = 0; i < N_VARIABLES; i++) {
        const VarInfo *info = &VARIABLES[i];
        const double x = snap->v[i];
        if (info->type == VT_INTEGER && !(x == floor(x) && x >= -2147483648.0 && x <= 2147483647.0)) {
            inst_log(inst, STATUS_ERROR, "%s: the serialized Integer '%s' = %g is not an int32.", function, info->name, x);
            return STATUS_ERROR;
        }
        if ((info->causality == VC_PARAMETER || info->causality == VC_INPUT) && inst_check_value(inst, function, info, x) != STATUS_OK)
            return STATUS_ERROR;
    }
    return STATUS_OK;
}

Status inst_deserialize_fmu_state(Instance *inst, const char *function, const unsigned char *bytes, size_t size,
                                  void **state) {
    Snapshot *copy;
    if (inst_check_state(inst, function, SNAPSHOT_STATES) != STATUS_OK) return STATUS_ERROR;
    if (check_state_pointer(inst, function, bytes) != STATUS_OK || check_state_pointer(inst, function, state) != STATUS_OK)
        return STATUS_ERROR;
    if (size != sizeof(Snapshot) || memcmp(bytes, INSTANTIATION_TOKEN, sizeof INSTANTIATION_TOKEN) != 0) {
        inst_log(inst, STATUS_ERROR, "%s: these %zu bytes are not a serialized %s state.", function, size, MODEL_NAME);
        return inst_fail(inst, STATUS_ERROR);
    }
    /* checked in a heap copy: with a model memory block a snapshot can be too large for the stack */
    copy = malloc(sizeof *copy);
    if (!copy) {
        inst_log(inst, STATUS_ERROR, "%s: out of memory.", function);
        return inst_fail(inst, STATUS_ERROR);
    }
    memcpy(copy, bytes, sizeof *copy);
    if (check_snapshot(inst, function, copy) != STATUS_OK) {
        free(copy);
        return inst_fail(inst, STATUS_ERROR);
    }
    if (*state) {
        memcpy(*state, copy, sizeof *copy);
        free(copy);
    } else {
        *state = copy;
    }
    return STATUS_OK;
}
