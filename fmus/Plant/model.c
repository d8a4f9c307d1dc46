/* The plant of the paper's class (1) with n = N_DOF coordinates, A·qdd = f + B·u + d, behind
 * plant_dynamics.h (built in: the underwater vehicle of eq. 17, underwater_plant.c, n = 1; or a
 * plant spec's generated C). doStep integrates it with n_sub classical RK4 steps on the state
 * (q, qd) in R^2n, u held over the step; at every RK4 stage
 *   qdd = A⁻¹ (f + B (u_applied + f_contact) + d)   (LU with partial pivoting; no solve when A_identity).
 *
 * Faults, each off by its defaults (see component.toml), per coordinate i:
 *   actuator loss  u_applied = 0 (every coordinate) on [loss_start, loss_end), decided per RK4 sub-step;
 *   contact        a one-sided spring-damper wall at q_wall_i, inside the ODE (RK4 stages):
 *                  a force added to the input u_applied_i;
 *   sensor noise   q_meas_i, qd_meas_i = q_i, qd_i + counter-based Gaussian noise: a pure function
 *                  of (noise_seed, N_DOF·noise_index + i), so it needs no hidden state and the FMU
 *                  state (which saves noise_index) replays it exactly.
 *
 * Model Exchange (the same physics; the importer's solver integrates it): the continuous states
 * x = (q_1..q_n, qd_1..qd_n), dx/dt = (qd, qdd) with qdd as above; the actuator loss is a
 * discrete mode (mem[0]: 1 inside the window) decided in Event Mode, with time events at the
 * window's edges, so that a master stepping RK4 sub-steps through Event Mode at each sub-step
 * start decides it where doStep does; the noise sample advances at each event but the first. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>

#include "linalg.h"
#include "model.h"
#include "plant_dynamics.h"

/* Where an acceleration could not be computed: the time and the state of that RK4 stage. */
typedef struct {
    double t, q[N_DOF], qd[N_DOF];
} Failure;

typedef struct {
    const Instance *inst; /* the plant's own parameters, read by plant_dynamics */
    const double *q_wall, *k_wall, *c_wall;
    double loss_start, loss_end;
    Failure *failure;     /* filled by acceleration when it fails */
} Params;

static Params params(const Instance *inst, Failure *failure) {
    const Params p = {inst, VA(q_wall), VA(wall_stiffness), VA(wall_damping), V(loss_start), V(loss_end), failure};
    return p;
}

/* Force of wall i on the plant, positive in +q_i: pushes back (<= 0), never pulls. */
static void contact(const Params *p, const double *q, const double *qd, double *fc) {
    for (int i = 0; i < N_DOF; i++) {
        const double k = p->k_wall[i], c = p->c_wall[i];
        fc[i] = (!(q[i] > p->q_wall[i]) || (k == 0.0 && c == 0.0)) ? 0.0 : fmin(0.0, k * (p->q_wall[i] - q[i]) - c * qd[i]);
    }
}

/* Is t inside the loss window? Edges within 1e-9 max(1, |t|) s count as reached, so that
 * rounding of t_k = k h does not matter. */
static int in_loss(const Params *p, double t) {
    const double tol = 1e-9 * fmax(1.0, fabs(t));
    return t >= p->loss_start - tol && t < p->loss_end - tol;
}

/* A loss window edge e as an event time: the earliest t that in_loss counts as reached. */
static double edge(double e) { return e - 1e-9 * fmax(1.0, fabs(e)); }

/* Force the actuator delivers at time t: none inside the loss window, else u within the plant's
 * physical limits (plant_actuator). */
static void applied(const Params *p, double t, const double *u, double *ua) {
    if (in_loss(p, t)) {
        for (int i = 0; i < N_DOF; i++) ua[i] = 0.0;
    } else {
        plant_actuator(u, ua);
    }
}

/* qdd = A⁻¹ (f + B (u + f_contact) + d): each row summed from f_i in column order, then d_i
 * (for n = 1: f + b (u + f_contact) + d). Non-zero when A is singular or non-finite, or the
 * solution is not finite; then (t, q, qd) go to p->failure for the message (no_acceleration). */
