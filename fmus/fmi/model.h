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

#endif
