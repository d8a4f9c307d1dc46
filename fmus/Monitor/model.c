/* Monitor: running metrics of a tracking loop of N_DOF coordinates (component.toml's equations),
 * the same definitions as psmc_cosim/analysis/metrics.py and the report's bound quantities, on
 * every step and without a recording.
 *
 * A sample is the inputs at a communication point. Outputs cover the committed samples and
 * the current one: computing them folds the current sample into a copy of the accumulator, the
 * pending one, which doStep commits (inst_do_step computes the outputs just before the step).
 * Each coordinate has its own accumulator (monitor.h: Coord, folded by coordinate.c) and its
 * own elements of every per-coordinate output; the sample count, the chattering window, the
 * divergence and the first exit from the box are shared. The memory layout is monitor.h's. */
#include <math.h>
#include <string.h>

#include "monitor.h"

#define ACC_SIZE (sizeof(Accumulator) / sizeof(double))
#define COMMITTED ((Accumulator *)inst->mem)
#define PENDING ((Accumulator *)(inst->mem + ACC_SIZE))
#define RINGS (inst->mem + 2 * ACC_SIZE)
#define RING_T RINGS                                                 /* the samples' times */
#define RING(i, sig) (RINGS + (1 + N_CHATTER * (i) + (sig)) * RING_MAX) /* coordinate i's u, q, p */

_Static_assert(sizeof(Coord) == COORD_DOUBLES * sizeof(double), "Monitor: Coord must be COORD_DOUBLES doubles");
_Static_assert(sizeof(Accumulator) == (HEAD_DOUBLES + N_DOF * COORD_DOUBLES) * sizeof(double),
               "Monitor: Accumulator must be HEAD_DOUBLES + N_DOF COORD_DOUBLES doubles");
/* component.toml: memory = 2 HEAD_DOUBLES + RING_MAX, memory_per_dof = 2 COORD_DOUBLES + 3 RING_MAX */
_Static_assert(2 * ACC_SIZE + (1 + N_CHATTER * N_DOF) * RING_MAX == MODEL_MEMORY,
               "Monitor: memory + N_DOF memory_per_dof in component.toml must be 2 ACC_SIZE + (1 + 3 N_DOF) RING_MAX");

/* An accumulator in mem (the committed or the pending one) with its counts, checked: a
 * deserialized FMU state may hold any bytes, and counts become indices. */
typedef struct {
    Accumulator *a;
    int64_t count, n;
} Acc;

static int is_count(double x, double max) { return isfinite(x) && x >= 0.0 && x <= max && x == floor(x); }

static int load(const Instance *inst, Accumulator *at, Acc *acc) {
    int ok = is_count(at->count, 9e15) && is_count(at->n, RING_MAX - 1) &&
             !(at->n > 0 && ((int64_t)at->n & 1) == 0) && is_count(at->box_sig, N_RANGE * N_DOF);
    for (int i = 0; i < N_DOF; i++) ok = ok && is_count(at->c[i].jumps, 9e15);
    if (!ok) {
        inst_log((Instance *)inst, STATUS_ERROR, "Monitor: corrupted running state (counts out of range).");
        return 1;
    }
    acc->a = at;
    acc->count = (int64_t)at->count;
    acc->n = (int64_t)at->n;
    return 0;
}

/* Coordinate i's inputs, and its row of the coupling a = C2 + J2 (C2 = diag(c2), J2 =
 * dfhat1_dx2, row-major): g = sum_j |a_ij|, gd = sum_j |a_ij| |d_j|, each sum from its first
 * term (for N_DOF = 1: |c2 + J2| and |c2 + J2| |d| = |g d|, bit for bit). */
static CoordSample coordinate_sample(const Instance *inst, int i) {
    const double *row = VA(dfhat1_dx2) + i * N_DOF;
    CoordSample x = {VA(e1)[i], VA(s)[i], VA(u)[i], VA(q)[i], VA(q_d)[i], VA(p)[i], VA(qdd)[i], VA(qd)[i],
                     VA(fhat1)[i], VA(f_smc)[i], VA(pd)[i], VA(f_contact)[i], VA(u_applied)[i], VA(q_meas)[i],
                     VA(qd_meas)[i], row[i], 0.0, 0.0};
    for (int j = 0; j < N_DOF; j++) {
        const double a = fabs(j == i ? VA(c2)[i] + row[j] : row[j]);
        const double ad = a * fabs(VA(qdd)[j] - VA(fhat1)[j]);
        x.g = j == 0 ? a : x.g + a;
        x.gd = j == 0 ? ad : x.gd + ad;
    }
    return x;
}

/* ---------------------------------------------------------------- chattering */
/* With n = 1 the average is the signal itself and r = 0: the index stays 0. */
static int chatter_ready(const Acc *acc) { return acc->n >= 3 && acc->count >= acc->n; }

/* Ring slots of samples i - m, i - m - 1 and i - 2m - 1, i = count the current sample. */
typedef struct {
    int64_t mid, before, far;
} Slots;

