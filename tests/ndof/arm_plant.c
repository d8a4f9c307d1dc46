/* The true arm in manipulator form: A = H(q), f = -C q', B = I, d = H d_acc (a constant
 * acceleration disturbance DISTURBANCE on each joint). */
#include "arm.h"
#include "plant_dynamics.h"

#define DISTURBANCE 0.5

void plant_dynamics(const Instance *inst, double t, const double *q, const double *qd, PlantDynamics *out) {
    const Arm a = arm(1.0);
    (void)inst;
    (void)t;
    out->A_identity = 0;
    arm_mass(&a, q[1], out->A);
    arm_coriolis(&a, q[1], qd, out->f);
    out->B[0] = out->B[3] = 1.0;
    out->B[1] = out->B[2] = 0.0;
    out->d[0] = (out->A[0] + out->A[1]) * DISTURBANCE;
    out->d[1] = (out->A[2] + out->A[3]) * DISTURBANCE;
}

void plant_outputs(Instance *inst, double t, const double *q, const double *qd) {
    (void)inst;
    (void)t;
    (void)q;
    (void)qd;
}

void plant_actuator(const double *u, double *applied) {
    for (int i = 0; i < N_DOF; i++) applied[i] = u[i];
}

int plant_validate(Instance *inst) {
    (void)inst;
    return 0;
}
