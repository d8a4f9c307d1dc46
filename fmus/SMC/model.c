/* Conventional sliding mode controller acting on the plant directly (the baseline of
 * the paper's Figs. 8-9): s = e2 + c e1, and with the model qdd = fhat + bhat u,
 *   u = (qdd_d - fhat - c e2 - k sgn(s) - lambda s) / bhat,
 * held over the communication step. Stateless. */
#include <math.h>

#include "model.h"
#include "plant_model.h"

int model_validate(Instance *inst) {
    (void)inst;
    return 0;
}

int model_initialize(Instance *inst) {
    (void)inst;
    return 0;
}

int model_update_outputs(Instance *inst) {
    const double e1 = V(q) - V(q_d), e2 = V(qd) - V(qd_d), s = e2 + V(c) * e1;
    const double sgn = (s > 0.0) - (s < 0.0);
    PlantModel pm;
    double u;
    plant_model_eval(inst, V(q), V(qd), &pm);
    if (!(pm.b != 0.0) || !isfinite(pm.b)) {
        inst_log(inst, STATUS_ERROR, "SMC: bhat = %g cannot be inverted (check m_hat).", pm.b);
        return 1;
    }
    u = (V(qdd_d) - pm.f - V(c) * e2 - V(k) * sgn - V(lambda) * s) / pm.b;
    V(u) = plant_model_actuator(V(u_max) > 0.0 ? fmax(-V(u_max), fmin(V(u_max), u)) : u);
    V(s) = s;
    V(e1) = e1;
    V(e2) = e2;
    return 0;
}

int model_do_step(Instance *inst, double h) {
    (void)inst;
    (void)h;
    return 0;
}
