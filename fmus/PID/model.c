/* PID baseline: u = P e + I integral(e) + D (qd_d - qd), e = q_d - q, held over the
 * communication step; the integral advances by e h (forward Euler) in doStep. */
#include <math.h>

#include "model.h"

int model_validate(Instance *inst) {
    (void)inst;
    return 0;
}

int model_initialize(Instance *inst) {
    V(integral) = 0.0;
    return 0;
}

int model_update_outputs(Instance *inst) {
    const double u = V(P) * (V(q_d) - V(q)) + V(I) * V(integral) + V(D) * (V(qd_d) - V(qd));
    V(e) = V(q_d) - V(q);
    V(u) = V(u_max) > 0.0 ? fmax(-V(u_max), fmin(V(u_max), u)) : u;
    return 0;
}

int model_do_step(Instance *inst, double h) {
    V(integral) += V(e) * h;
    return 0;
}
