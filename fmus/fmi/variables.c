/* Shared FMI layer: the variable table and checked access to the variables: value references,
 * types, causality/variability against the state, finiteness and declared ranges (see
 * instance.h: inst_set, inst_get). */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "model.h"

const VarInfo VARIABLES[N_VARIABLES] = VARIABLE_TABLE;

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

Status inst_check_value(Instance *inst, const char *function, const VarInfo *info, double x) {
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
/* FMI 3: the first slot that value reference vr stands for, and how many: a variable's first slot
 * and its `length`, or, at FLAT_VR_BASE + slot, that one slot (the flat view). FMI 2: vr, one. */
static unsigned first_slot(unsigned vr, int arrays) { return arrays && vr >= FLAT_VR_BASE ? vr - FLAT_VR_BASE : vr; }
static unsigned slot_count(unsigned vr, int arrays) { return !arrays || vr >= FLAT_VR_BASE ? 1 : VARIABLES[vr].length; }

static Status check_counts(Instance *inst, const char *function, VarType type, const unsigned *vr, size_t nvr,
                           size_t nvalues, int arrays) {
    size_t total = 0;
    if (!arrays) total = nvr;
    for (size_t i = 0; arrays && i < nvr; i++) {
        if (vr[i] >= FLAT_VR_BASE) { /* one element of the flat view */
            if (check_vr(inst, function, type, vr[i] - FLAT_VR_BASE) != STATUS_OK) return STATUS_ERROR;
            total += 1;
            continue;
        }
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
                 inst_state_name(inst->state));
        return STATUS_ERROR;
    }
    if (inst_check_value(inst, function, info, x) != STATUS_OK) return STATUS_ERROR;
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
        const unsigned n = slot_count(vr[i], arrays), first = first_slot(vr[i], arrays);
        for (unsigned e = 0; e < n; e++, j++) {
            const double x = type == VT_REAL ? real_values[j] : (double)int_values[j];
            if (set_slot(inst, function, type, first + e, x) != STATUS_OK) return inst_fail(inst, STATUS_ERROR);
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
        const unsigned first = first_slot(vr[i], arrays);
        if (check_vr(inst, function, type, first) != STATUS_OK) return inst_fail(inst, STATUS_ERROR);
        if (first == VR_time) inst->v[VR_time] = inst->time;
        for (unsigned e = 0, n = slot_count(vr[i], arrays); e < n; e++, j++) {
            if (type == VT_REAL)
                real_values[j] = inst->v[first + e];
            else
                int_values[j] = (int32_t)inst->v[first + e];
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
