/* The controller's model of a plant of the paper's class (1):
 *   qdd = f(x1, x2) + b(x1, x2) u + d,   x1 = q, x2 = qd.
 * A controller FMU (PSMC, SMC) evaluates f-hat, b-hat and their partial derivatives
 * through this one function; another plant of the class is one new file that
 * implements it, not a new controller. The model's estimated parameters are the
 * controller's variables, read with V(name) (for the underwater vehicle: m_hat, c_hat). */
#ifndef PSMC_PLANT_MODEL_H
#define PSMC_PLANT_MODEL_H

#include "instance.h"

typedef struct {
    double f, df_dx1, df_dx2; /* f-hat and its partials */
    double b, db_dx1, db_dx2; /* b-hat and its partials */
} PlantModel;

void plant_model_eval(const Instance *inst, double x1, double x2, PlantModel *out);

/* The force the actuator delivers for the command u, as the controller knows it: the same
 * physical limits [u_min, u_max] as the plant's plant_actuator (one spec generates both). */
double plant_model_actuator(double u);

#endif
