/* Reference trajectory, per coordinate i = 0..N_DOF-1: sine, the paper's eq. (18) gap, or
 * square wave, each with its own shape, amplitude, period, offset, phase and gap times.
 * Stateless: the outputs are functions of time; the jumps of gap and square carry no impulse
 * in the derivatives (they are zero between jumps). */
#include <math.h>

#include "model.h"

enum { SHAPE_SINE = 0, SHAPE_GAP = 1, SHAPE_SQUARE = 2 };
static const double PI = 3.14159265358979323846;

int model_validate(Instance *inst) {
    for (int i = 0; i < N_DOF; i++) {
        if (VA(gap_end)[i] < VA(gap_start)[i]) {
            if (N_DOF == 1)
                inst_log(inst, STATUS_ERROR, "Reference: gap_end (%g) must be >= gap_start (%g).", VA(gap_end)[i], VA(gap_start)[i]);
            else
                inst_log(inst, STATUS_ERROR, "Reference: gap_end[%d] (%g) must be >= gap_start[%d] (%g).", i + 1,
                         VA(gap_end)[i], i + 1, VA(gap_start)[i]);
            return 1;
        }
    }
    return 0;
}

int model_initialize(Instance *inst) {
    (void)inst;
    return 0;
}

/* Coordinate i's q_d, qd_d, qdd_d, qddd_d at time t. */
static void coordinate(Instance *inst, int i, double t) {
    const double w = 2.0 * PI / VA(period)[i], a = w * t + VA(phase)[i], A = VA(amplitude)[i];
    const int shape = (int)VA(shape)[i];
    double *q = &VA(q_d)[i], *qd = &VA(qd_d)[i], *qdd = &VA(qdd_d)[i], *qddd = &VA(qddd_d)[i];
    if (shape == SHAPE_SQUARE) {
        *q = VA(offset)[i] + (sin(a) >= 0.0 ? A : -A);
        *qd = *qdd = *qddd = 0.0;
    } else if (shape == SHAPE_GAP && t >= VA(gap_start)[i] && t < VA(gap_end)[i]) {
        *q = *qd = *qdd = *qddd = 0.0;
    } else {
        *q = VA(offset)[i] + A * sin(a);
        *qd = A * w * cos(a);
        *qdd = -A * w * w * sin(a);
        *qddd = -A * w * w * w * cos(a);
    }
}

int model_update_outputs(Instance *inst) {
    for (int i = 0; i < N_DOF; i++) coordinate(inst, i, inst->time);
    return 0;
}

int model_do_step(Instance *inst, double h) {
    (void)inst;
    (void)h;
    return 0;
}
