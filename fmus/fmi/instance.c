/* Shared FMI layer: state machine and checked variable access (see instance.h). */
#if defined(__MINGW32__) && !defined(__USE_MINGW_ANSI_STDIO)
#define __USE_MINGW_ANSI_STDIO 1 /* C99 printf family (%zu) instead of msvcrt's */
#endif
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

const VarInfo VARIABLES[N_VARIABLES] = VARIABLE_TABLE;

static const char *state_name(State s) {
    switch (s) {
    case ST_INSTANTIATED: return "Instantiated";
    case ST_INITIALIZATION: return "Initialization Mode";
    case ST_STEP: return "Step Mode";
    case ST_TERMINATED: return "Terminated";
    case ST_ERROR: return "Error";
    case ST_EVENT: return "Event Mode";
    case ST_CONTINUOUS: return "Continuous-Time Mode";
    }
    return "?";
}

void inst_log(Instance *inst, Status status, const char *fmt, ...) {
    char message[512];
    va_list args;
    if (!inst || !inst->log) return;
    if (status < STATUS_ERROR && !inst->logging_on) return;
    va_start(args, fmt);
    vsnprintf(message, sizeof message, fmt, args);
    va_end(args);
    /* FMI 2 loggers treat the message as a printf format: never pass a '%' through. */
    for (char *c = message; *c; c++)
        if (*c == '%') *c = '#';
    inst->log(inst, status, status >= STATUS_ERROR ? "logStatusError" : "logStatusWarning", message);
}

void inst_init(Instance *inst) {
    for (size_t i = 0; i < N_VARIABLES; i++) inst->v[i] = VARIABLES[i].start;
#if MODEL_MEMORY > 0
    memset(inst->mem, 0, MODEL_MEMORY * sizeof(double));
#endif
    inst->time = 0.0;
    inst->state = ST_INSTANTIATED;
    inst->outputs_stale = 1;
    inst->initialized = 0;
}

int inst_alloc(Instance *inst) {
#if MODEL_MEMORY > 0
    inst->mem = calloc(MODEL_MEMORY, sizeof(double));
    return inst->mem == NULL;
#else
    (void)inst;
    return 0;
#endif
}

void inst_release(Instance *inst) {
#if MODEL_MEMORY > 0
    free(inst->mem);
    inst->mem = NULL;
#else
    (void)inst;
#endif
}

Status inst_fail(Instance *inst, Status status) {
    if (status >= STATUS_ERROR) inst->state = ST_ERROR;
    return status;
}

Status inst_check_state(Instance *inst, const char *function, unsigned allowed) {
    if (inst->state & allowed) return STATUS_OK;
    inst_log(inst, STATUS_ERROR, "%s must not be called in state %s.", function, state_name(inst->state));
    return inst_fail(inst, STATUS_ERROR);
}

Status inst_unsupported(Instance *inst, const char *function) {
    inst_log(inst, STATUS_ERROR, "%s is not supported by %s.", function, MODEL_NAME);
    return inst_fail(inst, STATUS_ERROR);
}

/* Validate the parameters and set the states once per parameter set. */
Status inst_ensure_initialized(Instance *inst) {
    if (inst->initialized) return STATUS_OK;
    if (model_validate(inst) || model_initialize(inst)) return inst_fail(inst, STATUS_ERROR);
    inst->initialized = 1;
    inst->outputs_stale = 1;
    return STATUS_OK;
}

Status inst_ensure_outputs(Instance *inst) {
    Status s = inst_ensure_initialized(inst);
    if (s != STATUS_OK) return s;
    if (!inst->outputs_stale) return STATUS_OK;
    if (model_update_outputs(inst)) return inst_fail(inst, STATUS_ERROR);
    inst->outputs_stale = 0;
    return STATUS_OK;
}

Status inst_enter_initialization(Instance *inst, double start_time) {
    if (!isfinite(start_time)) {
        inst_log(inst, STATUS_ERROR, "startTime must be finite, got %g.", start_time);
        return inst_fail(inst, STATUS_ERROR);
    }
    inst->time = start_time;
    inst->state = ST_INITIALIZATION;
    inst->outputs_stale = 1;
    return STATUS_OK;
}

Status inst_exit_initialization(Instance *inst) {
    Status s = inst_ensure_outputs(inst);
    if (s != STATUS_OK) return s;
    inst->state = inst->model_exchange ? ST_EVENT : ST_STEP;
    inst->first_event = inst->model_exchange;
    return STATUS_OK;
}

