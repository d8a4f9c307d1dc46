/* Monitor: running metrics of a tracking loop (component.toml's equations), the same
 * definitions as psmc_cosim/analysis/metrics.py and the report's bound quantities, on every step and
 * without a recording.
 *
 * A sample is the inputs at a communication point. Outputs cover the committed samples and
 * the current one: computing them folds the current sample into a copy of the accumulator, the
 * pending one, which doStep commits (inst_do_step computes the outputs just before the step).
 * All running state lives in inst->mem: the accumulator A_* below, the pending accumulator,
 * then the chattering window's ring buffer of the last n + 1 samples of t, u, q and p. */
#include <float.h>
#include <math.h>
#include <string.h>

#include "model.h"

#define MAX_JUMPS 4 /* jumps with outputs of their own (jump1_* .. jump4_*) */
#define N_BOX_SIGNALS 3 /* box_exit_signal: 0 none, 1 q, 2 qd, 3 u */

enum {
    A_COUNT,        /* committed samples */
    A_QD_LAST,      /* q_d of the last committed sample */
    A_H,            /* the first step (0 until then) */
    A_MAX_E1, A_MAX_ERROR, A_PEAK_U, A_MAX_DFDX2,
    A_T_REACH,      /* the first reaching time (inf until then) */
    /* The current stretch: from reach_start, then from each jump; its own reaching time. */
    A_ST_STARTED, A_ST_SIGN, A_ST_REACH, A_PREV_IN, A_S_PREV,
    A_SUP_S, A_SUP_D, A_SUP_G, A_SUP_GD, A_SUP_QDD, A_SUP_ACC, A_SUP_SLIP, A_SUP_W,
    A_KAPPA, A_SUP_E1_SETTLED,
    A_JUMPS, A_OS_MAX, A_TS_MAX, A_UNSETTLED,
    A_WIN,          /* the open jump window (W_SIZE doubles, W_* below) */
    A_JUMP_LOG = A_WIN + 5, /* MAX_JUMPS x (time, size, overshoot, settling or -1) */
    /* Faults: the first and last active sample, the error E, the recovery window after it. */
    A_F_START = A_JUMP_LOG + 4 * MAX_JUMPS, A_F_END, A_F_IN, A_F_E_ALL, A_F_E, A_F_FORCE, A_PEAK_CONTACT,
    A_REC,          /* the recovery window (W_SIZE doubles) */
    A_NQ_N = A_REC + 5, A_NQ_MEAN, A_NQ_M2, A_NQD_MEAN, A_NQD_M2, /* Welford sums of the sensor noise */
    A_N,            /* chattering window in samples (odd; 0 until the first step) */
    A_T_MID,        /* t of sample m = (n - 1) / 2 */
    A_TV_U, A_TV_Q, A_TV_P,
    A_DIVERGED_AT,
    A_SAMPLE_T,     /* in the pending accumulator: the time of the sample folded in */
    A_RANGE,        /* min and max of q, qd and u over every sample (2 N_RANGE doubles: R_* below) */
    A_BOX_T = A_RANGE + 6, /* the first sample outside the box (-1 while none) */
    A_BOX_SIG,      /* which signal left it first: 0 none, 1 q, 2 qd, 3 u */
    A_EXIT,         /* each signal's first sample outside its interval (N_RANGE doubles, -1 while none) */
    A_S_EXIT = A_EXIT + 3, /* the first sample after reaching with |s| > s_limit (-1 while none) */
    ACC_USED
};
#define ACC_SIZE 96
enum { SIG_T, SIG_U, SIG_Q, SIG_P, N_SIGNALS };
#define RING_MAX 4104 /* (MODEL_MEMORY - 2 ACC_SIZE) / N_SIGNALS: n + 1 <= RING_MAX */
#define COMMITTED (inst->mem)
#define PENDING (inst->mem + ACC_SIZE)
#define RING(sig) (inst->mem + 2 * ACC_SIZE + (sig) * RING_MAX)

_Static_assert(ACC_USED <= ACC_SIZE, "Monitor: ACC_SIZE too small");
_Static_assert(2 * ACC_SIZE + N_SIGNALS * RING_MAX == MODEL_MEMORY,
               "Monitor: memory in component.toml must be 2 ACC_SIZE + N_SIGNALS * RING_MAX");

