/* Proxy-based sliding mode controller with n = N_DOF coordinates (paper eqs. 2, 3, 7, 12, 13;
 * DESIGN.md sections 3 and 7). Gains are per coordinate (diagonal P, D, c1, c2, k, lambda, m_p).
 *
 * Sampled data: at t_k the outputs are computed from the inputs; u = f_PD is held over
 * [t_k, t_k + h) and is also the reaction force on the proxy, so the proxy acceleration
 * (f_smc - u)/m_p is constant over the step and (p, pd) are integrated exactly.
 *
 * With x1..x4 = q, qd, p, pd and the model Â qdd = f̂ + B̂ u (plant_model.h):
 *   f̂1 = Â⁻¹(f̂ + B̂ f_PD),  J_i = ∂f̂1/∂x_i (n x n):
 *   J1 = Â⁻¹(∂f̂/∂x1 + [∂B̂/∂x1_j f_PD]_j − [∂Â/∂x1_j f̂1]_j − B̂P),  J2 = Â⁻¹(∂f̂/∂x2 + [∂B̂/∂x2_j f_PD]_j − B̂D),
 *   J3 = Â⁻¹B̂P,  J4 = Â⁻¹B̂D;
 *   K = c1∘qd + c2∘f̂1 + J1 qd + J2 f̂1 + J3 pd + J4 f2 − c1∘qd_d − c2∘qdd_d − d(f̂1d)/dt,  f2 = −f_PD/m_p;
 *   f_smc = −X (K + k∘sgn s + λ∘s),  X = diag(m_p) J4⁻¹ (LU of J4ᵀ, n right-hand sides).
 * Each sum starts from its first term, so that for n = 1 every number rounds as the scalar law. */
#include <math.h>
#include <string.h>

#include "linalg.h"
#include "model.h"
#include "plant_model.h"

enum { SURFACE_REFERENCE_ACCELERATION = 0, SURFACE_LITERAL = 1 };

#define NN (N_DOF * N_DOF)

/* f̂1 and its Jacobians J1..J4 at (x1, x2) for the coupling force f_PD (possibly limited). */
typedef struct {
    double fhat1[N_DOF], J1[NN], J2[NN], J3[NN], J4[NN];
} Coupled;

/* Row i of the bracket [∂M/∂x_j · v]_j at column j: Σ_k dM[j][i n + k] v_k (added to acc). */
static double bracket(const double dM[N_DOF][NN], const double *v, int i, int j, double acc) {
    for (int k = 0; k < N_DOF; k++) acc += dM[j][i * N_DOF + k] * v[k];
    return acc;
}

/* f̂ + B̂·force, row by row from f̂_i (= f̂1 when A_identity). */
static void fhat1_rhs(const PlantModel *pm, const double *force, double *fhat1) {
    for (int i = 0; i < N_DOF; i++) {
        fhat1[i] = pm->f[i];
        for (int j = 0; j < N_DOF; j++) fhat1[i] += pm->b[i * N_DOF + j] * force[j];
    }
}

/* The matrices inside Â⁻¹(...) of J1..J4 (= J1..J4 when A_identity), f̂1 already solved. */
static void jacobian_terms(const Instance *inst, const PlantModel *pm, const double *force, Coupled *c) {
    const double *P = VA(P), *D = VA(D);
    for (int i = 0; i < N_DOF; i++) {
        for (int j = 0; j < N_DOF; j++) {
            const int ij = i * N_DOF + j;
            double j1 = bracket(pm->db_dx1, force, i, j, pm->df_dx1[ij]);
            if (!pm->A_identity) j1 -= bracket(pm->dA_dx1, c->fhat1, i, j, 0.0);
            c->J1[ij] = j1 - pm->b[ij] * P[j];
            c->J2[ij] = bracket(pm->db_dx2, force, i, j, pm->df_dx2[ij]) - pm->b[ij] * D[j];
            c->J3[ij] = pm->b[ij] * P[j];
            c->J4[ij] = pm->b[ij] * D[j];
        }
    }
}

