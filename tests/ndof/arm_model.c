/* The controller's arm (me and I1 20 % high) in manipulator form with its partials:
 *   Â = H(x1), ∂Â/∂x1_2 = [[-2 a3 s + 2 a4 c, -a3 s + a4 c], [-a3 s + a4 c, 0]],
 *   f̂ = -C x2 = [h (2 x2_1 x2_2 + x2_2^2), -h x2_1^2],  h' = dh/dq2 = a3 c + a4 s,  B̂ = I. */
#include <string.h>

#include "arm.h"
#include "plant_model.h"

void plant_model_eval(const Instance *inst, const double *x1, const double *x2, PlantModel *out) {
    const Arm a = arm(1.2);
    const double c = cos(x1[1]), s = sin(x1[1]);
    const double h = a.a3 * s - a.a4 * c, dh = a.a3 * c + a.a4 * s;
    (void)inst;
    memset(out, 0, sizeof *out);
    out->A_identity = 0;
    arm_mass(&a, x1[1], out->A);
    out->dA_dx1[1][0] = -2.0 * a.a3 * s + 2.0 * a.a4 * c;
    out->dA_dx1[1][1] = out->dA_dx1[1][2] = -a.a3 * s + a.a4 * c;
    arm_coriolis(&a, x1[1], x2, out->f);
    out->df_dx1[1] = dh * (2.0 * x2[0] * x2[1] + x2[1] * x2[1]); /* ∂f̂_1/∂q2 */
    out->df_dx1[3] = -dh * x2[0] * x2[0];                         /* ∂f̂_2/∂q2 */
    out->df_dx2[0] = 2.0 * h * x2[1];
    out->df_dx2[1] = 2.0 * h * (x2[0] + x2[1]);
    out->df_dx2[2] = -2.0 * h * x2[0];
    out->b[0] = out->b[3] = 1.0;
}

void plant_model_actuator(const double *u, double *applied) {
    for (int i = 0; i < N_DOF; i++) applied[i] = u[i];
}