typedef struct {
    double t, e1, s, u, q, q_d, p;
    double qdd, qd, fhat1, dfhat1_dx2, f_smc, pd;
    double f_contact, u_applied, q_meas, qd_meas;
} Sample;

/* An accumulator in mem (the committed or the pending one) with its counts, checked: a
 * deserialized FMU state may hold any bytes, and counts become indices. */
typedef struct {
    double *a;
    int64_t count, n;
} Acc;

static int is_count(double x, double max) { return isfinite(x) && x >= 0.0 && x <= max && x == floor(x); }

static int load(const Instance *inst, double *at, Acc *acc) {
    acc->a = at;
    if (!is_count(acc->a[A_COUNT], 9e15) || !is_count(acc->a[A_N], RING_MAX - 1) ||
        (acc->a[A_N] > 0 && ((int64_t)acc->a[A_N] & 1) == 0) || !is_count(acc->a[A_JUMPS], 9e15) ||
        !is_count(acc->a[A_BOX_SIG], N_BOX_SIGNALS)) {
        inst_log((Instance *)inst, STATUS_ERROR, "Monitor: corrupted running state (counts out of range).");
        return 1;
    }
    acc->count = (int64_t)acc->a[A_COUNT];
    acc->n = (int64_t)acc->a[A_N];
    return 0;
}

static Sample current(const Instance *inst) {
    Sample x = {inst->time, V(e1), V(s), V(u), V(q), V(q_d), V(p),
                V(qdd), V(qd), V(fhat1), V(dfhat1_dx2), V(f_smc), V(pd),
                V(f_contact), V(u_applied), V(q_meas), V(qd_meas)};
    return x;
}

static double sgn(double x) { return (x > 0.0) - (x < 0.0); }

static void max_into(double *a, int i, double x) { a[i] = fmax(a[i], x); }

/* ---------------------------------------------------------------- windows after a jump */
/* A window after a jump J of q_d at T (a reference jump, or the virtual jump -E at the end of a
 * fault): overshoot and settling time as metrics.overshoot / settling_time. J = 0: closed. */
enum { W_T, W_J, W_OS, W_OUT, W_SET, W_SIZE };

static void window_open(double *w, double t, double jump) {
    w[W_T] = t;
    w[W_J] = jump;
    w[W_OS] = -INFINITY;
    w[W_OUT] = w[W_SET] = 0.0;
}

static void window_sample(double *w, double t, double err, double band) {
    if (w[W_J] == 0.0) return;
    w[W_OS] = fmax(w[W_OS], sgn(w[W_J]) * err);
    if (fabs(err) > band * fabs(w[W_J])) {
        w[W_OUT] = 1.0;
    } else if (w[W_OUT]) {
        w[W_OUT] = 0.0;
        w[W_SET] = t - w[W_T];
    }
}

static double window_overshoot(const double *w) {
    return w[W_J] == 0.0 ? 0.0 : 100.0 * fmax(0.0, w[W_OS]) / fabs(w[W_J]);
}

/* The settling time, -1 while the window's last sample is outside the band. */
static double window_settling(const double *w) { return w[W_OUT] ? -1.0 : w[W_SET]; }

/* ---------------------------------------------------------------- jumps of q_d */
/* The jump totals (largest overshoot, largest settling time, unsettled count) with the open
 * window's result folded in, and its log entry; `log` NULL when the jump has none. */
typedef struct {
    double os_max, ts_max, unsettled, os, ts;
    int64_t j;
} JumpTotals;

static JumpTotals jump_totals(const double *a) {
    JumpTotals r = {a[A_OS_MAX], a[A_TS_MAX], a[A_UNSETTLED], 0.0, 0.0, -1};
    if (a[A_WIN + W_J] == 0.0) return r;
    r.os = window_overshoot(a + A_WIN);
    r.ts = window_settling(a + A_WIN);
    r.os_max = fmax(r.os_max, r.os);
    if (r.ts < 0.0)
        r.unsettled += 1.0;
    else
        r.ts_max = fmax(r.ts_max, r.ts);
    r.j = (int64_t)a[A_JUMPS] - 1;
    return r;
}

