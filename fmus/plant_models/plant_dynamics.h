/* The true plant of the paper's class (1) with n = N_DOF coordinates, as the Plant FMU
 * integrates it:
 *   A(q, qd, t)·qdd = f + B·u + d.
 * General form (A_identity = 1): qdd = f + B·u + d, A unused, no solve. Manipulator form
 * M(q)·qdd + C(q, qd)·qd + g(q) = tau: A = M, f = -(C·qd + g), B = I, d a torque.
 * The built-in underwater vehicle (n = 1) implements it in underwater_plant.c; a plant spec's
 * generated C implements the same four functions. Parameters are the FMU's variables, read
 * with V(name) (scalars) and VA(name)[i] (per-coordinate arrays). */
#ifndef PSMC_PLANT_DYNAMICS_H
#define PSMC_PLANT_DYNAMICS_H

#include "instance.h"

typedef struct {
    double A[N_DOF * N_DOF];  /* mass-like matrix, row-major; ignored when A_identity */
    double f[N_DOF];          /* general form: f;  manipulator form: -(C(q,qd)·qd + g(q)) */
    double B[N_DOF * N_DOF];  /* general form: B;  manipulator form: identity */
    double d[N_DOF];          /* disturbance (general form: an acceleration; manipulator form: a torque) */
    int A_identity;           /* 1: general form, qdd = f + B·u + d without a solve */
} PlantDynamics;

/* The terms of A·qdd = f + B·u + d at time t and state (q, qd), each of length N_DOF. */
void plant_dynamics(const Instance *inst, double t, const double *q, const double *qd, PlantDynamics *out);

/* The plant's extra outputs (e.g. the underwater vehicle's true m, c) at (t, q, qd). */
void plant_outputs(Instance *inst, double t, const double *q, const double *qd);

/* The force the actuator delivers for the command u: each u_i within the plant's physical
 * limits [u_min_i, u_max_i] (a plant spec's [actuator] table; none for the built-in plant).
 * Elementwise: applied may be u itself. */
void plant_actuator(const double *u, double *applied);

/* Cross-parameter checks of the plant: 0, or logs with inst_log and returns 1. */
int plant_validate(Instance *inst);

#endif
