/* Shared FMI layer, Model Exchange: the state machine and checked access to the continuous
 * states, derivatives, event indicators and nominals of a model with interfaces = ["cs", "me"]
 * (model.h, the model_* functions under MODEL_EXCHANGE). Both fmi2Functions.c and
 * fmi3Functions.c call these; compiled only into such components' FMUs.
 *
 * States (instance.h): Instantiated -> Initialization Mode -> Event Mode <-> Continuous-Time
 * Mode -> Terminated; Error after any error. Each function names the states it is allowed in
 * and refuses, with a log message, a co-simulation instance, a wrong number of states or
 * event indicators, NULL arrays and non-finite values. */
#include <math.h>
#include <stddef.h>

#include "exchange.h"

static Status fail(Instance *inst) { return inst_fail(inst, STATUS_ERROR); }

Status inst_me_begin(Instance *inst, const char *function, unsigned allowed) {
    if (!inst->model_exchange) {
        inst_log(inst, STATUS_ERROR, "%s: %s was instantiated for co-simulation, not Model Exchange.", function, MODEL_NAME);
        return fail(inst);
    }
    return inst_check_state(inst, function, allowed);
}

/* nx (or nz) must be `expected` and the array not NULL. */
static Status check_size(Instance *inst, const char *function, const void *x, size_t n, size_t expected, const char *what) {
    if (n != expected) {
        inst_log(inst, STATUS_ERROR, "%s: %s has %zu %s, got %zu.", function, MODEL_NAME, expected, what, n);
        return fail(inst);
    }
    if (n > 0 && !x) {
        inst_log(inst, STATUS_ERROR, "%s: NULL array for %zu %s.", function, n, what);
        return fail(inst);
    }
    return STATUS_OK;
}

static Status check_finite(Instance *inst, const char *function, const double *x, size_t n, const char *what) {
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(x[i])) {
            inst_log(inst, STATUS_ERROR, "%s: %s[%zu] = %g is not finite.", function, what, i, x[i]);
            return fail(inst);
        }
    }
    return STATUS_OK;
}

/* `allowed`: the adaptor's, as the standards differ. FMI 2 (as the Reference FMUs for FMI 2):
 * Event and Continuous-Time Mode; FMI 3.0: Continuous-Time Mode only (or Step Mode, for a
 * co-simulation FMU with hasEventMode, which these are not). */
Status inst_me_enter_event_mode(Instance *inst, const char *function, unsigned allowed) {
    if (inst_me_begin(inst, function, allowed) != STATUS_OK) return STATUS_ERROR;
    inst->state = ST_EVENT;
    return STATUS_OK;
}

Status inst_me_update_discrete(Instance *inst, const char *function, double *next_event) {
    if (inst_me_begin(inst, function, ST_EVENT) != STATUS_OK) return STATUS_ERROR;
    if (inst_ensure_outputs(inst) != STATUS_OK) return STATUS_ERROR;
    if (model_update_discrete(inst, inst->first_event, next_event)) return fail(inst);
    inst->first_event = 0;
    inst->outputs_stale = 1;
    return STATUS_OK;
}

Status inst_me_enter_continuous(Instance *inst, const char *function) {
    if (inst_me_begin(inst, function, ST_EVENT) != STATUS_OK) return STATUS_ERROR;
    inst->state = ST_CONTINUOUS;
    return STATUS_OK;
}

Status inst_me_completed_step(Instance *inst, const char *function, const void *enter_event, const void *terminate) {
    if (inst_me_begin(inst, function, ST_CONTINUOUS) != STATUS_OK) return STATUS_ERROR;
    if (!enter_event || !terminate) {
        inst_log(inst, STATUS_ERROR, "%s: NULL output argument.", function);
        return fail(inst);
    }
    return STATUS_OK;
}

