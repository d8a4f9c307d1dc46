/* Envelope: the exact min and max of every step of up to N_CH signals d_c = x_c - y_c per
 * coordinate (each x_c, y_c, lo_c, hi_c an array of N_DOF), per bucket of `bucket` communication
 * points (component.toml's equations). A host that reads the outputs after every bucket-th step
 * gets the extremes of every step it did not read. Channel k = c N_DOF + i is x_c[i] - y_c[i].
 *
 * State in inst->mem: [0] the samples folded into the current bucket, [1 .. N_CH N_DOF] the lows,
 * [N_CH N_DOF + 1 .. 2 N_CH N_DOF] the highs (channel k at 1 + k and 1 + N_CH N_DOF + k). */
#include <stdint.h>
#include <string.h>

#include "model.h"

#define N_CH 8
#define COUNT (inst->mem[0])
#define LO(k) (inst->mem[1 + (k)])
#define HI(k) (inst->mem[1 + N_CH * N_DOF + (k)])

_Static_assert(1 + 2 * N_CH * N_DOF == MODEL_MEMORY,
               "Envelope: memory (+ memory_per_dof) in component.toml must be 1 + 2 N_CH N_DOF");

static const int VR_X[N_CH] = {VR_x1, VR_x2, VR_x3, VR_x4, VR_x5, VR_x6, VR_x7, VR_x8};
static const int VR_Y[N_CH] = {VR_y1, VR_y2, VR_y3, VR_y4, VR_y5, VR_y6, VR_y7, VR_y8};
static const int VR_LO[N_CH] = {VR_lo1, VR_lo2, VR_lo3, VR_lo4, VR_lo5, VR_lo6, VR_lo7, VR_lo8};
static const int VR_HI[N_CH] = {VR_hi1, VR_hi2, VR_hi3, VR_hi4, VR_hi5, VR_hi6, VR_hi7, VR_hi8};

int model_validate(Instance *inst) {
    (void)inst;
    return 0;
}

int model_initialize(Instance *inst) {
    memset(inst->mem, 0, MODEL_MEMORY * sizeof(double));
    for (int c = 0; c < N_CH; c++)
        for (int i = 0; i < N_DOF; i++) inst->v[VR_LO[c] + i] = inst->v[VR_HI[c] + i] = 0.0;
    return 0;
}

/* The channels in use per coordinate: the parameter's range [1, N_CH] is checked by the FMI layer. */
static int used(const Instance *inst) {
    const int n = (int)inst->v[VR_channels];
    return n < 1 ? 1 : n > N_CH ? N_CH : n;
}

/* The count in mem, checked: a deserialized FMU state may hold any bytes (an integer in
 * [0, bucket]; the cast is safe once the range is known). */
static int count_ok(Instance *inst) {
    const double n = COUNT;
    if (!(n >= 0.0 && n <= V(bucket) && (double)(int64_t)n == n)) {
        inst_log(inst, STATUS_ERROR, "Envelope: corrupt state (bucket count %g, bucket %g).", n, V(bucket));
        return 0;
    }
    return 1;
}

int model_update_outputs(Instance *inst) {
    const int any = COUNT > 0.0, n = used(inst);
    if (!count_ok(inst)) return 1;
    for (int c = 0; c < n; c++) {
        for (int i = 0; i < N_DOF; i++) {
            inst->v[VR_LO[c] + i] = any ? LO(c * N_DOF + i) : 0.0;
            inst->v[VR_HI[c] + i] = any ? HI(c * N_DOF + i) : 0.0;
        }
    }
    V(samples) = COUNT;
    return 0;
}

/* Fold the current sample into the bucket; a full bucket is replaced by a new one. (Plain
 * comparisons, not fmin/fmax: the inputs are finite, checked by the FMI layer, and so is each
 * difference, checked here.) */
int model_do_step(Instance *inst, double h) {
    const int n = used(inst);
    int fresh;
    (void)h;
    if (!count_ok(inst)) return 1;
    if (COUNT >= V(bucket)) COUNT = 0.0;
    fresh = COUNT == 0.0;
    for (int c = 0; c < n; c++) {
        for (int i = 0; i < N_DOF; i++) {
            const int k = c * N_DOF + i;
            const double d = inst->v[VR_X[c] + i] - inst->v[VR_Y[c] + i];
            if (!(d - d == 0.0)) { /* inf - inf or inf: not finite */
                if (N_DOF == 1)
                    inst_log(inst, STATUS_ERROR, "Envelope: x%d - y%d = %g is not finite at t = %g.", c + 1, c + 1, d, inst->time);
                else
                    inst_log(inst, STATUS_ERROR, "Envelope: x%d[%d] - y%d[%d] = %g is not finite at t = %g.", c + 1, i + 1,
                             c + 1, i + 1, d, inst->time);
                return 1;
            }
            if (fresh || d < LO(k)) LO(k) = d;
            if (fresh || d > HI(k)) HI(k) = d;
        }
    }
    COUNT += 1.0;
    return 0;
}
