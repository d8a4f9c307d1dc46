/* Slotine & Li's 2-link planar arm with a load (DESIGN.md section 7), for the n = 2 tests of
 * the vector law (not shipped): H(q) q'' + C(q, q') q' = tau,
 *   H = [[a1 + 2 a3 cos q2 + 2 a4 sin q2, a2 + a3 cos q2 + a4 sin q2], [a2 + a3 cos q2 + a4 sin q2, a2]],
 *   C q' = [-h q2' q1' - h (q1' + q2') q2', h q1'^2],  h = a3 sin q2 - a4 cos q2. */
#ifndef ARM_H
#define ARM_H

#include <math.h>

typedef struct {
    double a1, a2, a3, a4;
} Arm;

/* me and I1 scaled by `error` (1 for the true arm): m1 = 1, l1 = 1, me = 2, delta_e = 30 deg,
 * I1 = 0.12, lc1 = 0.5, Ie = 0.25, lce = 0.6. */
static Arm arm(double error) {
    const double m1 = 1.0, l1 = 1.0, me = 2.0 * error, de = 30.0 * 3.141592653589793 / 180.0, I1 = 0.12 * error;
    const double lc1 = 0.5, Ie = 0.25, lce = 0.6;
    Arm a;
    a.a1 = I1 + m1 * lc1 * lc1 + Ie + me * lce * lce + me * l1 * l1;
    a.a2 = Ie + me * lce * lce;
    a.a3 = me * l1 * lce * cos(de);
    a.a4 = me * l1 * lce * sin(de);
    return a;
}

static void arm_mass(const Arm *a, double q2, double *H) {
    const double c = cos(q2), s = sin(q2);
    H[0] = a->a1 + 2.0 * a->a3 * c + 2.0 * a->a4 * s;
    H[1] = H[2] = a->a2 + a->a3 * c + a->a4 * s;
    H[3] = a->a2;
}

/* -C(q, q') q' */
static void arm_coriolis(const Arm *a, double q2, const double *qd, double *f) {
    const double h = a->a3 * sin(q2) - a->a4 * cos(q2);
    f[0] = h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]);
    f[1] = -h * qd[0] * qd[0];
}

#endif