/* f̂1, J1..J4 at (x1, x2) with coupling force `force`; non-zero (logged) when Â is singular. */
static int coupled(Instance *inst, const double *x1, const double *x2, const double *force, Coupled *c) {
    PlantModel pm;
    double lu[NN];
    int piv[N_DOF];
    plant_model_eval(inst, x1, x2, &pm);
    fhat1_rhs(&pm, force, c->fhat1);
    if (pm.A_identity) {
        jacobian_terms(inst, &pm, force, c);
        return 0;
    }
    memcpy(lu, pm.A, sizeof lu);
    if (lu_factor(N_DOF, lu, piv) || lu_solve(N_DOF, lu, piv, c->fhat1)) goto singular;
    jacobian_terms(inst, &pm, force, c);
    if (lu_solve_many(N_DOF, lu, piv, N_DOF, c->J1) || lu_solve_many(N_DOF, lu, piv, N_DOF, c->J2)
        || lu_solve_many(N_DOF, lu, piv, N_DOF, c->J3) || lu_solve_many(N_DOF, lu, piv, N_DOF, c->J4))
        goto singular;
    return 0;
singular:
    inst_log(inst, STATUS_ERROR, "%s '%s': the model's mass matrix A-hat is singular or non-finite at t = %g.", MODEL_NAME, inst->name,
             inst->time);
    return 1;
}

/* The force the plant receives: f_PD = P∘(x3 − x1) + D∘(x4 − x2), each f_i clipped to
 * [−u_max_i, u_max_i] (u_max_i > 0; 0 is no limit, an infinite one none either), then to the
 * actuator's physical limits (plant_model_actuator); the proxy feels the same force. x3, x4 =
 * p, pd. A NaN f_i (e.g. P(p − q) and D(pd − qd) infinite of opposite signs) is never clipped
 * into a limit: non-zero (logged). */
static int coupling(Instance *inst, const double *x1, const double *x2, double *u) {
    const double *P = VA(P), *D = VA(D), *x3 = VA(p), *x4 = VA(pd), *u_max = VA(u_max);
    for (int i = 0; i < N_DOF; i++) {
        const double f = P[i] * (x3[i] - x1[i]) + D[i] * (x4[i] - x2[i]), m = u_max[i];
        if (isnan(f)) {
            inst_log(inst, STATUS_ERROR, "%s '%s': the coupling force u[%d] = P(p - q) + D(pd - qd) is not a number at t = %g "
                     "(q = %g, qd = %g, p = %g, pd = %g).", MODEL_NAME, inst->name, i + 1, inst->time, x1[i], x2[i], x3[i], x4[i]);
            return 1;
        }
        u[i] = m > 0.0 && f > m ? m : m > 0.0 && f < -m ? -m : f;
    }
    plant_model_actuator(u, u);
    return 0;
}

int model_validate(Instance *inst) {
    (void)inst;
    return 0;
}

int model_initialize(Instance *inst) {
    for (int i = 0; i < N_DOF; i++) {
        VA(p)[i] = VA(p0)[i];
        VA(pd)[i] = VA(pd0)[i];
    }
    return 0;
}

/* e3 and d(f̂1d)/dt of the chosen surface. reference_acceleration: e3 = f̂1 − qdd_d, d(f̂1d)/dt =
 * qddd_d; literal: e3 = f̂1 − f̂1(x1d, x2d, x3, x4), d(f̂1d)/dt = J1(xd)·qd_d + J2(xd)·qdd_d. */
static int surface_terms(Instance *inst, const Coupled *a, double *e3, double *dfhat1d) {
    const double *x2dd = VA(qdd_d);
    if ((int)V(surface) == SURFACE_LITERAL) {
        double ud[N_DOF];
        Coupled ad;
        if (coupling(inst, VA(q_d), VA(qd_d), ud) || coupled(inst, VA(q_d), VA(qd_d), ud, &ad)) return 1;
        for (int i = 0; i < N_DOF; i++) e3[i] = a->fhat1[i] - ad.fhat1[i];
        mat_vec(N_DOF, ad.J1, VA(qd_d), dfhat1d);
        mat_vec_add(N_DOF, ad.J2, x2dd, dfhat1d);
    } else {
        for (int i = 0; i < N_DOF; i++) {
            e3[i] = a->fhat1[i] - x2dd[i];
            dfhat1d[i] = VA(qddd_d)[i];
        }
    }
    return 0;
}

/* K of eq. (13), row i summed in the order of its terms (see the header). */
static void drift(const Instance *inst, const Coupled *a, const double *f2, const double *dfhat1d, double *K) {
    const double *c1 = VA(c1), *c2 = VA(c2), *x2 = VA(qd), *x2d = VA(qd_d), *x2dd = VA(qdd_d);
    for (int i = 0; i < N_DOF; i++) K[i] = c1[i] * x2[i] + c2[i] * a->fhat1[i];
    mat_vec_add(N_DOF, a->J1, x2, K);
    mat_vec_add(N_DOF, a->J2, a->fhat1, K);
    mat_vec_add(N_DOF, a->J3, VA(pd), K);
    mat_vec_add(N_DOF, a->J4, f2, K);
    for (int i = 0; i < N_DOF; i++) K[i] = K[i] - c1[i] * x2d[i] - c2[i] * x2dd[i] - dfhat1d[i];
}

