/* Underwater vehicle, paper eq. (17), as the true plant (one coordinate, general form):
 *   m(t) qdd + c(t) qd |qd| = u + d1(t),  m = m0 + m1 sin(|qd| t),  c = c0 + c1 sin(|qd| t),
 *   d1 = d_amp sin(d_omega t)
 * =>  f = -c qd |qd| / m,  B = 1/m,  d = d1/m. */
#include <math.h>

#include "plant_dynamics.h"

static double mass(const Instance *inst, double t, double qd) { return V(m0) + V(m1) * sin(fabs(qd) * t); }
static double drag(const Instance *inst, double t, double qd) { return V(c0) + V(c1) * sin(fabs(qd) * t); }

void plant_dynamics(const Instance *inst, double t, const double *q, const double *qd, PlantDynamics *out) {
    const double m = mass(inst, t, qd[0]);
    (void)q;
    out->A_identity = 1;
    out->A[0] = 1.0;
    out->f[0] = -drag(inst, t, qd[0]) * qd[0] * fabs(qd[0]) / m;
    out->B[0] = 1.0 / m;
    out->d[0] = V(d_amp) * sin(V(d_omega) * t) / m;
}

void plant_outputs(Instance *inst, double t, const double *q, const double *qd) {
    (void)q;
    V(m) = mass(inst, t, qd[0]);
    V(c) = drag(inst, t, qd[0]);
}

/* The thruster of eq. (17) has no limit of its own (the PSMC's u_max is the controller's). */
void plant_actuator(const double *u, double *applied) { applied[0] = u[0]; }

int plant_validate(Instance *inst) {
    if (!(V(m1) < V(m0))) {
        inst_log(inst, STATUS_ERROR, "Plant: m1 (%g) must be < m0 (%g) so that the mass stays positive.", V(m1), V(m0));
        return 1;
    }
    return 0;
}
