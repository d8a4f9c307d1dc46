/* Underwater vehicle, paper eq. (17):
 *   m(t) qdd + c(t) qd |qd| = u + d1(t),  m = m0 + m1 sin(|qd| t),  c = c0 + c1 sin(|qd| t),
 *   d1 = d_amp sin(d_omega t).
 * doStep integrates it with n_sub classical RK4 steps, u held over the step. */
#include <math.h>

#include "model.h"

typedef struct {
    double m0, m1, c0, c1, d_amp, d_omega;
} Params;

static Params params(const Instance *inst) {
    const Params p = {V(m0), V(m1), V(c0), V(c1), V(d_amp), V(d_omega)};
    return p;
}

static double mass(const Params *p, double t, double qd) { return p->m0 + p->m1 * sin(fabs(qd) * t); }
static double drag(const Params *p, double t, double qd) { return p->c0 + p->c1 * sin(fabs(qd) * t); }

static double acceleration(const Params *p, double t, double qd, double u) {
    return (u + p->d_amp * sin(p->d_omega * t) - drag(p, t, qd) * qd * fabs(qd)) / mass(p, t, qd);
}

int model_validate(Instance *inst) {
    if (!(V(m1) < V(m0))) {
        inst_log(inst, STATUS_ERROR, "Plant: m1 (%g) must be < m0 (%g) so that the mass stays positive.", V(m1), V(m0));
        return 1;
    }
    return 0;
}

int model_initialize(Instance *inst) {
    V(q) = V(q0);
    V(qd) = V(qd0);
    return 0;
}

int model_update_outputs(Instance *inst) {
    const Params p = params(inst);
    V(m) = mass(&p, inst->time, V(qd));
    V(c) = drag(&p, inst->time, V(qd));
    V(qdd) = acceleration(&p, inst->time, V(qd), V(u));
    return 0;
}

int model_do_step(Instance *inst, double h) {
    const Params p = params(inst);
    const int n = (int)V(n_sub);
    const double dt = h / n, u = V(u);
    double q = V(q), v = V(qd);
    for (int i = 0; i < n; i++) {
        const double t = inst->time + i * dt;
        const double k1 = acceleration(&p, t, v, u);
        const double k2 = acceleration(&p, t + 0.5 * dt, v + 0.5 * dt * k1, u);
        const double k3 = acceleration(&p, t + 0.5 * dt, v + 0.5 * dt * k2, u);
        const double k4 = acceleration(&p, t + dt, v + dt * k3, u);
        q += dt / 6.0 * (v + 2.0 * (v + 0.5 * dt * k1) + 2.0 * (v + 0.5 * dt * k2) + (v + dt * k3));
        v += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    if (!isfinite(q) || !isfinite(v)) {
        inst_log(inst, STATUS_ERROR, "Plant: the state became non-finite in the step from t = %g (u = %g).", inst->time, u);
        return 1;
    }
    V(q) = q;
    V(qd) = v;
    return 0;
}