static Slots slots(const Acc *acc) {
    const int64_t i = acc->count, m = (acc->n - 1) / 2, len = acc->n + 1;
    Slots sl = {(i - m) % len, (i - m - 1) % len, (i - 2 * m - 1) % len};
    return sl;
}

/* r_(k+1) - r_k for the newest k = i - m - 1, with x_i the current sample. */
static double chatter_step(const Acc *acc, const Slots *sl, const double *r, double xi) {
    return (r[sl->mid] - r[sl->before]) - (xi - r[sl->far]) / (double)acc->n;
}

static void fold_chattering(const Instance *inst, const Acc *acc, int i, Coord *c, const CoordSample *x) {
    Slots sl;
    if (!chatter_ready(acc)) return;
    sl = slots(acc);
    c->tv[CH_U] += fabs(chatter_step(acc, &sl, RING(i, CH_U), x->u));
    c->tv[CH_Q] += fabs(chatter_step(acc, &sl, RING(i, CH_Q), x->q));
    c->tv[CH_P] += fabs(chatter_step(acc, &sl, RING(i, CH_P), x->p));
}

/* Fold the current sample into acc->a (not committed: the rings are untouched). The box's first
 * exit is the first coordinate's first signal (q, qd, u) outside at the first such sample. */
static void fold(const Instance *inst, Acc *acc) {
    Accumulator *a = acc->a;
    const double t = inst->time;
    for (int i = 0; i < N_DOF; i++) {
        const CoordSample x = coordinate_sample(inst, i);
        const int first = fold_coordinate(inst, i, &a->c[i], acc->count, a->h, t, &x);
        fold_chattering(inst, acc, i, &a->c[i], &x);
        if (first && a->box_t < 0.0) {
            a->box_t = t;
            a->box_sig = N_RANGE * i + first;
        }
        if (a->diverged_at < 0.0 && fabs(x.q) > VA(q_limit)[i]) a->diverged_at = t;
    }
}

int model_validate(Instance *inst) {
    (void)inst;
    return 0;
}

int model_initialize(Instance *inst) {
    Accumulator *a = COMMITTED;
    memset(inst->mem, 0, MODEL_MEMORY * sizeof(double));
    a->diverged_at = a->box_t = -1.0;
    for (int i = 0; i < N_DOF; i++) init_coordinate(&a->c[i]);
    a->sample_t = NAN; /* the pending accumulator holds no sample yet */
    memcpy(PENDING, COMMITTED, sizeof(Accumulator));
    return 0;
}

/* ---------------------------------------------------------------- outputs of coordinate i */
/* The jump outputs, the open window's result included (as if it ended at the current sample). */
static void jump_outputs(Instance *inst, int i, const Coord *c) {
    static const int vr[MAX_JUMPS][4] = {
        {VR_jump1_time, VR_jump1_size, VR_jump1_overshoot, VR_jump1_settling},
        {VR_jump2_time, VR_jump2_size, VR_jump2_overshoot, VR_jump2_settling},
        {VR_jump3_time, VR_jump3_size, VR_jump3_overshoot, VR_jump3_settling},
        {VR_jump4_time, VR_jump4_size, VR_jump4_overshoot, VR_jump4_settling}};
    const JumpTotals r = jump_totals(c);
    for (int j = 0; j < MAX_JUMPS; j++)
        for (int f = 0; f < 4; f++) inst->v[vr[j][f] + i] = c->jump_log[j][f];
    if (r.j >= 0 && r.j < MAX_JUMPS) {
        inst->v[vr[r.j][2] + i] = r.os;
        inst->v[vr[r.j][3] + i] = r.ts;
    }
    VA(jumps)[i] = c->jumps;
    VA(overshoot)[i] = r.os_max;
    VA(settling_time)[i] = r.ts_max;
    VA(unsettled)[i] = r.unsettled;
}

static void surface_outputs(Instance *inst, int i, const Coord *c) {
    VA(max_e1)[i] = c->max_e1;
    VA(max_error)[i] = c->max_error;
    VA(peak_u)[i] = c->peak_u;
    VA(reaching_time)[i] = isfinite(c->t_reach) ? c->t_reach : -1.0;
    VA(sup_s)[i] = c->sup_s;
    VA(sup_d)[i] = c->sup_d;
    VA(sup_g)[i] = c->sup_g;
    VA(sup_gd)[i] = c->sup_gd;
    VA(sup_qdd)[i] = c->sup_qdd;
    VA(sup_acc)[i] = c->sup_acc;
    VA(sup_slip)[i] = c->sup_slip;
    VA(sup_w)[i] = c->sup_w;
    VA(kappa)[i] = c->kappa;
    VA(sup_e1_settled)[i] = c->sup_e1_settled;
    VA(max_dfhat1_dx2)[i] = c->max_dfdx2;
}

