/* Shared FMI layer: logging, lifecycle and the co-simulation state machine (see instance.h);
 * checked variable access in variables.c, the FMU state in fmu_state.c. */
#if defined(__MINGW32__) && !defined(__USE_MINGW_ANSI_STDIO)
#define __USE_MINGW_ANSI_STDIO 1 /* C99 printf family (%zu) instead of msvcrt's */
#endif
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

const char *inst_state_name(State s) {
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
    inst_log(inst, STATUS_ERROR, "%s must not be called in state %s.", function, inst_state_name(inst->state));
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

/* The parameters are validated and the states set here; the outputs are not computed yet: the
 * first get or step computes them from the inputs as the importer has set them by then (a
 * master connects the inputs after this call), never from their start values alone. */
Status inst_exit_initialization(Instance *inst) {
    Status s = inst_ensure_initialized(inst);
    if (s != STATUS_OK) return s;
    inst->outputs_stale = 1;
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