static int acceleration(const Params *p, double t, const double *q, const double *qd, const double *u, double *qdd) {
    PlantDynamics dyn;
    double force[N_DOF];
    plant_dynamics(p->inst, t, q, qd, &dyn);
    contact(p, q, qd, force);
    for (int j = 0; j < N_DOF; j++) force[j] = u[j] + force[j];
    for (int i = 0; i < N_DOF; i++) {
        qdd[i] = dyn.f[i];
        for (int j = 0; j < N_DOF; j++) qdd[i] += dyn.B[i * N_DOF + j] * force[j];
        qdd[i] += dyn.d[i];
    }
    if (dyn.A_identity || linalg_solve(N_DOF, dyn.A, qdd) == 0) return 0;
    if (p->failure) {
        p->failure->t = t;
        for (int i = 0; i < N_DOF; i++) {
            p->failure->q[i] = q[i];
            p->failure->qd[i] = qd[i];
        }
    }
    return 1;
}

static int all_finite(int n, const double *x) {
    for (int i = 0; i < n; i++)
        if (!isfinite(x[i])) return 0;
    return 1;
}

/* "[x1, x2, ...]" into out (size bytes), cut short with "..." when it does not fit. */
static void format_vector(char *out, size_t size, const double *x) {
    size_t used = 0;
    for (int i = 0; i < N_DOF && used + 1 < size; i++) {
        const int w = snprintf(out + used, size - used, "%s%.6g", i ? ", " : "[", x[i]);
        if (w < 0 || (size_t)w >= size - used) {
            snprintf(out + (size > 5 ? size - 5 : 0), size > 5 ? 5 : size, "...]");
            return;
        }
        used += (size_t)w;
    }
    snprintf(out + used, size - used, "]");
}

/* Logs why the acceleration failed at f (from acceleration): which model and instance, the time and the
 * state, and what went wrong (the state not finite, A not finite, A singular, or a solution that
 * overflows); returns 1. Recomputes the dynamics there: only on this error path. */
static int no_acceleration(Instance *inst, const Failure *f) {
    PlantDynamics dyn;
    char q[160], qd[160];
    int piv[N_DOF];
    const char *what;
    format_vector(q, sizeof q, f->q);
    format_vector(qd, sizeof qd, f->qd);
    plant_dynamics(inst, f->t, f->q, f->qd, &dyn);
    if (!all_finite(N_DOF, f->q) || !all_finite(N_DOF, f->qd))
        what = "the state is not finite (the plant diverged)";
    else if (!all_finite(N_DOF * N_DOF, dyn.A))
        what = "the mass matrix A is not finite";
    else if (!all_finite(N_DOF, dyn.f))
        what = "f of A qdd = f + B u + d is not finite (the state is too large)";
    else if (!all_finite(N_DOF * N_DOF, dyn.B) || !all_finite(N_DOF, dyn.d))
        what = "B or d of A qdd = f + B u + d is not finite";
    else if (lu_factor(N_DOF, dyn.A, piv))
        what = "the mass matrix A is singular";
    else
        what = "the acceleration qdd = A^-1 (f + B u + d) is not finite (the state or u is too large)";
    inst_log(inst, STATUS_ERROR, "%s '%s': %s at t = %g, q = %s, qd = %s.", MODEL_NAME, inst->name, what, f->t, q, qd);
    return 1;
}

