/* Reference trajectory: sine, the paper's eq. (18) gap, or square wave. Stateless:
 * the outputs are functions of time; the jumps of gap and square carry no impulse
 * in the derivatives (they are zero between jumps). */
#include <math.h>

#include "model.h"

enum { SHAPE_SINE = 0, SHAPE_GAP = 1, SHAPE_SQUARE = 2 };
static const double PI = 3.14159265358979323846;

int model_validate(Instance *inst) {
    if (V(gap_end) < V(gap_start)) {
        inst_log(inst, STATUS_ERROR, "Reference: gap_end (%g) must be >= gap_start (%g).", V(gap_end), V(gap_start));
        return 1;
    }
    return 0;
}

int model_initialize(Instance *inst) {
    (void)inst;
    return 0;
}

int model_update_outputs(Instance *inst) {
    const double t = inst->time, w = 2.0 * PI / V(period), a = w * t + V(phase), A = V(amplitude);
    const int shape = (int)V(shape);
    if (shape == SHAPE_SQUARE) {
        V(q_d) = V(offset) + (sin(a) >= 0.0 ? A : -A);
        V(qd_d) = V(qdd_d) = V(qddd_d) = 0.0;
    } else if (shape == SHAPE_GAP && t >= V(gap_start) && t < V(gap_end)) {
        V(q_d) = V(qd_d) = V(qdd_d) = V(qddd_d) = 0.0;
    } else {
        V(q_d) = V(offset) + A * sin(a);
        V(qd_d) = A * w * cos(a);
        V(qdd_d) = -A * w * w * sin(a);
        V(qddd_d) = -A * w * w * w * cos(a);
    }
    return 0;
}

int model_do_step(Instance *inst, double h) {
    (void)inst;
    (void)h;
    return 0;
}