static void close_jump(double *a) {
    const JumpTotals r = jump_totals(a);
    a[A_OS_MAX] = r.os_max;
    a[A_TS_MAX] = r.ts_max;
    a[A_UNSETTLED] = r.unsettled;
    if (r.j >= 0 && r.j < MAX_JUMPS) {
        a[A_JUMP_LOG + 4 * r.j + 2] = r.os;
        a[A_JUMP_LOG + 4 * r.j + 3] = r.ts;
    }
    a[A_WIN + W_J] = 0.0;
}

static void open_jump(double *a, double t, double jump) {
    const int64_t j = (int64_t)a[A_JUMPS];
    if (j < MAX_JUMPS) {
        a[A_JUMP_LOG + 4 * j] = t;
        a[A_JUMP_LOG + 4 * j + 1] = jump;
    }
    a[A_JUMPS] += 1.0;
    window_open(a + A_WIN, t, jump);
    /* a new stretch of the surface begins at the jump */
    a[A_ST_STARTED] = 0.0;
    a[A_ST_REACH] = INFINITY;
    a[A_PREV_IN] = 0.0;
}

/* A jump opens a window, closed by the next jump or after `window` seconds. */
static void fold_jumps(const Instance *inst, double *a, int64_t count, const Sample *x) {
    if (count > 0 && fabs(x->q_d - a[A_QD_LAST]) > V(jump_threshold)) {
        if (a[A_WIN + W_J] != 0.0) close_jump(a);
        open_jump(a, x->t, x->q_d - a[A_QD_LAST]);
    }
    if (a[A_WIN + W_J] == 0.0) return;
    if (x->t >= a[A_WIN + W_T] + V(window)) {
        close_jump(a);
        return;
    }
    window_sample(a + A_WIN, x->t, x->q - x->q_d, V(band));
}

/* ---------------------------------------------------------------- faults */
/* The fault acts on [fault_start, fault_end) and while f_contact != 0. From its first active
 * sample t_s to the first inactive sample t_f after its last active one: E = the error q - q_d
 * of largest magnitude on [t_s, t_f); the recovery is the window of a jump -E at t_f, to the
 * end of the run, with sup |u_applied| after t_f (metrics.fault_recovery). */
static void fold_fault(const Instance *inst, double *a, const Sample *x) {
    const int active = x->f_contact != 0.0 || (x->t >= V(fault_start) && x->t < V(fault_end));
    const double err = x->q - x->q_d;
    max_into(a, A_PEAK_CONTACT, fabs(x->f_contact));
    if (active && a[A_F_START] < 0.0) a[A_F_START] = x->t;
    if (a[A_F_START] < 0.0) return;
    if (!active && a[A_F_IN]) { /* the fault ended: a recovery window opens at this sample */
        a[A_F_END] = x->t;
        a[A_F_E] = a[A_F_E_ALL];
        a[A_F_FORCE] = 0.0;
        window_open(a + A_REC, x->t, -a[A_F_E]);
    }
    a[A_F_IN] = active;
    if (fabs(err) > fabs(a[A_F_E_ALL])) a[A_F_E_ALL] = err;
    if (a[A_F_END] >= 0.0 && !active) {
        window_sample(a + A_REC, x->t, err, V(band));
        max_into(a, A_F_FORCE, fabs(x->u_applied));
    }
}

/* Running mean and sum of squared deviations of x (Welford): the population std is sqrt(M2 / n). */
static void welford(double *a, int n_index, int mean, int m2, double x) {
    const double n = a[n_index], delta = x - a[mean];
    a[mean] += delta / n;
    a[m2] += delta * (x - a[mean]);
}

static void fold_noise(double *a, const Sample *x) {
    a[A_NQ_N] += 1.0;
    welford(a, A_NQ_N, A_NQ_MEAN, A_NQ_M2, x->q_meas - x->q);
    welford(a, A_NQ_N, A_NQD_MEAN, A_NQD_M2, x->qd_meas - x->qd);
}

/* ---------------------------------------------------------------- the operating box */
/* min/max of q, qd, u over every sample, and the first sample where one of them leaves the box
 * [box_q_low, box_q_high] x [box_qd_low, box_qd_high] x [box_u_low, box_u_high] (the closed box:
 * a sample on its face is inside), with the first signal outside in the order q, qd, u, and each
 * signal's own first sample outside its interval. */
enum { R_Q, R_QD, R_U, N_RANGE };

/* Inputs are finite (the layer refuses others); written so that a NaN would count as outside. */
static int outside(double x, double low, double high) { return !(x >= low && x <= high); }

