/* Proxy-based sliding mode controller (paper eqs. 2, 3, 7, 12, 13; DESIGN.md section 3).
 *
 * Sampled data: at t_k the outputs are computed from the inputs; u = f_PD is held over
 * [t_k, t_k + h) and is also the reaction force on the proxy, so the proxy acceleration
 * (f_smc - u)/m_p is constant over the step and (p, pd) are integrated exactly. */
#include <math.h>

#include "model.h"
#include "plant_model.h"

enum { SURFACE_REFERENCE_ACCELERATION = 0, SURFACE_LITERAL = 1 };

/* fhat1 = fhat(x1, x2) + bhat(x1, x2) * force and its partials d/dx1..d/dx4, where the
 * force is the coupling f_PD = P(x3 - x1) + D(x4 - x2) (possibly limited). */
typedef struct {
    double fhat1, d1, d2, d3, d4;
} Coupled;

static Coupled coupled(const Instance *inst, double x1, double x2, double force) {
    PlantModel pm;
    Coupled c;
    plant_model_eval(inst, x1, x2, &pm);
    c.fhat1 = pm.f + pm.b * force;
    c.d1 = pm.df_dx1 + pm.db_dx1 * force - pm.b * V(P);
    c.d2 = pm.df_dx2 + pm.db_dx2 * force - pm.b * V(D);
    c.d3 = pm.b * V(P);
    c.d4 = pm.b * V(D);
    return c;
}

/* The force the plant receives: f clipped to [-u_max, u_max] (u_max > 0), then to the actuator's
 * physical limits (plant_model_actuator); the proxy feels the same force. */
static double limit(const Instance *inst, double f) {
    const double m = V(u_max);
    return plant_model_actuator(m > 0.0 ? fmax(-m, fmin(m, f)) : f);
}

int model_validate(Instance *inst) {
    (void)inst;
    return 0;
}

int model_initialize(Instance *inst) {
    V(p) = V(p0);
    V(pd) = V(pd0);
    return 0;
}

int model_update_outputs(Instance *inst) {
    const double x1 = V(q), x2 = V(qd), x3 = V(p), x4 = V(pd);
    const double x1d = V(q_d), x2d = V(qd_d), x2dd = V(qdd_d);
    const double u = limit(inst, V(P) * (x3 - x1) + V(D) * (x4 - x2));
    const Coupled a = coupled(inst, x1, x2, u);
    const double f2 = -u / V(m_p);
    double e3, dfhat1d, s, K, sgn;

    if ((int)V(surface) == SURFACE_LITERAL) {
        /* fhat1d = fhat1(x1d, x2d, x3, x4); its derivative through x1d, x2d only */
        const double ud = limit(inst, V(P) * (x3 - x1d) + V(D) * (x4 - x2d));
        const Coupled ad = coupled(inst, x1d, x2d, ud);
        e3 = a.fhat1 - ad.fhat1;
        dfhat1d = ad.d1 * x2d + ad.d2 * x2dd;
    } else {
        e3 = a.fhat1 - x2dd;
        dfhat1d = V(qddd_d);
    }
    s = V(c1) * (x1 - x1d) + V(c2) * (x2 - x2d) + e3;
    K = V(c1) * x2 + V(c2) * a.fhat1 + a.d1 * x2 + a.d2 * a.fhat1 + a.d3 * x4 + a.d4 * f2
        - V(c1) * x2d - V(c2) * x2dd - dfhat1d;
    sgn = (s > 0.0) - (s < 0.0);
    if (!(a.d4 != 0.0) || !isfinite(a.d4)) {
        inst_log(inst, STATUS_ERROR, "PSMC: dfhat1/dx4 = %g cannot be inverted (check D and m_hat).", a.d4);
        return 1;
    }
    V(u) = u;
    V(f_smc) = -(V(m_p) / a.d4) * (K + V(k) * sgn + V(lambda) * s);
    V(s) = s;
    V(e1) = x1 - x1d;
    V(e2) = x2 - x2d;
    V(e3) = e3;
    V(fhat1) = a.fhat1;
    V(dfhat1_dx2) = a.d2;
    return 0;
}

int model_do_step(Instance *inst, double h) {
    const double acc = (V(f_smc) - V(u)) / V(m_p);
    const double p = V(p) + V(pd) * h + 0.5 * acc * h * h, pd = V(pd) + acc * h;
    if (!isfinite(p) || !isfinite(pd)) {
        inst_log(inst, STATUS_ERROR, "PSMC: the proxy state became non-finite in the step from t = %g.", inst->time);
        return 1;
    }
    V(p) = p;
    V(pd) = pd;
    return 0;
}