Status inst_me_set_time(Instance *inst, const char *function, double t) {
    if (inst_me_begin(inst, function, ST_EVENT | ST_CONTINUOUS) != STATUS_OK) return STATUS_ERROR;
    if (!isfinite(t)) {
        inst_log(inst, STATUS_ERROR, "%s: time must be finite, got %g.", function, t);
        return fail(inst);
    }
    inst->time = t;
    inst->outputs_stale = 1;
    return STATUS_OK;
}

Status inst_me_set_states(Instance *inst, const char *function, const double *x, size_t nx) {
    if (inst_me_begin(inst, function, ST_CONTINUOUS) != STATUS_OK) return STATUS_ERROR;
    if (check_size(inst, function, x, nx, N_STATES, "continuous states") != STATUS_OK) return STATUS_ERROR;
    if (check_finite(inst, function, x, nx, "x") != STATUS_OK) return STATUS_ERROR;
    if (inst_ensure_initialized(inst) != STATUS_OK) return STATUS_ERROR; /* parameters checked, states set once */
    if (model_set_states(inst, x)) return fail(inst);
    inst->outputs_stale = 1;
    return STATUS_OK;
}

#define ME_GET_STATES (ST_INITIALIZATION | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED | ST_ERROR)

/* The checks every getter shares; the model initialized for its parameters. */
static Status begin_get(Instance *inst, const char *function, const void *x, size_t n, size_t expected, const char *what) {
    if (inst_me_begin(inst, function, ME_GET_STATES) != STATUS_OK) return STATUS_ERROR;
    if (check_size(inst, function, x, n, expected, what) != STATUS_OK) return STATUS_ERROR;
    if (inst->state == ST_ERROR && !inst->initialized) {
        inst_log(inst, STATUS_ERROR, "%s: %s has no valid state (it failed before its initialization).", function, MODEL_NAME);
        return STATUS_ERROR;
    }
    return inst->state == ST_ERROR ? STATUS_OK : inst_ensure_outputs(inst);
}

Status inst_me_get_states(Instance *inst, const char *function, double *x, size_t nx) {
    if (begin_get(inst, function, x, nx, N_STATES, "continuous states") != STATUS_OK) return STATUS_ERROR;
    return model_get_states(inst, x) ? fail(inst) : STATUS_OK;
}

Status inst_me_get_derivatives(Instance *inst, const char *function, double *dx, size_t nx) {
    if (begin_get(inst, function, dx, nx, N_STATES, "continuous states") != STATUS_OK) return STATUS_ERROR;
    if (model_derivatives(inst, dx)) return fail(inst);
    return check_finite(inst, function, dx, nx, "the derivative");
}

Status inst_me_get_event_indicators(Instance *inst, const char *function, double *z, size_t nz) {
    if (begin_get(inst, function, z, nz, N_EVENT_INDICATORS, "event indicators") != STATUS_OK) return STATUS_ERROR;
    return model_event_indicators(inst, z) ? fail(inst) : STATUS_OK;
}

/* `allowed`: FMI 2 from Instantiated on (not in Initialization Mode); FMI 3.0 in Initialization
 * Mode and after (Initialized, Terminated), not in Instantiated. */
Status inst_me_get_nominals(Instance *inst, const char *function, double *x, size_t nx, unsigned allowed) {
    if (inst_me_begin(inst, function, allowed) != STATUS_OK) return STATUS_ERROR;
    if (check_size(inst, function, x, nx, N_STATES, "continuous states") != STATUS_OK) return STATUS_ERROR;
    model_nominals(inst, x);
    return STATUS_OK;
}

Status inst_me_count(Instance *inst, const char *function, size_t *n, size_t value) {
    if (inst_me_begin(inst, function, ST_INSTANTIATED | ST_INITIALIZATION | ST_EVENT | ST_CONTINUOUS | ST_TERMINATED | ST_ERROR) != STATUS_OK)
        return STATUS_ERROR;
    if (!n) {
        inst_log(inst, STATUS_ERROR, "%s: NULL output argument.", function);
        return fail(inst);
    }
    *n = value;
    return STATUS_OK;
}