static void fold_range(const Instance *inst, double *a, const Sample *x) {
    const double v[N_RANGE] = {x->q, x->qd, x->u};
    const int out[N_RANGE] = {outside(x->q, V(box_q_low), V(box_q_high)), outside(x->qd, V(box_qd_low), V(box_qd_high)),
                              outside(x->u, V(box_u_low), V(box_u_high))};
    for (int i = 0; i < N_RANGE; i++) {
        a[A_RANGE + 2 * i] = fmin(a[A_RANGE + 2 * i], v[i]);
        a[A_RANGE + 2 * i + 1] = fmax(a[A_RANGE + 2 * i + 1], v[i]);
    }
    for (int i = 0; i < N_RANGE; i++) {
        if (!out[i] || a[A_EXIT + i] >= 0.0) continue;
        a[A_EXIT + i] = x->t;
        if (a[A_BOX_T] < 0.0) {
            a[A_BOX_T] = x->t;
            a[A_BOX_SIG] = i + 1;
        }
    }
}

/* ---------------------------------------------------------------- the surface after reaching */
/* The stretch's reaching time: its first sample's sign of s, then the first change of it (the
 * first sample itself when s = 0 there), as metrics.reaching_time from the stretch's start. */
static void fold_reaching(const Instance *inst, double *a, const Sample *x) {
    if (x->t < V(reach_start) || isfinite(a[A_ST_REACH])) return;
    if (!a[A_ST_STARTED]) {
        a[A_ST_STARTED] = 1.0;
        a[A_ST_SIGN] = sgn(x->s);
        if (x->s == 0.0) a[A_ST_REACH] = x->t;
    } else if (sgn(x->s) != a[A_ST_SIGN]) {
        a[A_ST_REACH] = x->t;
    }
    if (isfinite(a[A_ST_REACH]) && !isfinite(a[A_T_REACH])) a[A_T_REACH] = x->t;
}

/* The sups of the sampled bound B after each stretch's reaching (the report's bound tables):
 * s, d = qdd - fhat1, g = |c2 + dfhat1_dx2|, g d, qdd, (f_smc - u)/m_p, pd - qd, and w_k =
 * s_(k+1) - (1 - lambda h) s_k + k h sgn(s_k) over consecutive samples both after reaching. */
