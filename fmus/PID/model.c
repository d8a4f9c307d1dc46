/* PID baseline, per coordinate i = 0..N_DOF-1 (its own gains and limit):
 * u_i = P_i e_i + I_i integral_i + D_i (qd_d_i - qd_i), e_i = q_d_i - q_i, held over the
 * communication step; each integral advances by e_i h (forward Euler) in doStep. */
#include <math.h>

#include "model.h"

int model_validate(Instance *inst) {
    (void)inst;
    return 0;
}

int model_initialize(Instance *inst) {
    for (int i = 0; i < N_DOF; i++) VA(integral)[i] = 0.0;
    return 0;
}

int model_update_outputs(Instance *inst) {
    for (int i = 0; i < N_DOF; i++) {
        const double u = VA(P)[i] * (VA(q_d)[i] - VA(q)[i]) + VA(I)[i] * VA(integral)[i] + VA(D)[i] * (VA(qd_d)[i] - VA(qd)[i]);
        const double u_max = VA(u_max)[i];
        VA(e)[i] = VA(q_d)[i] - VA(q)[i];
        if (isnan(u)) {   /* never clipped into a limit */
            inst_log(inst, STATUS_ERROR, "%s '%s': the control u[%d] is not a number at t = %g (q = %g, q_d = %g).",
                     MODEL_NAME, inst->name, i + 1, inst->time, VA(q)[i], VA(q_d)[i]);
            return 1;
        }
        VA(u)[i] = u_max > 0.0 && u > u_max ? u_max : u_max > 0.0 && u < -u_max ? -u_max : u;
    }
    return 0;
}

int model_do_step(Instance *inst, double h) {
    for (int i = 0; i < N_DOF; i++) VA(integral)[i] += VA(e)[i] * h;
    return 0;
}
