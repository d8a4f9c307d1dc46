/* A bare instance for ctypes (tests only): a model.c without the FMI layer. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "model.h"

#define EXPORT __attribute__((visibility("default")))

static char last_error[512];

void inst_log(Instance *inst, Status status, const char *fmt, ...) {
    va_list args;
    (void)inst;
    (void)status;
    va_start(args, fmt);
    vsnprintf(last_error, sizeof last_error, fmt, args);
    va_end(args);
}

EXPORT Instance *drv_new(void) {
    Instance *inst = calloc(1, sizeof(Instance));
#if MODEL_MEMORY > 0
    if (inst) inst->mem = calloc(MODEL_MEMORY, sizeof(double));
#endif
    return inst;
}
EXPORT void drv_free(Instance *inst) {
#if MODEL_MEMORY > 0
    free(inst->mem);
#endif
    free(inst);
}
EXPORT double *drv_values(Instance *inst) { return inst->v; }
EXPORT int drv_n_variables(void) { return N_VARIABLES; }
EXPORT void drv_set_time(Instance *inst, double t) { inst->time = t; }
EXPORT int drv_initialize(Instance *inst) { return model_validate(inst) || model_initialize(inst); }
EXPORT int drv_update(Instance *inst) { return model_update_outputs(inst); }
EXPORT int drv_step(Instance *inst, double h) { return model_do_step(inst, h); }
EXPORT const char *drv_error(void) { return last_error; }
