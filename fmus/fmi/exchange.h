/* Shared FMI layer, Model Exchange (exchange.c): each function checks that the instance is a
 * Model Exchange one, the state, the sizes and the arrays, then calls the model (model.h). */
#ifndef PSMC_EXCHANGE_H
#define PSMC_EXCHANGE_H

#include "model.h"

#if MODEL_EXCHANGE
Status inst_me_begin(Instance *inst, const char *function, unsigned allowed);
Status inst_me_enter_event_mode(Instance *inst, const char *function, unsigned allowed);
Status inst_me_update_discrete(Instance *inst, const char *function, double *next_event);
Status inst_me_enter_continuous(Instance *inst, const char *function);
Status inst_me_completed_step(Instance *inst, const char *function, const void *enter_event, const void *terminate);
Status inst_me_set_time(Instance *inst, const char *function, double t);
Status inst_me_set_states(Instance *inst, const char *function, const double *x, size_t nx);
Status inst_me_get_states(Instance *inst, const char *function, double *x, size_t nx);
Status inst_me_get_derivatives(Instance *inst, const char *function, double *dx, size_t nx);
Status inst_me_get_event_indicators(Instance *inst, const char *function, double *z, size_t nz);
Status inst_me_get_nominals(Instance *inst, const char *function, double *x, size_t nx, unsigned allowed);
Status inst_me_count(Instance *inst, const char *function, size_t *n, size_t value);
#endif

#endif
