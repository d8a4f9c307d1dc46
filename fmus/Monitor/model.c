/* Monitor: running metrics of a tracking loop (component.toml's equations), the same
 * definitions as psmc_cosim/metrics.py and the report's bound quantities, on every step and
 * without a recording.
 *
 * A sample is the inputs at a communication point. Outputs cover the committed samples and
 * the current one (fold without committing); doStep commits the current sample. All running
 * state lives in inst->mem: the accumulator A_* below, then the chattering window's ring
 * buffer of the last n + 1 samples of t, u, q and p. */
#include <float.h>
#include <math.h>
#include <string.h>

#include "model.h"

#define MAX_JUMPS 4 /* jumps with outputs of their own (jump1_* .. jump4_*) */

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
    A_JUMPS, A_T_JUMP, A_JUMP, A_WIN_OS, A_WIN_OUTSIDE, A_WIN_SETTLE, A_OS_MAX, A_TS_MAX, A_UNSETTLED,
    A_JUMP_LOG,     /* MAX_JUMPS x (time, size, overshoot, settling or -1) */
    A_N = A_JUMP_LOG + 4 * MAX_JUMPS, /* chattering window in samples (odd; 0 until the first step) */
    A_T_MID,        /* t of sample m = (n - 1) / 2 */
    A_TV_U, A_TV_Q, A_TV_P,
    A_DIVERGED_AT,
    ACC_USED
};
#define ACC_SIZE 96
enum { SIG_T, SIG_U, SIG_Q, SIG_P, N_SIGNALS };
#define RING_MAX 4104 /* (MODEL_MEMORY - ACC_SIZE) / N_SIGNALS: n + 1 <= RING_MAX */
#define RING(sig) (inst->mem + ACC_SIZE + (sig) * RING_MAX)

_Static_assert(ACC_USED <= ACC_SIZE, "Monitor: ACC_SIZE too small");
_Static_assert(ACC_SIZE + N_SIGNALS * RING_MAX == MODEL_MEMORY,
               "Monitor: memory in component.toml must be ACC_SIZE + N_SIGNALS * RING_MAX");

typedef struct {
    double t, e1, s, u, q, q_d, p;
    double qdd, qd, fhat1, dfhat1_dx2, f_smc, pd;
} Sample;

/* The running state, loaded from mem and checked: a deserialized FMU state may hold any
 * bytes, and counts become indices. */
typedef struct {
    double a[ACC_SIZE];
    long count, n;
} Acc;

static int is_count(double x, double max) { return isfinite(x) && x >= 0.0 && x <= max && x == floor(x); }

static int load(const Instance *inst, Acc *acc) {
    memcpy(acc->a, inst->mem, sizeof acc->a);
    if (!is_count(acc->a[A_COUNT], 9e15) || !is_count(acc->a[A_N], RING_MAX - 1) ||
        (acc->a[A_N] > 0 && fmod(acc->a[A_N], 2.0) != 1.0) || !is_count(acc->a[A_JUMPS], 9e15)) {
        inst_log((Instance *)inst, STATUS_ERROR, "Monitor: corrupted running state (counts out of range).");
        return 1;
    }
    acc->count = (long)acc->a[A_COUNT];
    acc->n = (long)acc->a[A_N];
    return 0;
}

static Sample current(const Instance *inst) {
    Sample x = {inst->time, V(e1), V(s), V(u), V(q), V(q_d), V(p),
                V(qdd), V(qd), V(fhat1), V(dfhat1_dx2), V(f_smc), V(pd)};
    return x;
}

static double sgn(double x) { return (x > 0.0) - (x < 0.0); }

static void max_into(double *a, int i, double x) { a[i] = fmax(a[i], x); }

/* ---------------------------------------------------------------- jumps of q_d */
static double window_overshoot(const double *a) { return 100.0 * fmax(0.0, a[A_WIN_OS]) / fabs(a[A_JUMP]); }

static void close_window(double *a) {
    const long j = (long)a[A_JUMPS] - 1;
    const double os = window_overshoot(a), ts = a[A_WIN_OUTSIDE] ? -1.0 : a[A_WIN_SETTLE];
    max_into(a, A_OS_MAX, os);
    if (ts < 0.0)
        a[A_UNSETTLED] += 1.0;
    else
        max_into(a, A_TS_MAX, ts);
    if (j >= 0 && j < MAX_JUMPS) {
        a[A_JUMP_LOG + 4 * j + 2] = os;
        a[A_JUMP_LOG + 4 * j + 3] = ts;
    }
    a[A_JUMP] = 0.0;
}

static void open_window(double *a, double t, double jump) {
    const long j = (long)a[A_JUMPS];
    if (j < MAX_JUMPS) {
        a[A_JUMP_LOG + 4 * j] = t;
        a[A_JUMP_LOG + 4 * j + 1] = jump;
    }
    a[A_JUMPS] += 1.0;
    a[A_T_JUMP] = t;
    a[A_JUMP] = jump;
    a[A_WIN_OS] = -INFINITY;
    a[A_WIN_OUTSIDE] = 0.0;
    a[A_WIN_SETTLE] = 0.0;
    /* a new stretch of the surface begins at the jump */
    a[A_ST_STARTED] = 0.0;
    a[A_ST_REACH] = INFINITY;
    a[A_PREV_IN] = 0.0;
}

