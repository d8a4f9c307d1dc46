/* Conventional sliding mode controller acting on the plant directly (the baseline of
 * the paper's Figs. 8-9), n = N_DOF coordinates with per-coordinate gains:
 * s = e2 + c∘e1, and with the model Â qdd = f̂ + B̂ u,
 *   u = B̂⁻¹ (qdd_d − f̂ − c∘e2 − k∘sgn(s) − λ∘s)          (Â = I, general form),
 *   u = B̂⁻¹ (Â (qdd_d − c∘e2 − k∘sgn(s) − λ∘s) − f̂)    (otherwise),
 * each u_i clipped to [−u_max_i, u_max_i] (u_max_i > 0) and to the actuator's limits, held over
 * the communication step (LU of B̂; for n = 1: u = (...)/b̂). Stateless. */
#include <math.h>

#include "linalg.h"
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

/* The right-hand side B̂·u of the law (see the header). */
static void target(const Instance *inst, const PlantModel *pm, const double *e2, const double *s, double *r) {
    const double *c = VA(c), *k = VA(k), *lambda = VA(lambda), *qdd_d = VA(qdd_d);
    double a[N_DOF];
    for (int i = 0; i < N_DOF; i++) {
        const double sgn = (s[i] > 0.0) - (s[i] < 0.0);
        r[i] = qdd_d[i] - pm->f[i] - c[i] * e2[i] - k[i] * sgn - lambda[i] * s[i];
        a[i] = qdd_d[i] - c[i] * e2[i] - k[i] * sgn - lambda[i] * s[i];
    }
    if (pm->A_identity) return;
    mat_vec(N_DOF, pm->A, a, r);
    for (int i = 0; i < N_DOF; i++) r[i] -= pm->f[i];
}

int model_update_outputs(Instance *inst) {
    const double *u_max = VA(u_max);
    double e1[N_DOF], e2[N_DOF], s[N_DOF], u[N_DOF];
    PlantModel pm;
    for (int i = 0; i < N_DOF; i++) {
        e1[i] = VA(q)[i] - VA(q_d)[i];
        e2[i] = VA(qd)[i] - VA(qd_d)[i];
        s[i] = e2[i] + VA(c)[i] * e1[i];
    }
    plant_model_eval(inst, VA(q), VA(qd), &pm);
    target(inst, &pm, e2, s, u);
    if (linalg_solve(N_DOF, pm.b, u)) {
#if N_DOF == 1
        inst_log(inst, STATUS_ERROR, "SMC: bhat = %g cannot be inverted (check m_hat).", pm.b[0]);
#else
        inst_log(inst, STATUS_ERROR, "SMC: the model's B-hat (%d x %d) cannot be inverted (check the model).", N_DOF, N_DOF);
#endif
        return 1;
    }
    for (int i = 0; i < N_DOF; i++) {
        if (isnan(u[i])) {   /* never clipped into a limit */
            inst_log(inst, STATUS_ERROR, "%s '%s': the control u[%d] is not a number at t = %g (q = %g, qd = %g).",
                     MODEL_NAME, inst->name, i + 1, inst->time, VA(q)[i], VA(qd)[i]);
            return 1;
        }
        u[i] = u_max[i] > 0.0 && u[i] > u_max[i] ? u_max[i] : u_max[i] > 0.0 && u[i] < -u_max[i] ? -u_max[i] : u[i];
    }
    plant_model_actuator(u, VA(u));
    for (int i = 0; i < N_DOF; i++) {
        VA(s)[i] = s[i];
        VA(e1)[i] = e1[i];
        VA(e2)[i] = e2[i];
    }
    return 0;
}

int model_do_step(Instance *inst, double h) {
    (void)inst;
    (void)h;
    return 0;
}
