/* The controller's model of a plant of the paper's class (1) with n = N_DOF coordinates:
 *   Â(x1)·qdd = f̂(x1, x2) + B̂(x1, x2)·u + d,   x1 = q, x2 = qd.
 * A controller FMU (PSMC, SMC) evaluates Â, f̂, B̂ and their partial derivatives through
 * this one function; another plant of the class is one new file that implements it, not a
 * new controller. The model's estimated parameters are the controller's variables, read
 * with V(name) (for the underwater vehicle: m_hat, c_hat).
 *
 * Layout (n = N_DOF, matrices row-major): df_dx1[i*n + j] = ∂f̂_i/∂x1_j; dA_dx1[j] is the
 * matrix ∂Â/∂x1_j, db_dx1[j] the matrix ∂B̂/∂x1_j, db_dx2[j] the matrix ∂B̂/∂x2_j. */
#ifndef PSMC_PLANT_MODEL_H
#define PSMC_PLANT_MODEL_H

#include "instance.h"

typedef struct {
    double A[N_DOF * N_DOF], dA_dx1[N_DOF][N_DOF * N_DOF];  /* Â and ∂Â/∂x1_j (j = 0..n-1) */
    double f[N_DOF], df_dx1[N_DOF * N_DOF], df_dx2[N_DOF * N_DOF];   /* f̂; [i*n+j] = ∂f̂_i/∂x_j */
    double b[N_DOF * N_DOF], db_dx1[N_DOF][N_DOF * N_DOF], db_dx2[N_DOF][N_DOF * N_DOF]; /* B̂ and ∂B̂/∂x_j */
    int A_identity;           /* 1: Â = I (general form): A and dA_dx1 unused, no solve */
} PlantModel;

void plant_model_eval(const Instance *inst, const double *x1, const double *x2, PlantModel *out);

/* The force the actuator delivers for the command u, as the controller knows it: the same
 * physical limits as the plant's plant_actuator (one spec generates both). Elementwise:
 * applied may be u itself. */
void plant_model_actuator(const double *u, double *applied);

#endif