/* ---- sensor noise: splitmix64 of (seed, sample index), Box-Muller */
static uint64_t splitmix64(uint64_t x) {
    uint64_t z = x + UINT64_C(0x9E3779B97F4A7C15);
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

/* Two independent standard normals for sample n of the stream of `seed`. */
static void normal_pair(uint64_t seed, uint64_t n, double *z0, double *z1) {
    const double two_pi = 6.283185307179586, ulp = 1.0 / 9007199254740992.0; /* 2^-53 */
    const uint64_t base = splitmix64(seed);
    const uint64_t r0 = splitmix64(base + (2 * n) * UINT64_C(0x9E3779B97F4A7C15));
    const uint64_t r1 = splitmix64(base + (2 * n + 1) * UINT64_C(0x9E3779B97F4A7C15));
    const double u1 = ((double)(r0 >> 11) + 0.5) * ulp, u2 = (double)(r1 >> 11) * ulp;
    const double radius = sqrt(-2.0 * log(u1));
    *z0 = radius * cos(two_pi * u2);
    *z1 = radius * sin(two_pi * u2);
}

/* noise_index counts doSteps: an integer in [0, 2^53]. Anything else came from a corrupted
 * FMU state (the layer cannot range-check a local) and must not reach the uint64_t cast.
 * Coordinate i of step n uses the pair of sample N_DOF·n + i (for n = 1: sample n). */
static int measure(Instance *inst) {
    const double n = V(noise_index);
    const double *q = VA(q), *qd = VA(qd), *q_std = VA(noise_q_std), *qd_std = VA(noise_qd_std);
    if (!(n >= 0.0 && n <= 9007199254740992.0 && n == floor(n))) {
        inst_log(inst, STATUS_ERROR, "%s '%s': noise_index = %g is not a step count (corrupted FMU state?).", MODEL_NAME, inst->name, n);
        return 1;
    }
    for (int i = 0; i < N_DOF; i++) {
        double z0 = 0.0, z1 = 0.0;
        if (q_std[i] > 0.0 || qd_std[i] > 0.0)
            normal_pair((uint64_t)V(noise_seed), (uint64_t)n * N_DOF + (uint64_t)i, &z0, &z1);
        VA(q_meas)[i] = q_std[i] > 0.0 ? q[i] + q_std[i] * z0 : q[i];
        VA(qd_meas)[i] = qd_std[i] > 0.0 ? qd[i] + qd_std[i] * z1 : qd[i];
    }
    return 0;
}

static void indicators(Instance *inst, const Params *p);

int model_validate(Instance *inst) { return plant_validate(inst); }

int model_initialize(Instance *inst) {
    const Params p = params(inst, NULL);
    for (int i = 0; i < N_DOF; i++) {
        VA(q)[i] = VA(q0)[i];
        VA(qd)[i] = VA(qd0)[i];
    }
    V(noise_index) = 0.0;
    inst->mem[0] = in_loss(&p, inst->time); /* Model Exchange's loss mode (unused by doStep) */
    return 0;
}

/* The actuator force of Model Exchange: the loss mode mem[0] held since the last event. */
static void applied_mode(const Instance *inst, const double *u, double *ua) {
    if (inst->mem[0] != 0.0) {
        for (int i = 0; i < N_DOF; i++) ua[i] = 0.0;
    } else {
        plant_actuator(u, ua);
    }
}

int model_update_outputs(Instance *inst) {
    Failure failure = {0};
    const Params p = params(inst, &failure);
    const double t = inst->time;
    plant_outputs(inst, t, VA(q), VA(qd));
    if (inst->model_exchange)
        applied_mode(inst, VA(u), VA(u_applied));
    else
        applied(&p, t, VA(u), VA(u_applied));
    contact(&p, VA(q), VA(qd), VA(f_contact));
    if (acceleration(&p, t, VA(q), VA(qd), VA(u_applied), VA(qdd))) return no_acceleration(inst, &failure);
    indicators(inst, &p);
    return measure(inst);
}

/* x + c·y, elementwise. */
static void axpy(const double *x, double c, const double *y, double *out) {
    for (int i = 0; i < N_DOF; i++) out[i] = x[i] + c * y[i];
}

/* One classical RK4 step of dt from (q, v) at t, actuator force u held. */
static int rk4(const Params *p, double t, double dt, const double *u, double *q, double *v) {
    double x[N_DOF], v1[N_DOF], v2[N_DOF], v3[N_DOF], v4[N_DOF], a1[N_DOF], a2[N_DOF], a3[N_DOF], a4[N_DOF];
    double xs[N_DOF];
    for (int i = 0; i < N_DOF; i++) {
        x[i] = q[i];
        v1[i] = v[i];
    }
    if (acceleration(p, t, x, v1, u, a1)) return 1;
    axpy(v1, 0.5 * dt, a1, v2);
    axpy(x, 0.5 * dt, v1, xs);
    if (acceleration(p, t + 0.5 * dt, xs, v2, u, a2)) return 1;
    axpy(v1, 0.5 * dt, a2, v3);
    axpy(x, 0.5 * dt, v2, xs);
    if (acceleration(p, t + 0.5 * dt, xs, v3, u, a3)) return 1;
    axpy(v1, dt, a3, v4);
    axpy(x, dt, v3, xs);
    if (acceleration(p, t + dt, xs, v4, u, a4)) return 1;
    for (int i = 0; i < N_DOF; i++) {
        q[i] = x[i] + dt / 6.0 * (v1[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
        v[i] = v1[i] + dt / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
    }
    return 0;
}

int model_do_step(Instance *inst, double h) {
    Failure failure = {0};
    const Params p = params(inst, &failure);
    const int n = (int)V(n_sub);
    const double dt = h / n;
    double q[N_DOF], v[N_DOF], ua[N_DOF];
    for (int i = 0; i < N_DOF; i++) {
        q[i] = VA(q)[i];
        v[i] = VA(qd)[i];
    }
    for (int k = 0; k < n; k++) {
        const double t = inst->time + k * dt;
        applied(&p, t, VA(u), ua);
        if (rk4(&p, t, dt, ua, q, v)) return no_acceleration(inst, &failure);
    }
    for (int i = 0; i < N_DOF; i++) {
        if (!isfinite(q[i]) || !isfinite(v[i])) {
            inst_log(inst, STATUS_ERROR, "%s '%s': the state became non-finite in the step from t = %g (u[%d] = %g).",
                     MODEL_NAME, inst->name, inst->time, i + 1, VA(u)[i]);
            return 1;
        }
    }
    for (int i = 0; i < N_DOF; i++) {
        VA(q)[i] = q[i];
        VA(qd)[i] = v[i];
    }
    V(noise_index) += 1.0;
    return 0;
}

/* ---------------------------------------------------------------- Model Exchange */
int model_get_states(Instance *inst, double *x) {
    for (int i = 0; i < N_DOF; i++) {
        x[i] = VA(q)[i];
        x[N_DOF + i] = VA(qd)[i];
    }
    return 0;
}

int model_set_states(Instance *inst, const double *x) {
    for (int i = 0; i < N_DOF; i++) {
        VA(q)[i] = x[i];
        VA(qd)[i] = x[N_DOF + i];
    }
    return 0;
}

/* dx/dt = (qd, qdd), qdd = A⁻¹ (f + B (u_applied + f_contact) + d) at inst->time: the function
 * every RK4 stage of doStep evaluates, with the actuator force of the loss mode. */
int model_derivatives(Instance *inst, double *dx) {
    Failure failure = {0};
    const Params p = params(inst, &failure);
    double ua[N_DOF];
    applied_mode(inst, VA(u), ua);
    if (acceleration(&p, inst->time, VA(q), VA(qd), ua, dx + N_DOF)) return no_acceleration(inst, &failure);
    for (int i = 0; i < N_DOF; i++) dx[i] = VA(qd)[i];
    return 0;
}

/* The event indicators into their variables (consecutive slots from z_loss_start): t at the
 * loss window's edges (1 for an empty window); per coordinate q_i − q_wall_i, the wall force's
 * switch k (q_wall − q_i) − c qd_i (both 1 without a wall), u_max_i − u_i and u_i − u_min_i,
 * the actuator's limits found as plant_actuator(±1e300). */
static void indicators(Instance *inst, const Params *p) {
    const double t = inst->time, big = 1e300;
    const int window = p->loss_end > p->loss_start;
    double hi[N_DOF], lo[N_DOF];
    for (int i = 0; i < N_DOF; i++) {
        hi[i] = big;
        lo[i] = -big;
    }
    plant_actuator(hi, hi);
    plant_actuator(lo, lo);
    V(z_loss_start) = window ? t - edge(p->loss_start) : 1.0;
    V(z_loss_end) = window ? t - edge(p->loss_end) : 1.0;
    for (int i = 0; i < N_DOF; i++) {
        const int wall = p->k_wall[i] != 0.0 || p->c_wall[i] != 0.0;
        const double q = VA(q)[i], qd = VA(qd)[i], u = VA(u)[i];
        VA(z_wall)[i] = wall ? q - p->q_wall[i] : 1.0;
        VA(z_wall_force)[i] = wall ? p->k_wall[i] * (p->q_wall[i] - q) - p->c_wall[i] * qd : 1.0;
        VA(z_u_max)[i] = hi[i] - u;
        VA(z_u_min)[i] = u - lo[i];
    }
}

/* Called after the outputs (and with them the indicators) are up to date. */
int model_event_indicators(Instance *inst, double *z) {
    for (int i = 0; i < N_EVENT_INDICATORS; i++) z[i] = inst->v[VR_z_loss_start + i];
    return 0;
}

void model_nominals(const Instance *inst, double *x) {
    (void)inst;
    for (int i = 0; i < N_STATES; i++) x[i] = 1.0;
}

/* Event Mode: the loss mode at inst->time (as doStep decides it at a sub-step start), the next
 * sample of the sensor noise (not at the first event: the initial outputs use sample 0, as the
 * first doStep does) and the next window edge as a time event. */
int model_update_discrete(Instance *inst, int initial, double *next_event) {
    const Params p = params(inst, NULL);
    const double t = inst->time;
    inst->mem[0] = in_loss(&p, t);
    if (!initial) V(noise_index) += 1.0;
    *next_event = INFINITY;
    if (p.loss_end > p.loss_start) {
        if (t < edge(p.loss_start))
            *next_event = edge(p.loss_start);
        else if (t < edge(p.loss_end))
            *next_event = edge(p.loss_end);
    }
    return 0;
}