/* f_smc = −X·r with X = diag(m_p)·J4⁻¹ (the proxy's m_p·pd' = f_smc − u makes J4·diag(m_p)⁻¹ the
 * matrix in front of f_smc in ṡ). X is computed from its transpose, J4ᵀ·Xᵀ = diag(m_p) (LU, n
 * right-hand sides), so that for n = 1 it is m_p/J4 and f_smc = −(m_p/J4)·r, the scalar law's
 * rounding. Non-zero (logged) when J4 is singular or non-finite. */
static int smc_force(Instance *inst, const double *J4, const double *r, double *f_smc) {
    const double *m_p = VA(m_p);
    double lu[NN], Xt[NN] = {0.0};
    int piv[N_DOF];
    for (int i = 0; i < N_DOF; i++) {
        for (int j = 0; j < N_DOF; j++) lu[i * N_DOF + j] = J4[j * N_DOF + i];
        Xt[i * N_DOF + i] = m_p[i];
    }
    if (lu_factor(N_DOF, lu, piv) || lu_solve_many(N_DOF, lu, piv, N_DOF, Xt)) {
#if N_DOF == 1
        inst_log(inst, STATUS_ERROR, "%s '%s': dfhat1/dx4 = %g cannot be inverted at t = %g (check D and the model's b-hat).",
                 MODEL_NAME, inst->name, J4[0], inst->time);
#else
        inst_log(inst, STATUS_ERROR, "%s '%s': dfhat1/dx4 = B-hat D (%d x %d) cannot be inverted at t = %g (check D and the "
                 "model's B-hat).", MODEL_NAME, inst->name, N_DOF, N_DOF, inst->time);
#endif
        return 1;
    }
    for (int i = 0; i < N_DOF; i++) {
        f_smc[i] = Xt[i] * r[0];
        for (int j = 1; j < N_DOF; j++) f_smc[i] += Xt[j * N_DOF + i] * r[j];
        f_smc[i] = -f_smc[i];
    }
    return 0;
}

int model_update_outputs(Instance *inst) {
    const double *x1 = VA(q), *x2 = VA(qd), *x1d = VA(q_d), *x2d = VA(qd_d);
    const double *c1 = VA(c1), *c2 = VA(c2), *k = VA(k), *lambda = VA(lambda), *m_p = VA(m_p);
    double u[N_DOF], f2[N_DOF], e3[N_DOF], dfhat1d[N_DOF], s[N_DOF], K[N_DOF], r[N_DOF], f_smc[N_DOF];
    Coupled a;
    if (coupling(inst, x1, x2, u) || coupled(inst, x1, x2, u, &a)) return 1;
    for (int i = 0; i < N_DOF; i++) f2[i] = -u[i] / m_p[i];
    if (surface_terms(inst, &a, e3, dfhat1d)) return 1;
    drift(inst, &a, f2, dfhat1d, K);
    for (int i = 0; i < N_DOF; i++) {
        s[i] = c1[i] * (x1[i] - x1d[i]) + c2[i] * (x2[i] - x2d[i]) + e3[i];
        r[i] = K[i] + k[i] * (double)((s[i] > 0.0) - (s[i] < 0.0)) + lambda[i] * s[i];
    }
    if (smc_force(inst, a.J4, r, f_smc)) return 1;
    for (int i = 0; i < N_DOF; i++) {
        VA(u)[i] = u[i];
        VA(f_smc)[i] = f_smc[i];
        VA(s)[i] = s[i];
        VA(e1)[i] = x1[i] - x1d[i];
        VA(e2)[i] = x2[i] - x2d[i];
        VA(e3)[i] = e3[i];
        VA(fhat1)[i] = a.fhat1[i];
    }
    memcpy(VA(dfhat1_dx2), a.J2, sizeof a.J2);
    return 0;
}

int model_do_step(Instance *inst, double h) {
    double p[N_DOF], pd[N_DOF];
    for (int i = 0; i < N_DOF; i++) {
        const double acc = (VA(f_smc)[i] - VA(u)[i]) / VA(m_p)[i];
        p[i] = VA(p)[i] + VA(pd)[i] * h + 0.5 * acc * h * h;
        pd[i] = VA(pd)[i] + acc * h;
        if (!isfinite(p[i]) || !isfinite(pd[i])) {
            inst_log(inst, STATUS_ERROR, "%s '%s': the proxy state became non-finite in the step from t = %g.", MODEL_NAME,
                     inst->name, inst->time);
            return 1;
        }
    }
    for (int i = 0; i < N_DOF; i++) {
        VA(p)[i] = p[i];
        VA(pd)[i] = pd[i];
    }
    return 0;
}
