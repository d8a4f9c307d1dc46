/* The interface between the shared FMI layer and a model: a model.c holds only
 * physics and implements these four functions. All return 0 on success; on failure
 * they log with inst_log(inst, STATUS_ERROR, ...) and return non-zero. */
#ifndef PSMC_MODEL_H
#define PSMC_MODEL_H

#include "instance.h"

/* Cross-parameter checks that a single variable's range cannot express. */
int model_validate(Instance *inst);

/* Parameters are fixed: set the internal states (outputs that are states) from them. */
int model_initialize(Instance *inst);

/* Compute the outputs from the inputs, parameters and states at inst->time. */
int model_update_outputs(Instance *inst);

/* Advance the states from inst->time to inst->time + h, inputs held. */
int model_do_step(Instance *inst, double h);

#if MODEL_EXCHANGE
/* Model Exchange (a component with interfaces = ["cs", "me"]; exchange.c calls these). The
 * continuous states are N_STATES doubles, the event indicators N_EVENT_INDICATORS (config.h).
 * The same physics as model_do_step: the importer's solver integrates dx/dt = model_derivatives. */
int model_get_states(Instance *inst, double *x);             /* x[N_STATES] from the variables */
int model_set_states(Instance *inst, const double *x);       /* the variables from x (finite) */
int model_derivatives(Instance *inst, double *dx);           /* dx/dt at inst->time */
int model_event_indicators(Instance *inst, double *z);       /* z[N_EVENT_INDICATORS] at inst->time */
void model_nominals(const Instance *inst, double *x);        /* a nominal size of each state */
/* Event Mode: update the discrete states at inst->time (`initial`: the event of the end of
 * Initialization Mode); *next_event is the next time event, or INFINITY for none. */
int model_update_discrete(Instance *inst, int initial, double *next_event);
#endif

#endif
