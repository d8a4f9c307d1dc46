/* Underwater vehicle model as the controller knows it (paper Section IV):
 *   m_hat qdd + c_hat qd |qd| = u   =>   f = -(c_hat/m_hat) x2 |x2|,  b = 1/m_hat. */
#include <math.h>

#include "plant_model.h"

void plant_model_eval(const Instance *inst, double x1, double x2, PlantModel *out) {
    const double m_hat = V(m_hat), c_hat = V(c_hat);
    (void)x1;
    out->f = -(c_hat / m_hat) * x2 * fabs(x2);
    out->df_dx1 = 0.0;
    out->df_dx2 = -2.0 * (c_hat / m_hat) * fabs(x2);
    out->b = 1.0 / m_hat;
    out->db_dx1 = 0.0;
    out->db_dx2 = 0.0;
}

/* No physical limit of its own (the PSMC's u_max is the controller's). */
double plant_model_actuator(double u) { return u; }
