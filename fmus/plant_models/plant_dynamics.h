/* The true plant of the paper's class (1), as the Plant FMU integrates it:
 *   qdd = f(q, qd, t) + b(q, qd, t) u + d(q, qd, t).
 * The built-in underwater vehicle implements it in underwater_plant.c; a plant spec's
 * generated C implements the same three functions. Parameters are the FMU's variables,
 * read with V(name). */
#ifndef PSMC_PLANT_DYNAMICS_H
#define PSMC_PLANT_DYNAMICS_H

#include "instance.h"

typedef struct {
    double f, b, d;
} PlantDynamics;

/* qdd = f + b·u + d at time t and state (q, qd). */
void plant_dynamics(const Instance *inst, double t, double q, double qd, PlantDynamics *out);

/* The plant's extra outputs (e.g. the underwater vehicle's true m, c) at (t, q, qd). */
void plant_outputs(Instance *inst, double t, double q, double qd);

/* The force the actuator delivers for the command u: u within the plant's physical limits
 * [u_min, u_max] (a plant spec's [actuator] table; none for the built-in plant). */
double plant_actuator(double u);

/* Cross-parameter checks of the plant: 0, or logs with inst_log and returns 1. */
int plant_validate(Instance *inst);

#endif
