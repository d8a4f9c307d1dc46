/* Underwater vehicle model as the controller knows it (paper Section IV), one coordinate:
 *   m_hat qdd + c_hat qd |qd| = u   =>   f = -(c_hat/m_hat) x2 |x2|,  b = 1/m_hat  (general form). */
#include <math.h>
#include <string.h>

#include "plant_model.h"

void plant_model_eval(const Instance *inst, const double *x1, const double *x2, PlantModel *out) {
    const double m_hat = V(m_hat), c_hat = V(c_hat);
    (void)x1;
    memset(out, 0, sizeof *out);
    out->A_identity = 1;
    out->f[0] = -(c_hat / m_hat) * x2[0] * fabs(x2[0]);
    out->df_dx2[0] = -2.0 * (c_hat / m_hat) * fabs(x2[0]);
    out->b[0] = 1.0 / m_hat;
}

/* No physical limit of its own (the PSMC's u_max is the controller's). */
void plant_model_actuator(const double *u, double *applied) { applied[0] = u[0]; }
