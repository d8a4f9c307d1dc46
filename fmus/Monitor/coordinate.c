/* Monitor: the metrics of one coordinate (component.toml's equations), folded sample by sample
 * into its Coord. Coordinates are independent: coordinate i reads its own inputs and its own
 * elements of the per-coordinate parameters (VA(name)[i]), and jumps, stretches, faults and
 * windows are its own. The shared parameters (t0, reach_start, window, band, settle, the fault
 * window) are scalars. */
#include <float.h>
#include <math.h>

#include "monitor.h"

static double sgn(double x) { return (x > 0.0) - (x < 0.0); }

static void max_into(double *a, double x) { *a = fmax(*a, x); }

void init_coordinate(Coord *c) {
    c->t_reach = c->st_reach = INFINITY;
    c->max_dfdx2 = -DBL_MAX;
    c->f_start = c->f_end = c->s_exit = -1.0;
    for (int k = 0; k < N_RANGE; k++) {
        c->exit[k] = -1.0;
        c->range[k][0] = INFINITY;
        c->range[k][1] = -INFINITY;
    }
}

/* ---------------------------------------------------------------- windows after a jump */
/* Overshoot and settling time as metrics.overshoot / settling_time. */
static void window_open(Window *w, double t, double jump) {
    w->t = t;
    w->jump = jump;
    w->os = -INFINITY;
    w->out = w->set = 0.0;
}

static void window_sample(Window *w, double t, double err, double band) {
    if (w->jump == 0.0) return;
    w->os = fmax(w->os, sgn(w->jump) * err);
    if (fabs(err) > band * fabs(w->jump)) {
        w->out = 1.0;
    } else if (w->out) {
        w->out = 0.0;
        w->set = t - w->t;
    }
}

double window_overshoot(const Window *w) { return w->jump == 0.0 ? 0.0 : 100.0 * fmax(0.0, w->os) / fabs(w->jump); }

double window_settling(const Window *w) { return w->out ? -1.0 : w->set; }

/* ---------------------------------------------------------------- jumps of q_d */
JumpTotals jump_totals(const Coord *c) {
    JumpTotals r = {c->os_max, c->ts_max, c->unsettled, 0.0, 0.0, -1};
    if (c->win.jump == 0.0) return r;
    r.os = window_overshoot(&c->win);
    r.ts = window_settling(&c->win);
    r.os_max = fmax(r.os_max, r.os);
    if (r.ts < 0.0)
        r.unsettled += 1.0;
    else
        r.ts_max = fmax(r.ts_max, r.ts);
    r.j = (int64_t)c->jumps - 1;
    return r;
}

static void close_jump(Coord *c) {
    const JumpTotals r = jump_totals(c);
    c->os_max = r.os_max;
    c->ts_max = r.ts_max;
    c->unsettled = r.unsettled;
    if (r.j >= 0 && r.j < MAX_JUMPS) {
        c->jump_log[r.j][2] = r.os;
        c->jump_log[r.j][3] = r.ts;
    }
    c->win.jump = 0.0;
}

static void open_jump(Coord *c, double t, double jump) {
    const int64_t j = (int64_t)c->jumps;
    if (j < MAX_JUMPS) {
        c->jump_log[j][0] = t;
        c->jump_log[j][1] = jump;
    }
    c->jumps += 1.0;
    window_open(&c->win, t, jump);
    /* a new stretch of the surface begins at the jump */
    c->st_started = 0.0;
    c->st_reach = INFINITY;
    c->prev_in = 0.0;
}

/* A jump (|q_d_k - q_d_k-1| > jump_threshold_i) opens a window, closed by the next jump or after
 * `window` seconds. */
static void fold_jumps(const Instance *inst, int i, Coord *c, int64_t count, double t, const CoordSample *x) {
    if (count > 0 && fabs(x->q_d - c->qd_last) > VA(jump_threshold)[i]) {
        if (c->win.jump != 0.0) close_jump(c);
        open_jump(c, t, x->q_d - c->qd_last);
    }
    if (c->win.jump == 0.0) return;
    if (t >= c->win.t + V(window)) {
        close_jump(c);
        return;
    }
    window_sample(&c->win, t, x->q - x->q_d, V(band));
}

/* ---------------------------------------------------------------- faults */
/* The fault acts on [fault_start, fault_end) and while f_contact_i != 0. From its first active
 * sample t_s to the first inactive sample t_f after its last active one: E = the error q - q_d
 * of largest magnitude on [t_s, t_f); the recovery is the window of a jump -E at t_f, to the
 * end of the run, with sup |u_applied| after t_f (metrics.fault_recovery). */
static void fold_fault(const Instance *inst, Coord *c, double t, const CoordSample *x) {
    const int active = x->f_contact != 0.0 || (t >= V(fault_start) && t < V(fault_end));
    const double err = x->q - x->q_d;
    max_into(&c->peak_contact, fabs(x->f_contact));
    if (active && c->f_start < 0.0) c->f_start = t;
    if (c->f_start < 0.0) return;
    if (!active && c->f_in) { /* the fault ended: a recovery window opens at this sample */
        c->f_end = t;
        c->f_e = c->f_e_all;
        c->f_force = 0.0;
        window_open(&c->rec, t, -c->f_e);
    }
    c->f_in = active;
    if (fabs(err) > fabs(c->f_e_all)) c->f_e_all = err;
    if (c->f_end >= 0.0 && !active) {
        window_sample(&c->rec, t, err, V(band));
        max_into(&c->f_force, fabs(x->u_applied));
    }
}