static void fold_surface(const Instance *inst, double *a, const Sample *x) {
    const int in = x->t >= a[A_ST_REACH];
    const double d = x->qdd - x->fhat1, g = fabs(V(c2) + x->dfhat1_dx2), h = a[A_H];
    if (in) {
        max_into(a, A_SUP_S, fabs(x->s));
        if (a[A_S_EXIT] < 0.0 && fabs(x->s) > V(s_limit)) a[A_S_EXIT] = x->t;
        max_into(a, A_SUP_D, fabs(d));
        max_into(a, A_SUP_G, g);
        max_into(a, A_SUP_GD, fabs(g * d));
        max_into(a, A_SUP_QDD, fabs(x->qdd));
        max_into(a, A_SUP_ACC, fabs((x->f_smc - x->u) / V(m_p)));
        max_into(a, A_SUP_SLIP, fabs(x->pd - x->qd));
        if (a[A_PREV_IN])
            max_into(a, A_SUP_W, fabs(x->s - (1.0 - V(lambda) * h) * a[A_S_PREV] + V(k) * h * sgn(a[A_S_PREV])));
    }
    a[A_PREV_IN] = in;
    a[A_S_PREV] = x->s;
    if (x->t >= a[A_T_REACH]) max_into(a, A_KAPPA, fabs(x->s + d));
    if (x->t >= a[A_T_REACH] + V(settle)) max_into(a, A_SUP_E1_SETTLED, fabs(x->e1));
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
static double chatter_step(const Instance *inst, const Acc *acc, const Slots *sl, int sig, double xi) {
    const double *r = RING(sig);
    return (r[sl->mid] - r[sl->before]) - (xi - r[sl->far]) / (double)acc->n;
}

static void fold_chattering(const Instance *inst, Acc *acc, const Sample *x) {
    Slots sl;
    if (!chatter_ready(acc)) return;
    sl = slots(acc);
    acc->a[A_TV_U] += fabs(chatter_step(inst, acc, &sl, SIG_U, x->u));
    acc->a[A_TV_Q] += fabs(chatter_step(inst, acc, &sl, SIG_Q, x->q));
    acc->a[A_TV_P] += fabs(chatter_step(inst, acc, &sl, SIG_P, x->p));
}

/* Fold sample x into acc->a (not committed: the ring is untouched). */
static void fold(const Instance *inst, Acc *acc, const Sample *x) {
    double *a = acc->a;
    if (x->t >= V(t0)) {
        max_into(a, A_MAX_E1, fabs(x->e1));
        max_into(a, A_MAX_ERROR, fabs(x->q - x->q_d));
    }
    max_into(a, A_PEAK_U, fabs(x->u));
    max_into(a, A_MAX_DFDX2, x->dfhat1_dx2);
    fold_jumps(inst, a, acc->count, x);
    fold_reaching(inst, a, x);
    fold_surface(inst, a, x);
    fold_chattering(inst, acc, x);
    fold_fault(inst, a, x);
    fold_noise(a, x);
    fold_range(inst, a, x);
    if (a[A_DIVERGED_AT] < 0.0 && fabs(x->q) > V(q_limit)) a[A_DIVERGED_AT] = x->t;
    a[A_QD_LAST] = x->q_d;
}

int model_validate(Instance *inst) {
    (void)inst;
    return 0;
}

int model_initialize(Instance *inst) {
    double *a = inst->mem;
    memset(inst->mem, 0, MODEL_MEMORY * sizeof(double));
    a[A_T_REACH] = a[A_ST_REACH] = INFINITY;
    a[A_MAX_DFDX2] = -DBL_MAX;
    a[A_DIVERGED_AT] = a[A_F_START] = a[A_F_END] = a[A_BOX_T] = a[A_S_EXIT] = -1.0;
    for (int i = 0; i < N_RANGE; i++) {
        a[A_EXIT + i] = -1.0;
        a[A_RANGE + 2 * i] = INFINITY;
        a[A_RANGE + 2 * i + 1] = -INFINITY;
    }
    a[A_SAMPLE_T] = NAN; /* the pending accumulator holds no sample yet */
    memcpy(PENDING, COMMITTED, ACC_SIZE * sizeof(double));
    return 0;
}

/* The jump outputs, the open window's result included (as if it ended at the current sample). */
static void jump_outputs(Instance *inst, const double *a) {
    static const int vr[MAX_JUMPS][4] = {
        {VR_jump1_time, VR_jump1_size, VR_jump1_overshoot, VR_jump1_settling},
        {VR_jump2_time, VR_jump2_size, VR_jump2_overshoot, VR_jump2_settling},
        {VR_jump3_time, VR_jump3_size, VR_jump3_overshoot, VR_jump3_settling},
        {VR_jump4_time, VR_jump4_size, VR_jump4_overshoot, VR_jump4_settling}};
    const JumpTotals r = jump_totals(a);
    for (int j = 0; j < MAX_JUMPS; j++)
        for (int f = 0; f < 4; f++) inst->v[vr[j][f]] = a[A_JUMP_LOG + 4 * j + f];
    if (r.j >= 0 && r.j < MAX_JUMPS) {
        inst->v[vr[r.j][2]] = r.os;
        inst->v[vr[r.j][3]] = r.ts;
    }
    V(jumps) = a[A_JUMPS];
    V(overshoot) = r.os_max;
    V(settling_time) = r.ts_max;
    V(unsettled) = r.unsettled;
}

static void surface_outputs(Instance *inst, const double *a) {
    V(reaching_time) = isfinite(a[A_T_REACH]) ? a[A_T_REACH] : -1.0;
    V(sup_s) = a[A_SUP_S];
    V(sup_d) = a[A_SUP_D];
    V(sup_g) = a[A_SUP_G];
    V(sup_gd) = a[A_SUP_GD];
    V(sup_qdd) = a[A_SUP_QDD];
    V(sup_acc) = a[A_SUP_ACC];
    V(sup_slip) = a[A_SUP_SLIP];
    V(sup_w) = a[A_SUP_W];
    V(kappa) = a[A_KAPPA];
    V(sup_e1_settled) = a[A_SUP_E1_SETTLED];
    V(max_dfhat1_dx2) = a[A_MAX_DFDX2];
}

/* Before the first sample min/max are +inf/-inf internally; the outputs stay finite (0). */
static void range_outputs(Instance *inst, const double *a) {
    static const int vr[N_RANGE][3] = {{VR_min_q, VR_max_q, VR_box_exit_q}, {VR_min_qd, VR_max_qd, VR_box_exit_qd},
                                       {VR_min_u, VR_max_u, VR_box_exit_u}};
    for (int i = 0; i < N_RANGE; i++) {
        for (int j = 0; j < 2; j++) {
            const double x = a[A_RANGE + 2 * i + j];
            inst->v[vr[i][j]] = isinf(x) ? 0.0 : x;
        }
        inst->v[vr[i][2]] = a[A_EXIT + i];
    }
    V(s_exit_time) = a[A_S_EXIT];
    V(box_exit_time) = a[A_BOX_T];
    V(box_exit_signal) = a[A_BOX_SIG];
}

static void fault_outputs(Instance *inst, const double *a) {
    const double n = a[A_NQ_N];
    V(fault_start_time) = a[A_F_START];
    V(fault_end_time) = a[A_F_END];
    V(fault_error) = a[A_F_E];
    V(recovery_overshoot) = window_overshoot(a + A_REC);
    V(recovery_settling) = window_settling(a + A_REC);
    V(recovery_force) = a[A_F_FORCE];
    V(peak_contact) = a[A_PEAK_CONTACT];
    V(noise_q_std) = n > 0.0 ? sqrt(a[A_NQ_M2] / n) : 0.0;
    V(noise_qd_std) = n > 0.0 ? sqrt(a[A_NQD_M2] / n) : 0.0;
}

/* Fold the current sample into the pending accumulator (a copy of the committed one) and
 * write the outputs from it. */
int model_update_outputs(Instance *inst) {
    Acc acc;
    const Sample x = current(inst);
    const double *a;
    memcpy(PENDING, COMMITTED, ACC_SIZE * sizeof(double));
    if (load(inst, PENDING, &acc)) return 1;
    fold(inst, &acc, &x);
    a = acc.a;
    acc.a[A_SAMPLE_T] = x.t;
    V(max_e1) = a[A_MAX_E1];
    V(max_error) = a[A_MAX_ERROR];
    V(peak_u) = a[A_PEAK_U];
    surface_outputs(inst, a);
    if (chatter_ready(&acc)) {
        const double span = RING(SIG_T)[slots(&acc).mid] - a[A_T_MID];
        V(chattering_u) = a[A_TV_U] / span;
        V(chattering_q) = a[A_TV_Q] / span;
        V(chattering_p) = a[A_TV_P] / span;
    } else {
        V(chattering_u) = V(chattering_q) = V(chattering_p) = 0.0;
    }
    fault_outputs(inst, a);
    range_outputs(inst, a);
    jump_outputs(inst, a);
    V(diverged) = a[A_DIVERGED_AT] >= 0.0;
    V(diverged_at) = a[A_DIVERGED_AT];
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
    acc->a[A_N] = odd;
    acc->a[A_H] = h;
    return 0;
}

/* Commit the pending accumulator (the current sample folded in) and put the sample in the ring;
 * fold anew when the step's time is not the pending sample's (a host's time, within the
 * layer's tolerance, replaced the instance's after the outputs were computed). */
int model_do_step(Instance *inst, double h) {
    Acc acc;
    const Sample x = current(inst);
    if (PENDING[A_SAMPLE_T] != x.t) {
        memcpy(PENDING, COMMITTED, ACC_SIZE * sizeof(double));
        if (load(inst, PENDING, &acc)) return 1;
        fold(inst, &acc, &x);
    } else if (load(inst, PENDING, &acc)) {
        return 1;
    }
    if (acc.n == 0 && set_window(inst, &acc, h)) return 1;
    if (acc.count == (acc.n - 1) / 2) acc.a[A_T_MID] = x.t;
    {
        const int64_t slot = acc.count % (acc.n + 1);
        RING(SIG_T)[slot] = x.t;
        RING(SIG_U)[slot] = x.u;
        RING(SIG_Q)[slot] = x.q;
        RING(SIG_P)[slot] = x.p;
    }
    acc.a[A_COUNT] = (double)(acc.count + 1);
    acc.a[A_SAMPLE_T] = NAN; /* committed: the next outputs fold the next sample */
    memcpy(COMMITTED, PENDING, ACC_SIZE * sizeof(double));
    return 0;
}
