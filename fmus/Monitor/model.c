/* Monitor: running metrics of a tracking loop (component.toml's equations), the same
 * definitions as psmc_cosim/metrics.py, on every step and without a recording.
 *
 * A sample is the inputs at a communication point. Outputs cover the committed samples and
 * the current one (fold without committing); doStep commits the current sample. All running
 * state lives in inst->mem: the accumulator A_* below, then the chattering window's ring
 * buffer of the last n + 1 samples of t, u, q and p. */
#include <math.h>
#include <string.h>

#include "model.h"

enum {
    A_COUNT,        /* committed samples */
    A_QD_LAST,      /* q_d of the last committed sample */
    A_MAX_E1,
    A_REACH_STARTED, A_REACH_SIGN, A_T_REACH, A_SUP_S,
    A_JUMPS, A_T_JUMP, A_JUMP, A_WIN_OS, A_WIN_OUTSIDE, A_WIN_SETTLE, A_OS_MAX, A_TS_MAX, A_UNSETTLED,
    A_N,            /* chattering window in samples (odd; 0 until the first step) */
    A_T_MID,        /* t of sample m = (n - 1) / 2 */
    A_TV_U, A_TV_Q, A_TV_P,
    A_DIVERGED_AT,
    ACC_SIZE = 32
};
enum { SIG_T, SIG_U, SIG_Q, SIG_P, N_SIGNALS };
#define RING_MAX 4104 /* (MODEL_MEMORY - ACC_SIZE) / N_SIGNALS: n + 1 <= RING_MAX */
#define RING(sig) (inst->mem + ACC_SIZE + (sig) * RING_MAX)

_Static_assert(ACC_SIZE + N_SIGNALS * RING_MAX == MODEL_MEMORY,
               "Monitor: memory in component.toml must be ACC_SIZE + N_SIGNALS * RING_MAX");

typedef struct {
    double t, e1, s, u, q, q_d, p;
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
    Sample x = {inst->time, V(e1), V(s), V(u), V(q), V(q_d), V(p)};
    return x;
}

static double sgn(double x) { return (x > 0.0) - (x < 0.0); }

static void fold_reaching(const Instance *inst, double *a, const Sample *x) {
    if (x->t < V(reach_start) || isfinite(a[A_T_REACH])) return;
    if (!a[A_REACH_STARTED]) {
        a[A_REACH_STARTED] = 1.0;
        a[A_REACH_SIGN] = sgn(x->s);
        if (x->s == 0.0) a[A_T_REACH] = x->t;
    } else if (sgn(x->s) != a[A_REACH_SIGN]) {
        a[A_T_REACH] = x->t;
    }
}

/* Overshoot and settling of the open window, as metrics.overshoot / settling_time. */
static double window_overshoot(const double *a) { return 100.0 * fmax(0.0, a[A_WIN_OS]) / fabs(a[A_JUMP]); }

static void close_window(double *a) {
    a[A_OS_MAX] = fmax(a[A_OS_MAX], window_overshoot(a));
    if (a[A_WIN_OUTSIDE])
        a[A_UNSETTLED] += 1.0;
    else
        a[A_TS_MAX] = fmax(a[A_TS_MAX], a[A_WIN_SETTLE]);
    a[A_JUMP] = 0.0;
}

static void fold_jumps(const Instance *inst, double *a, long count, const Sample *x) {
    const double err = x->q - x->q_d;
    if (count > 0 && fabs(x->q_d - a[A_QD_LAST]) > V(jump_threshold)) {
        if (a[A_JUMP] != 0.0) close_window(a);
        a[A_JUMPS] += 1.0;
        a[A_T_JUMP] = x->t;
        a[A_JUMP] = x->q_d - a[A_QD_LAST];
        a[A_WIN_OS] = -INFINITY;
        a[A_WIN_OUTSIDE] = 0.0;
        a[A_WIN_SETTLE] = 0.0;
    }
    if (a[A_JUMP] == 0.0) return;
    if (x->t >= a[A_T_JUMP] + V(window)) {
        close_window(a);
        return;
    }
    a[A_WIN_OS] = fmax(a[A_WIN_OS], sgn(a[A_JUMP]) * err);
    if (fabs(err) > V(band) * fabs(a[A_JUMP])) {
        a[A_WIN_OUTSIDE] = 1.0;
    } else if (a[A_WIN_OUTSIDE]) {
        a[A_WIN_OUTSIDE] = 0.0;
        a[A_WIN_SETTLE] = x->t - a[A_T_JUMP];
    }
}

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

/* Fold sample x into acc->a (not committed: the ring is untouched). */
static void fold(const Instance *inst, Acc *acc, const Sample *x) {
    double *a = acc->a;
    if (x->t >= V(t0)) a[A_MAX_E1] = fmax(a[A_MAX_E1], fabs(x->e1));
    fold_reaching(inst, a, x);
    if (x->t >= a[A_T_REACH]) a[A_SUP_S] = fmax(a[A_SUP_S], fabs(x->s));
    fold_jumps(inst, a, acc->count, x);
    if (chatter_ready(acc)) {
        a[A_TV_U] += fabs(chatter_step(inst, acc, SIG_U, x->u));
        a[A_TV_Q] += fabs(chatter_step(inst, acc, SIG_Q, x->q));
        a[A_TV_P] += fabs(chatter_step(inst, acc, SIG_P, x->p));
    }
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
    a[A_T_REACH] = INFINITY;
    a[A_DIVERGED_AT] = -1.0;
    return 0;
}

int model_update_outputs(Instance *inst) {
    Acc acc;
    const Sample x = current(inst);
    const double *a = acc.a;
    if (load(inst, &acc)) return 1;
    fold(inst, &acc, &x);
    V(max_e1) = a[A_MAX_E1];
    V(reaching_time) = isfinite(a[A_T_REACH]) ? a[A_T_REACH] : -1.0;
    V(sup_s) = a[A_SUP_S];
    V(jumps) = a[A_JUMPS];
    if (a[A_JUMP] != 0.0) close_window(acc.a); /* the open window as if it ended here */
    V(overshoot) = a[A_OS_MAX];
    V(settling_time) = a[A_TS_MAX];
    V(unsettled) = a[A_UNSETTLED];
    if (chatter_ready(&acc)) {
        const double span = past(inst, &acc, SIG_T, acc.count - (acc.n - 1) / 2) - a[A_T_MID];
        V(chattering_u) = a[A_TV_U] / span;
        V(chattering_q) = a[A_TV_Q] / span;
        V(chattering_p) = a[A_TV_P] / span;
    } else {
        V(chattering_u) = V(chattering_q) = V(chattering_p) = 0.0;
    }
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