/* Before the first sample min/max are +inf/-inf internally; the outputs stay finite (0). */
static void range_outputs(Instance *inst, int i, const Coord *c) {
    static const int vr[N_RANGE][3] = {{VR_min_q, VR_max_q, VR_box_exit_q}, {VR_min_qd, VR_max_qd, VR_box_exit_qd},
                                       {VR_min_u, VR_max_u, VR_box_exit_u}};
    for (int k = 0; k < N_RANGE; k++) {
        for (int j = 0; j < 2; j++) {
            const double x = c->range[k][j];
            inst->v[vr[k][j] + i] = isinf(x) ? 0.0 : x;
        }
        inst->v[vr[k][2] + i] = c->exit[k];
    }
    VA(s_exit_time)[i] = c->s_exit;
}

static void fault_outputs(Instance *inst, int i, const Coord *c) {
    const double n = c->nq_n;
    VA(fault_start_time)[i] = c->f_start;
    VA(fault_end_time)[i] = c->f_end;
    VA(fault_error)[i] = c->f_e;
    VA(recovery_overshoot)[i] = window_overshoot(&c->rec);
    VA(recovery_settling)[i] = window_settling(&c->rec);
    VA(recovery_force)[i] = c->f_force;
    VA(peak_contact)[i] = c->peak_contact;
    VA(noise_q_std)[i] = n > 0.0 ? sqrt(c->nq_m2 / n) : 0.0;
    VA(noise_qd_std)[i] = n > 0.0 ? sqrt(c->nqd_m2 / n) : 0.0;
}

static void chattering_outputs(Instance *inst, const Acc *acc, int i, const Coord *c) {
    if (chatter_ready(acc)) {
        const double span = RING_T[slots(acc).mid] - acc->a->t_mid;
        VA(chattering_u)[i] = c->tv[CH_U] / span;
        VA(chattering_q)[i] = c->tv[CH_Q] / span;
        VA(chattering_p)[i] = c->tv[CH_P] / span;
    } else {
        VA(chattering_u)[i] = VA(chattering_q)[i] = VA(chattering_p)[i] = 0.0;
    }
}

/* Fold the current sample into the pending accumulator (a copy of the committed one) and
 * write the outputs from it. */
int model_update_outputs(Instance *inst) {
    Acc acc;
    memcpy(PENDING, COMMITTED, sizeof(Accumulator));
    if (load(inst, PENDING, &acc)) return 1;
    fold(inst, &acc);
    acc.a->sample_t = inst->time;
    for (int i = 0; i < N_DOF; i++) {
        const Coord *c = &acc.a->c[i];
        surface_outputs(inst, i, c);
        chattering_outputs(inst, &acc, i, c);
        fault_outputs(inst, i, c);
        range_outputs(inst, i, c);
        jump_outputs(inst, i, c);
    }
    V(box_exit_time) = acc.a->box_t;
    V(box_exit_signal) = acc.a->box_sig;
    V(diverged) = acc.a->diverged_at >= 0.0;
    V(diverged_at) = acc.a->diverged_at;
    V(samples) = acc.count + 1;
    return 0;
}

/* The chattering window in samples, from the first step h: chatter_window / h rounded half to
 * even (as Python's round), made odd. */
static int set_window(Instance *inst, Acc *acc, double h) {
    const double n = fmax(1.0, rint(V(chatter_window) / h));
    const double odd = fmod(n, 2.0) == 0.0 ? n + 1.0 : n;
    if (!(odd + 1.0 <= RING_MAX)) {
        inst_log(inst, STATUS_ERROR, "Monitor: chatter_window / step = %g samples; at most %d (shorten chatter_window "
                 "or take a larger step).", odd, RING_MAX - 1);
        return 1;
    }
    acc->n = (int64_t)odd;
    acc->a->n = odd;
    acc->a->h = h;
    return 0;
}

/* Put the current sample in the rings at slot count mod (n + 1). */
static void ring_put(Instance *inst, const Acc *acc) {
    const int64_t slot = acc->count % (acc->n + 1);
    RING_T[slot] = inst->time;
    for (int i = 0; i < N_DOF; i++) {
        RING(i, CH_U)[slot] = VA(u)[i];
        RING(i, CH_Q)[slot] = VA(q)[i];
        RING(i, CH_P)[slot] = VA(p)[i];
    }
}

/* Commit the pending accumulator (the current sample folded in) and put the sample in the rings;
 * fold anew when the step's time is not the pending sample's (a host's time, within the
 * layer's tolerance, replaced the instance's after the outputs were computed). */
int model_do_step(Instance *inst, double h) {
    Acc acc;
    if (PENDING->sample_t != inst->time) {
        memcpy(PENDING, COMMITTED, sizeof(Accumulator));
        if (load(inst, PENDING, &acc)) return 1;
        fold(inst, &acc);
    } else if (load(inst, PENDING, &acc)) {
        return 1;
    }
    if (acc.n == 0 && set_window(inst, &acc, h)) return 1;
    if (acc.count == (acc.n - 1) / 2) acc.a->t_mid = inst->time;
    ring_put(inst, &acc);
    acc.a->count = (double)(acc.count + 1);
    acc.a->sample_t = NAN; /* committed: the next outputs fold the next sample */
    memcpy(COMMITTED, PENDING, sizeof(Accumulator));
    return 0;
}