Status inst_do_step(Instance *inst, const char *function, double t, double h) {
    Status s;
    if (!(h > 0.0) || !isfinite(h)) {
        inst_log(inst, STATUS_ERROR, "%s: communicationStepSize must be a finite number > 0, got %g.", function, h);
        return inst_fail(inst, STATUS_ERROR);
    }
    if (!isfinite(t) || fabs(t - inst->time) > 1e-9 * fmax(1.0, fabs(t)) + 1e-6 * h) {
        inst_log(inst, STATUS_ERROR,
                 "%s: currentCommunicationPoint %.17g does not match the instance time %.17g.",
                 function, t, inst->time);
        return inst_fail(inst, STATUS_ERROR);
    }
    if (!isfinite(t + h)) { /* the instance time must stay finite */
        inst_log(inst, STATUS_ERROR, "%s: the step from %g by %g ends past the largest time.", function, t, h);
        return inst_fail(inst, STATUS_ERROR);
    }
    inst->time = t;
    s = inst_ensure_outputs(inst); /* the step uses the outputs computed from the inputs at t */
    if (s != STATUS_OK) return s;
    if (model_do_step(inst, h)) return inst_fail(inst, STATUS_ERROR);
    inst->time = t + h;
    inst->outputs_stale = 1;
    return STATUS_OK;
}

Status inst_terminate(Instance *inst) {
    inst->state = ST_TERMINATED;
    return STATUS_OK;
}

static const char *type_name(VarType t) { return t == VT_REAL ? "Real/Float64" : "Integer/Int32"; }

static Status check_vr(Instance *inst, const char *function, VarType type, unsigned vr) {
    if (vr >= N_VARIABLES) {
        inst_log(inst, STATUS_ERROR, "%s: unknown value reference %u (%s has %d variables).",
                 function, vr, MODEL_NAME, N_VARIABLES);
        return STATUS_ERROR;
    }
    if (VARIABLES[vr].type != type) {
        inst_log(inst, STATUS_ERROR, "%s: variable '%s' (value reference %u) is not of type %s.",
                 function, VARIABLES[vr].name, vr, type_name(type));
        return STATUS_ERROR;
    }
    return STATUS_OK;
}

static Status check_arrays(Instance *inst, const char *function, const void *vr, size_t nvr, const void *values) {
    if (nvr > 0 && (!vr || !values)) {
        inst_log(inst, STATUS_ERROR, "%s: NULL array for %zu values.", function, nvr);
        return STATUS_ERROR;
    }
    return STATUS_OK;
}

/* May variable `info` be set in the current state? */
static int settable(const Instance *inst, const VarInfo *info) {
    switch (info->causality) {
    case VC_INPUT:
        return (inst->state & (ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP | ST_EVENT | ST_CONTINUOUS)) != 0;
    case VC_PARAMETER:
        if (info->variability == VV_TUNABLE)
            return (inst->state & (ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP | ST_EVENT)) != 0;
        return (inst->state & (ST_INSTANTIATED | ST_INITIALIZATION)) != 0;
    default:
        return 0;
    }
}

static Status check_value(Instance *inst, const char *function, const VarInfo *info, double x) {
    int below, above;
    if (!isfinite(x)) {
        inst_log(inst, STATUS_ERROR, "%s: '%s' must be a finite number, got %g.", function, info->name, x);
        return STATUS_ERROR;
    }
    below = info->min_open ? !(x > info->min) : !(x >= info->min);
    above = info->max_open ? !(x < info->max) : !(x <= info->max);
    if (below || above) {
        inst_log(inst, STATUS_ERROR, "%s: '%s' = %.17g is out of range, allowed %c%g, %g%c.", function,
                 info->name, x, info->min_open || isinf(info->min) ? '(' : '[', info->min, info->max,
                 info->max_open || isinf(info->max) ? ')' : ']');
        return STATUS_ERROR;
    }
    return STATUS_OK;
}

/* The values that vr[0..nvr) stand for must be nvalues: FMI 2 (arrays = 0) one per slot; FMI 3
 * (arrays = 1) `length` per variable, each vr a variable's first slot. Checked before any
 * value is touched. */
static Status check_counts(Instance *inst, const char *function, VarType type, const unsigned *vr, size_t nvr,
                           size_t nvalues, int arrays) {
    size_t total = 0;
    if (!arrays) total = nvr;
    for (size_t i = 0; arrays && i < nvr; i++) {
        if (check_vr(inst, function, type, vr[i]) != STATUS_OK) return STATUS_ERROR;
        if (VARIABLES[vr[i]].length == 0) {
            inst_log(inst, STATUS_ERROR, "%s: value reference %u is element '%s' of an array, not a variable "
                     "(an array is addressed by its first value reference).", function, vr[i], VARIABLES[vr[i]].name);
            return STATUS_ERROR;
        }
        total += VARIABLES[vr[i]].length;
    }
    if (total != nvalues) {
        inst_log(inst, STATUS_ERROR, "%s: %zu value references stand for %zu values, got nValues = %zu.", function,
                 nvr, total, nvalues);
        return STATUS_ERROR;
    }
    return STATUS_OK;
}