/* Overshoot and settling of the open window, as metrics.overshoot / settling_time. */
static void fold_jumps(const Instance *inst, double *a, long count, const Sample *x) {
    const double err = x->q - x->q_d;
    if (count > 0 && fabs(x->q_d - a[A_QD_LAST]) > V(jump_threshold)) {
        if (a[A_JUMP] != 0.0) close_window(a);
        open_window(a, x->t, x->q_d - a[A_QD_LAST]);
    }
    if (a[A_JUMP] == 0.0) return;
    if (x->t >= a[A_T_JUMP] + V(window)) {
        close_window(a);
        return;
    }
    max_into(a, A_WIN_OS, sgn(a[A_JUMP]) * err);
    if (fabs(err) > V(band) * fabs(a[A_JUMP])) {
        a[A_WIN_OUTSIDE] = 1.0;
    } else if (a[A_WIN_OUTSIDE]) {
        a[A_WIN_OUTSIDE] = 0.0;
        a[A_WIN_SETTLE] = x->t - a[A_T_JUMP];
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
/* x[i] of signal sig from the ring (i a committed sample within the last n + 1). */
static double past(const Instance *inst, const Acc *acc, int sig, long i) { return RING(sig)[i % (acc->n + 1)]; }

/* r_(k+1) - r_k for the newest k, with x_i the current sample (i = count): k = i - m - 1. */
static double chatter_step(const Instance *inst, const Acc *acc, int sig, double xi) {
    const long i = acc->count, m = (acc->n - 1) / 2;
    return (past(inst, acc, sig, i - m) - past(inst, acc, sig, i - m - 1)) -
           (xi - past(inst, acc, sig, i - 2 * m - 1)) / (double)acc->n;
}

/* With n = 1 the average is the signal itself and r = 0: the index stays 0. */
static int chatter_ready(const Acc *acc) { return acc->n >= 3 && acc->count >= acc->n; }

static void fold_chattering(const Instance *inst, Acc *acc, const Sample *x) {
    if (!chatter_ready(acc)) return;
    acc->a[A_TV_U] += fabs(chatter_step(inst, acc, SIG_U, x->u));
    acc->a[A_TV_Q] += fabs(chatter_step(inst, acc, SIG_Q, x->q));
    acc->a[A_TV_P] += fabs(chatter_step(inst, acc, SIG_P, x->p));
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
    if (a[A_DIVERGED_AT] < 0.0 && fabs(x->q) > V(q_limit)) a[A_DIVERGED_AT] = x->t;
    a[A_QD_LAST] = x->q_d;
}

int model_validate(Instance *inst) {
    (void)inst;
    return 0;
}

int model_initialize(Instance *inst) {
    double *a = inst->mem;
    memset(inst->mem, 0, sizeof inst->mem);
    a[A_T_REACH] = a[A_ST_REACH] = INFINITY;
    a[A_MAX_DFDX2] = -DBL_MAX;
    a[A_DIVERGED_AT] = -1.0;
    return 0;
}

static void jump_outputs(Instance *inst, const double *a) {
    static const int vr[MAX_JUMPS][4] = {
        {VR_jump1_time, VR_jump1_size, VR_jump1_overshoot, VR_jump1_settling},
        {VR_jump2_time, VR_jump2_size, VR_jump2_overshoot, VR_jump2_settling},
        {VR_jump3_time, VR_jump3_size, VR_jump3_overshoot, VR_jump3_settling},
        {VR_jump4_time, VR_jump4_size, VR_jump4_overshoot, VR_jump4_settling}};
    for (int j = 0; j < MAX_JUMPS; j++)
        for (int f = 0; f < 4; f++) inst->v[vr[j][f]] = a[A_JUMP_LOG + 4 * j + f];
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

int model_update_outputs(Instance *inst) {
    Acc acc;
    const Sample x = current(inst);
    double *a = acc.a;
    if (load(inst, &acc)) return 1;
    fold(inst, &acc, &x);
    V(max_e1) = a[A_MAX_E1];
    V(max_error) = a[A_MAX_ERROR];
    V(peak_u) = a[A_PEAK_U];
    surface_outputs(inst, a);
    if (chatter_ready(&acc)) {
        const double span = past(inst, &acc, SIG_T, acc.count - (acc.n - 1) / 2) - a[A_T_MID];
        V(chattering_u) = a[A_TV_U] / span;
        V(chattering_q) = a[A_TV_Q] / span;
        V(chattering_p) = a[A_TV_P] / span;
    } else {
        V(chattering_u) = V(chattering_q) = V(chattering_p) = 0.0;
    }
    if (a[A_JUMP] != 0.0) close_window(a); /* the open window as if it ended here */
    V(jumps) = a[A_JUMPS];
    V(overshoot) = a[A_OS_MAX];
    V(settling_time) = a[A_TS_MAX];
    V(unsettled) = a[A_UNSETTLED];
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
    acc->n = (long)odd;
    acc->a[A_N] = odd;
    acc->a[A_H] = h;
    return 0;
}

int model_do_step(Instance *inst, double h) {
    Acc acc;
    const Sample x = current(inst);
    if (load(inst, &acc) || (acc.n == 0 && set_window(inst, &acc, h))) return 1;
    fold(inst, &acc, &x);
    if (acc.count == (acc.n - 1) / 2) acc.a[A_T_MID] = x.t;
    {
        const long slot = acc.count % (acc.n + 1);
        RING(SIG_T)[slot] = x.t;
        RING(SIG_U)[slot] = x.u;
        RING(SIG_Q)[slot] = x.q;
        RING(SIG_P)[slot] = x.p;
    }
    acc.a[A_COUNT] = (double)(acc.count + 1);
    memcpy(inst->mem, acc.a, sizeof acc.a);
    return 0;
}
