/* The plant of the paper's class (1), qdd = f + b u + d, behind plant_dynamics.h (built in:
 * the underwater vehicle of eq. 17, underwater_plant.c; or a plant spec's generated C).
 * doStep integrates it with n_sub classical RK4 steps, u held over the step.
 *
 * Faults, each off by its defaults (see component.toml):
 *   actuator loss  u_applied = 0 on [loss_start, loss_end), decided per RK4 sub-step;
 *   contact        a one-sided spring-damper wall at q_wall, inside the ODE (RK4 stages):
 *                  a force added to the input, qdd = f + b (u_applied + f_contact) + d;
 *   sensor noise   q_meas, qd_meas = q, qd + counter-based Gaussian noise: a pure function
 *                  of (noise_seed, noise_index), so it needs no hidden state and the FMU
 *                  state (which saves noise_index) replays it exactly. */
#include <math.h>
#include <stdint.h>

#include "model.h"
#include "plant_dynamics.h"

typedef struct {
    const Instance *inst; /* the plant's own parameters, read by plant_dynamics */
    double q_wall, k_wall, c_wall, loss_start, loss_end;
} Params;

static Params params(const Instance *inst) {
    const Params p = {inst, V(q_wall), V(wall_stiffness), V(wall_damping), V(loss_start), V(loss_end)};
    return p;
}

/* Force of the wall on the plant, positive in +q: pushes back (<= 0), never pulls. */
static double contact(const Params *p, double q, double qd) {
    if (!(q > p->q_wall) || (p->k_wall == 0.0 && p->c_wall == 0.0)) return 0.0;
    return fmin(0.0, p->k_wall * (p->q_wall - q) - p->c_wall * qd);
}

/* Force the actuator delivers at time t: none inside the loss window, else u within the plant's
 * physical limits (plant_actuator). Edges within 1e-9 max(1, |t|) s count as reached, so that
 * rounding of t_k = k h does not matter. */
static double applied(const Params *p, double t, double u) {
    const double tol = 1e-9 * fmax(1.0, fabs(t));
    return (t >= p->loss_start - tol && t < p->loss_end - tol) ? 0.0 : plant_actuator(u);
}

static double acceleration(const Params *p, double t, double q, double qd, double u) {
    PlantDynamics dyn;
    plant_dynamics(p->inst, t, q, qd, &dyn);
    return dyn.f + dyn.b * (u + contact(p, q, qd)) + dyn.d;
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
 * FMU state (the layer cannot range-check a local) and must not reach the uint64_t cast. */
static int measure(Instance *inst) {
    const double n = V(noise_index);
    double z0 = 0.0, z1 = 0.0;
    if (!(n >= 0.0 && n <= 9007199254740992.0 && n == floor(n))) {
        inst_log(inst, STATUS_ERROR, "Plant: noise_index = %g is not a step count (corrupted FMU state?).", n);
        return 1;
    }
    if (V(noise_q_std) > 0.0 || V(noise_qd_std) > 0.0)
        normal_pair((uint64_t)V(noise_seed), (uint64_t)n, &z0, &z1);
    V(q_meas) = V(noise_q_std) > 0.0 ? V(q) + V(noise_q_std) * z0 : V(q);
    V(qd_meas) = V(noise_qd_std) > 0.0 ? V(qd) + V(noise_qd_std) * z1 : V(qd);
    return 0;
}

int model_validate(Instance *inst) { return plant_validate(inst); }

int model_initialize(Instance *inst) {
    V(q) = V(q0);
    V(qd) = V(qd0);
    V(noise_index) = 0.0;
    return 0;
}

int model_update_outputs(Instance *inst) {
    const Params p = params(inst);
    const double t = inst->time;
    plant_outputs(inst, t, V(q), V(qd));
    V(u_applied) = applied(&p, t, V(u));
    V(f_contact) = contact(&p, V(q), V(qd));
    V(qdd) = acceleration(&p, t, V(q), V(qd), V(u_applied));
    return measure(inst);
}

/* One classical RK4 step of dt from (q, v) at t, actuator force u held. */
static void rk4(const Params *p, double t, double dt, double u, double *q, double *v) {
    const double x = *q, v1 = *v;
    const double a1 = acceleration(p, t, x, v1, u);
    const double v2 = v1 + 0.5 * dt * a1;
    const double a2 = acceleration(p, t + 0.5 * dt, x + 0.5 * dt * v1, v2, u);
    const double v3 = v1 + 0.5 * dt * a2;
    const double a3 = acceleration(p, t + 0.5 * dt, x + 0.5 * dt * v2, v3, u);
    const double v4 = v1 + dt * a3;
    const double a4 = acceleration(p, t + dt, x + dt * v3, v4, u);
    *q = x + dt / 6.0 * (v1 + 2.0 * v2 + 2.0 * v3 + v4);
    *v = v1 + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
}

int model_do_step(Instance *inst, double h) {
    const Params p = params(inst);
    const int n = (int)V(n_sub);
    const double dt = h / n;
    double q = V(q), v = V(qd);
    for (int i = 0; i < n; i++) {
        const double t = inst->time + i * dt;
        rk4(&p, t, dt, applied(&p, t, V(u)), &q, &v);
    }
    if (!isfinite(q) || !isfinite(v)) {
        inst_log(inst, STATUS_ERROR, "Plant: the state became non-finite in the step from t = %g (u = %g).", inst->time, V(u));
        return 1;
    }
    V(q) = q;
    V(qd) = v;
    V(noise_index) += 1.0;
    return 0;
}