static Status set_slot(Instance *inst, const char *function, VarType type, unsigned slot, double x) {
    const VarInfo *info;
    if (check_vr(inst, function, type, slot) != STATUS_OK) return STATUS_ERROR;
    info = &VARIABLES[slot];
    if (!settable(inst, info)) {
        inst_log(inst, STATUS_ERROR, "%s: variable '%s' (causality %s) cannot be set in state %s.", function,
                 info->name, info->causality == VC_PARAMETER ? "parameter" : info->causality == VC_INPUT ? "input" : "output/local/independent",
                 state_name(inst->state));
        return STATUS_ERROR;
    }
    if (check_value(inst, function, info, x) != STATUS_OK) return STATUS_ERROR;
    inst->v[slot] = x;
    if (info->causality == VC_PARAMETER && info->variability != VV_TUNABLE) inst->initialized = 0;
    return STATUS_OK;
}

Status inst_set(Instance *inst, const char *function, VarType type, const unsigned *vr, size_t nvr,
                const double *real_values, const int32_t *int_values, size_t nvalues, int arrays) {
    const void *values = type == VT_REAL ? (const void *)real_values : (const void *)int_values;
    size_t j = 0;
    if (inst_check_state(inst, function, ST_INSTANTIATED | ST_INITIALIZATION | ST_STEP | ST_EVENT | ST_CONTINUOUS) != STATUS_OK)
        return STATUS_ERROR;
    if (check_arrays(inst, function, vr, nvr, values) != STATUS_OK) return inst_fail(inst, STATUS_ERROR);
    if (check_counts(inst, function, type, vr, nvr, nvalues, arrays) != STATUS_OK) return inst_fail(inst, STATUS_ERROR);
    for (size_t i = 0; i < nvr; i++) {
        const unsigned n = arrays ? VARIABLES[vr[i]].length : 1;
        for (unsigned e = 0; e < n; e++, j++) {
            const double x = type == VT_REAL ? real_values[j] : (double)int_values[j];
            if (set_slot(inst, function, type, vr[i] + e, x) != STATUS_OK) return inst_fail(inst, STATUS_ERROR);
        }
    }
    if (nvr > 0) inst->outputs_stale = 1;
    return STATUS_OK;
}

Status inst_get(Instance *inst, const char *function, VarType type, const unsigned *vr, size_t nvr,
                double *real_values, int32_t *int_values, size_t nvalues, int arrays) {
    void *values = type == VT_REAL ? (void *)real_values : (void *)int_values;
    size_t j = 0;
    if (inst_check_state(inst, function, ST_INITIALIZATION | ST_STEP | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED | ST_ERROR) != STATUS_OK)
        return STATUS_ERROR;
    if (check_arrays(inst, function, vr, nvr, values) != STATUS_OK) return inst_fail(inst, STATUS_ERROR);
    if (check_counts(inst, function, type, vr, nvr, nvalues, arrays) != STATUS_OK) return inst_fail(inst, STATUS_ERROR);
    if (inst->state != ST_ERROR && inst_ensure_outputs(inst) != STATUS_OK) return STATUS_ERROR;
    for (size_t i = 0; i < nvr; i++) {
        if (check_vr(inst, function, type, vr[i]) != STATUS_OK) return inst_fail(inst, STATUS_ERROR);
        if (vr[i] == VR_time) inst->v[VR_time] = inst->time;
        for (unsigned e = 0, n = arrays ? VARIABLES[vr[i]].length : 1; e < n; e++, j++) {
            if (type == VT_REAL)
                real_values[j] = inst->v[vr[i] + e];
            else
                int_values[j] = (int32_t)inst->v[vr[i] + e];
        }
    }
    return STATUS_OK;
}

Status inst_no_such_type(Instance *inst, const char *function, const char *type, const unsigned *vr, size_t nvr) {
    if (nvr == 0) return STATUS_OK;
    if (!vr) {
        inst_log(inst, STATUS_ERROR, "%s: NULL value reference array.", function);
    } else {
        inst_log(inst, STATUS_ERROR, "%s: %s has no %s variable (value reference %u).", function, MODEL_NAME, type, vr[0]);
    }
    return inst_fail(inst, STATUS_ERROR);
}

/* ---------------------------------------------------------------- FMU state */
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
        if ((info->causality == VC_PARAMETER || info->causality == VC_INPUT) && check_value(inst, function, info, x) != STATUS_OK)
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
