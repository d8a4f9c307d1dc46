/* Monitor: the running state of every coordinate and the folds over it (coordinate.c), shared
 * with model.c, which holds the model memory's layout, the chattering window and the outputs.
 *
 * The model memory block (inst->mem, MODEL_MEMORY doubles) is, in order: the committed
 * Accumulator, the pending one (the current sample folded into a copy of the committed one),
 * then the chattering window's rings of RING_MAX doubles each: t, then u, q, p of coordinate 1,
 * u, q, p of coordinate 2, ... Every field is a double, so that the block is saved with the FMU
 * state as it is; what a deserialized state holds is checked before use (model.c: load). */
#ifndef PSMC_MONITOR_H
#define PSMC_MONITOR_H

#include "model.h"

#define MAX_JUMPS 4  /* jumps with outputs of their own (jump1_* .. jump4_*), per coordinate */
#define RING_MAX 4104 /* doubles per ring: the chattering window holds n + 1 <= RING_MAX samples */
enum { R_Q, R_QD, R_U, N_RANGE };   /* the signals of the operating box, in this order */
enum { CH_U, CH_Q, CH_P, N_CHATTER }; /* the signals of the chattering indices */

/* A window after a jump `jump` of q_d at t (a reference jump, or the virtual jump -E at the end
 * of a fault): the largest sgn(jump)·error, whether the last sample was outside the band, the
 * settling time. jump = 0: closed. */
typedef struct {
    double t, jump, os, out, set;
} Window;

/* The running state of one coordinate. */
typedef struct {
    double qd_last; /* q_d of the last committed sample */
    double max_e1, max_error, peak_u, max_dfdx2;
    double t_reach; /* the first reaching time (inf until then) */
    /* The current stretch (from reach_start, then from each jump): its own reaching time. */
    double st_started, st_sign, st_reach, prev_in, s_prev;
    double sup_s, sup_d, sup_g, sup_gd, sup_qdd, sup_acc, sup_slip, sup_w, kappa, sup_e1_settled;
    double jumps, os_max, ts_max, unsettled;
    Window win;                      /* the open jump window */
    double jump_log[MAX_JUMPS][4];   /* time, size, overshoot, settling (-1: unsettled) */
    /* Faults: the first and last active sample, the error E, the recovery window after it. */
    double f_start, f_end, f_in, f_e_all, f_e, f_force, peak_contact;
    Window rec;
    double nq_n, nq_mean, nq_m2, nqd_mean, nqd_m2; /* Welford sums of the sensor noise */
    double tv[N_CHATTER];            /* total variation of the residuals so far */
    double range[N_RANGE][2];        /* min and max of q, qd, u (+inf, -inf before the first sample) */
    double exit[N_RANGE];            /* each signal's first sample outside its interval (-1 while none) */
    double s_exit;                   /* the first sample after reaching with |s| > s_limit (-1 while none) */
} Coord;
#define COORD_DOUBLES 76

/* The running state of the loop: what every coordinate shares, then each coordinate's. */
typedef struct {
    double count;       /* committed samples */
    double h;           /* the first step (0 until then) */
    double n;           /* chattering window in samples (odd; 0 until the first step) */
    double t_mid;       /* t of sample m = (n - 1) / 2 */
    double diverged_at; /* the first sample with some |q_i| > q_limit_i (-1 while none) */
    double sample_t;    /* in the pending accumulator: the time of the sample folded in (NaN: none) */
    double box_t;       /* the first sample outside the box (-1 while none) */
    double box_sig;     /* which signal left it first: 3 (i - 1) + 1, 2, 3 for q_i, qd_i, u_i; 0 none */
    Coord c[N_DOF];
} Accumulator;
#define HEAD_DOUBLES 8

/* One coordinate's inputs at a sample, with its row of the disturbance coupling. */
typedef struct {
    double e1, s, u, q, q_d, p, qdd, qd, fhat1, f_smc, pd, f_contact, u_applied, q_meas, qd_meas;
    double dfdx2; /* the diagonal element J2_ii of dfhat1_dx2 */
    double g, gd; /* sum_j |c2_i delta_ij + J2_ij| and sum_j |c2_i delta_ij + J2_ij| |d_j|, d = qdd - fhat1 */
} CoordSample;

/* Fold coordinate i's sample x at time t into c (all but the chattering window, which needs the
 * rings); count: the committed samples, h: the first step. Returns the first of q, qd, u
 * (1, 2, 3) that left its interval for the first time at this sample, 0 if none. */
int fold_coordinate(const Instance *inst, int i, Coord *c, int64_t count, double h, double t, const CoordSample *x);
void init_coordinate(Coord *c);

/* The jump totals (largest overshoot, largest settling time, unsettled count) with the open
 * window's result folded in (os, ts) and its log entry j (-1 when the jump has none). */
typedef struct {
    double os_max, ts_max, unsettled, os, ts;
    int64_t j;
} JumpTotals;
JumpTotals jump_totals(const Coord *c);
double window_overshoot(const Window *w);
double window_settling(const Window *w); /* -1 while the window's last sample is outside the band */

#endif