/* Running mean and sum of squared deviations of x (Welford): the population std is sqrt(M2 / n). */
static void welford(double n, double *mean, double *m2, double x) {
    const double delta = x - *mean;
    *mean += delta / n;
    *m2 += delta * (x - *mean);
}

static void fold_noise(Coord *c, const CoordSample *x) {
    c->nq_n += 1.0;
    welford(c->nq_n, &c->nq_mean, &c->nq_m2, x->q_meas - x->q);
    welford(c->nq_n, &c->nqd_mean, &c->nqd_m2, x->qd_meas - x->qd);
}

/* ---------------------------------------------------------------- the operating box */
/* min/max of q, qd, u over every sample and each signal's first sample outside its closed
 * interval [box_x_low_i, box_x_high_i] (a sample on a face is inside). */

/* Inputs are finite (the layer refuses others); written so that a NaN would count as outside. */
static int outside(double x, double low, double high) { return !(x >= low && x <= high); }

static int fold_range(const Instance *inst, int i, Coord *c, double t, const CoordSample *x) {
    const double v[N_RANGE] = {x->q, x->qd, x->u};
    const int out[N_RANGE] = {outside(x->q, VA(box_q_low)[i], VA(box_q_high)[i]),
                              outside(x->qd, VA(box_qd_low)[i], VA(box_qd_high)[i]),
                              outside(x->u, VA(box_u_low)[i], VA(box_u_high)[i])};
    int first = 0;
    for (int k = 0; k < N_RANGE; k++) {
        c->range[k][0] = fmin(c->range[k][0], v[k]);
        c->range[k][1] = fmax(c->range[k][1], v[k]);
    }
    for (int k = 0; k < N_RANGE; k++) {
        if (!out[k] || c->exit[k] >= 0.0) continue;
        c->exit[k] = t;
        if (!first) first = k + 1;
    }
    return first;
}

/* ---------------------------------------------------------------- the surface after reaching */
/* The stretch's reaching time: its first sample's sign of s, then the first change of it (the
 * first sample itself when s = 0 there), as metrics.reaching_time from the stretch's start. */
static void fold_reaching(const Instance *inst, Coord *c, double t, const CoordSample *x) {
    if (t < V(reach_start) || isfinite(c->st_reach)) return;
    if (!c->st_started) {
        c->st_started = 1.0;
        c->st_sign = sgn(x->s);
        if (x->s == 0.0) c->st_reach = t;
    } else if (sgn(x->s) != c->st_sign) {
        c->st_reach = t;
    }
    if (isfinite(c->st_reach) && !isfinite(c->t_reach)) c->t_reach = t;
}

/* The sups of the sampled bound after each stretch's reaching (the report's bound tables):
 * s, d = qdd - fhat1, g, g d (CoordSample), qdd, (f_smc - u)/m_p, pd - qd, and w_k =
 * s_(k+1) - (1 - lambda h) s_k + k h sgn(s_k) over consecutive samples both after reaching. */
static void fold_surface(const Instance *inst, int i, Coord *c, double h, double t, const CoordSample *x) {
    const int in = t >= c->st_reach;
    const double d = x->qdd - x->fhat1;
    if (in) {
        max_into(&c->sup_s, fabs(x->s));
        if (c->s_exit < 0.0 && fabs(x->s) > VA(s_limit)[i]) c->s_exit = t;
        max_into(&c->sup_d, fabs(d));
        max_into(&c->sup_g, x->g);
        max_into(&c->sup_gd, x->gd);
        max_into(&c->sup_qdd, fabs(x->qdd));
        max_into(&c->sup_acc, fabs((x->f_smc - x->u) / VA(m_p)[i]));
        max_into(&c->sup_slip, fabs(x->pd - x->qd));
        if (c->prev_in)
            max_into(&c->sup_w, fabs(x->s - (1.0 - VA(lambda)[i] * h) * c->s_prev + VA(k)[i] * h * sgn(c->s_prev)));
    }
    c->prev_in = in;
    c->s_prev = x->s;
    if (t >= c->t_reach) max_into(&c->kappa, fabs(x->s + d));
    if (t >= c->t_reach + V(settle)) max_into(&c->sup_e1_settled, fabs(x->e1));
}

int fold_coordinate(const Instance *inst, int i, Coord *c, int64_t count, double h, double t, const CoordSample *x) {
    int first;
    if (t >= V(t0)) {
        max_into(&c->max_e1, fabs(x->e1));
        max_into(&c->max_error, fabs(x->q - x->q_d));
    }
    max_into(&c->peak_u, fabs(x->u));
    max_into(&c->max_dfdx2, x->dfdx2);
    fold_jumps(inst, i, c, count, t, x);
    fold_reaching(inst, c, t, x);
    fold_surface(inst, i, c, h, t, x);
    fold_fault(inst, c, t, x);
    fold_noise(c, x);
    first = fold_range(inst, i, c, t, x);
    c->qd_last = x->q_d;
    return first;
}
