"""The C of a chain's dynamics as loops over constant tables (codegen_c method "loops", the slower alternative to straight_c).

One algorithm over dual numbers a + b·ε (ε² = 0): evaluated at q + ε·e_j it returns
h(q, q̇) = C(q, q̇)q̇ + g(q) and M(q) with their exact derivatives in q_j (forward-mode
differentiation); at q̇ + ε·e_j, ∂h/∂q̇_j. The chain's constants are ``static const`` arrays.

Kinematics (joint i, parent p): body axes E_i = R_q(q_i)ᵀ·E_T,i with R_q = 1 + sin q·K + (1 − cos q)·K²
(K = [axis]×; prismatic: E_i = E_T,i), body origin in the parent r_i = p_T,i (+ q_i·R_T,i·axis,
prismatic). A motion [w; v] goes to the body as [E w; E(v − r × w)], a force [n; f] to the parent as
[Eᵀn + r × Eᵀf; Eᵀf]. A rigid-body inertia (m, h = m·c, Ibar about the frame origin) acts as
I·[w; v] = [Ibar w + h × v; m v − h × w], and moves to the parent frame as m, y + m r and
Eᵀ Ibar E − ([y]×[r]× + [r]×[y]× + m[r]×²) with y = Eᵀh.
RNEA (q̈ = 0): v_i = X_i v_p + S_i q̇_i, a_i = X_i a_p + v_i ×ₘ S_i q̇_i (a_base = −[0; g]),
f_i = I_i a_i + v_i ×f I_i v_i; backward h_i = S_iᵀ F_i, F_p += X_iᵀ F_i.
CRBA: Ic_i = I_i + X_{i+1}ᵀ Ic_{i+1} X_{i+1}; M_ii = S_iᵀ Ic_i S_i, F = Ic_i S_i carried up by Xᵀ.
"""
from __future__ import annotations

import numpy as np

from .model import skew

_CORE = r"""
typedef struct { double v, d; } rb_dual;

static inline rb_dual rb_add(rb_dual a, rb_dual b) { rb_dual r = {a.v + b.v, a.d + b.d}; return r; }
static inline rb_dual rb_sub(rb_dual a, rb_dual b) { rb_dual r = {a.v - b.v, a.d - b.d}; return r; }
static inline rb_dual rb_mul(rb_dual a, rb_dual b) { rb_dual r = {a.v * b.v, a.v * b.d + a.d * b.v}; return r; }
static inline rb_dual rb_cmul(double c, rb_dual a) { rb_dual r = {c * a.v, c * a.d}; return r; }
static inline rb_dual rb_const(double c) { rb_dual r = {c, 0.0}; return r; }

/* out = a x b (out must not alias a or b) */
static void rb_cross(const rb_dual *a, const rb_dual *b, rb_dual *out) {
    out[0] = rb_sub(rb_mul(a[1], b[2]), rb_mul(a[2], b[1]));
    out[1] = rb_sub(rb_mul(a[2], b[0]), rb_mul(a[0], b[2]));
    out[2] = rb_sub(rb_mul(a[0], b[1]), rb_mul(a[1], b[0]));
}

/* out = E x (trans = 0) or E^T x (trans = 1), E row-major 3x3 */
static void rb_rot(const rb_dual *E, const rb_dual *x, int trans, rb_dual *out) {
    for (int i = 0; i < 3; ++i) {
        rb_dual s = rb_const(0.0);
        for (int k = 0; k < 3; ++k) s = rb_add(s, rb_mul(trans ? E[k * 3 + i] : E[i * 3 + k], x[k]));
        out[i] = s;
    }
}

typedef struct { rb_dual E[RB_N][9], r[RB_N][3]; } rb_kin;

/* E_i, r_i of every joint at q + eps * e_seed (seed < 0: no tangent). */
static void rb_kinematics(const double *q, int seed, rb_kin *k) {
    for (int i = 0; i < RB_N; ++i) {
        rb_dual qi = {q[i], i == seed ? 1.0 : 0.0};
        if (RB_PRISMATIC[i]) {
            for (int a = 0; a < 9; ++a) k->E[i][a] = rb_const(RB_ET[i][a]);
            for (int a = 0; a < 3; ++a) k->r[i][a] = rb_add(rb_const(RB_PT[i][a]), rb_cmul(RB_RTAXIS[i][a], qi));
            continue;
        }
        rb_dual s = {sin(qi.v), cos(qi.v) * qi.d}, c1 = {1.0 - cos(qi.v), sin(qi.v) * qi.d};
        rb_dual Rt[9];   /* R_q^T = 1 - sin q K + (1 - cos q) K^2 */
        for (int a = 0; a < 9; ++a)
            Rt[a] = rb_add(rb_const(a % 4 == 0 ? 1.0 : 0.0), rb_sub(rb_cmul(RB_K2[i][a], c1), rb_cmul(RB_K[i][a], s)));
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b) {
                rb_dual x = rb_const(0.0);
                for (int m = 0; m < 3; ++m) x = rb_add(x, rb_cmul(RB_ET[i][m * 3 + b], Rt[a * 3 + m]));
                k->E[i][a * 3 + b] = x;
            }
        for (int a = 0; a < 3; ++a) k->r[i][a] = rb_const(RB_PT[i][a]);
    }
}

/* a motion [w; v] of the parent to body i */
static void rb_motion_in(const rb_kin *k, int i, const rb_dual *m, rb_dual *out) {
    rb_dual rxw[3], t[3];
    rb_cross(k->r[i], m, rxw);
    for (int a = 0; a < 3; ++a) t[a] = rb_sub(m[3 + a], rxw[a]);
    rb_rot(k->E[i], m, 0, out);
    rb_rot(k->E[i], t, 0, out + 3);
}

/* a force [n; f] of body i to its parent */
static void rb_force_out(const rb_kin *k, int i, const rb_dual *f, rb_dual *out) {
    rb_dual n[3], rxf[3];
    rb_rot(k->E[i], f + 3, 1, out + 3);
    rb_rot(k->E[i], f, 1, n);
    rb_cross(k->r[i], out + 3, rxf);
    for (int a = 0; a < 3; ++a) out[a] = rb_add(n[a], rxf[a]);
}

/* the spatial inertia (m, h, Ibar) times a motion [w; v] */
static void rb_inertia_mul(rb_dual m, const rb_dual *h, const rb_dual *Ibar, const rb_dual *x, rb_dual *out) {
    rb_dual hv[3], hw[3];
    rb_cross(h, x + 3, hv);
    rb_cross(h, x, hw);
    rb_rot(Ibar, x, 0, out);
    for (int a = 0; a < 3; ++a) {
        out[a] = rb_add(out[a], hv[a]);
        out[3 + a] = rb_sub(rb_mul(m, x[3 + a]), hw[a]);
    }
}

static void rb_subspace(int i, rb_dual scale, rb_dual *out) {
    for (int a = 0; a < 6; ++a) out[a] = rb_const(0.0);
    for (int a = 0; a < 3; ++a) out[(RB_PRISMATIC[i] ? 3 : 0) + a] = rb_cmul(RB_AXIS[i][a], scale);
}

static rb_dual rb_dot6(int i, const rb_dual *f) {
    rb_dual s = rb_const(0.0);
    for (int a = 0; a < 3; ++a) s = rb_add(s, rb_cmul(RB_AXIS[i][a], f[(RB_PRISMATIC[i] ? 3 : 0) + a]));
    return s;
}

/* h = C(q, qd) qd + g(q) by RNEA with qdd = 0; qd + eps * e_seed (seed < 0: none) */
static void rb_rnea(const rb_kin *k, const double *qd, int seed, rb_dual *h) {
    rb_dual v[RB_N][6], f[RB_N][6], vp[6], ap[6], a[6], vs[6], cr[6], Iv[6], t[3], u[3];
    for (int c = 0; c < 3; ++c) { vp[c] = vp[3 + c] = ap[c] = rb_const(0.0); ap[3 + c] = rb_const(-RB_GRAVITY[c]); }
    for (int i = 0; i < RB_N; ++i) {
        rb_dual qdi = {qd[i], i == seed ? 1.0 : 0.0};
        rb_subspace(i, qdi, vs);
        rb_motion_in(k, i, vp, v[i]);
        rb_motion_in(k, i, ap, a);
        for (int c = 0; c < 6; ++c) v[i][c] = rb_add(v[i][c], vs[c]);
        /* v x_m vs = [w x ws; w x vs_lin + v_lin x ws] */
        rb_cross(v[i], vs, cr);
        rb_cross(v[i], vs + 3, t);
        rb_cross(v[i] + 3, vs, u);
        for (int c = 0; c < 3; ++c) { a[c] = rb_add(a[c], cr[c]); a[3 + c] = rb_add(a[3 + c], rb_add(t[c], u[c])); }
        rb_dual m = rb_const(RB_MASS[i]), hh[3], Ib[9];
        for (int c = 0; c < 3; ++c) hh[c] = rb_const(RB_H[i][c]);
        for (int c = 0; c < 9; ++c) Ib[c] = rb_const(RB_IBAR[i][c]);
        rb_inertia_mul(m, hh, Ib, a, f[i]);
        rb_inertia_mul(m, hh, Ib, v[i], Iv);
        /* v x_f Iv = [w x n + v_lin x f; w x f] */
        rb_cross(v[i], Iv, t);
        rb_cross(v[i] + 3, Iv + 3, u);
        rb_cross(v[i], Iv + 3, cr);
        for (int c = 0; c < 3; ++c) {
            f[i][c] = rb_add(f[i][c], rb_add(t[c], u[c]));
            f[i][3 + c] = rb_add(f[i][3 + c], cr[c]);
        }
        for (int c = 0; c < 6; ++c) { vp[c] = v[i][c]; ap[c] = a[c]; }
    }
    for (int i = RB_N - 1; i >= 0; --i) {
        h[i] = rb_dot6(i, f[i]);
        if (i > 0) {
            rb_dual up[6];
            rb_force_out(k, i, f[i], up);
            for (int c = 0; c < 6; ++c) f[i - 1][c] = rb_add(f[i - 1][c], up[c]);
        }
    }
}

/* M(q) by CRBA, row-major */
static void rb_crba(const rb_kin *k, rb_dual *M) {
    rb_dual m[RB_N], h[RB_N][3], I[RB_N][9];
    for (int i = RB_N - 1; i >= 0; --i) {
        m[i] = rb_const(RB_MASS[i]);
        for (int c = 0; c < 3; ++c) h[i][c] = rb_const(RB_H[i][c]);
        for (int c = 0; c < 9; ++c) I[i][c] = rb_const(RB_IBAR[i][c]);
        if (i + 1 < RB_N) {
            const int j = i + 1;
            const rb_dual *E = k->E[j], *r = k->r[j];
            rb_dual y[3], EI[9], R[9], Y[9], P[9];
            rb_rot(E, h[j], 1, y);
            for (int a = 0; a < 3; ++a)           /* E^T Ibar */
                for (int b = 0; b < 3; ++b) {
                    rb_dual s = rb_const(0.0);
                    for (int c = 0; c < 3; ++c) s = rb_add(s, rb_mul(E[c * 3 + a], I[j][c * 3 + b]));
                    EI[a * 3 + b] = s;
                }
            rb_dual zero = rb_const(0.0);
            R[0] = zero;  R[1] = rb_cmul(-1.0, r[2]); R[2] = r[1];
            R[3] = r[2];  R[4] = zero;  R[5] = rb_cmul(-1.0, r[0]);
            R[6] = rb_cmul(-1.0, r[1]); R[7] = r[0]; R[8] = zero;
            Y[0] = zero;  Y[1] = rb_cmul(-1.0, y[2]); Y[2] = y[1];
            Y[3] = y[2];  Y[4] = zero;  Y[5] = rb_cmul(-1.0, y[0]);
            Y[6] = rb_cmul(-1.0, y[1]); Y[7] = y[0]; Y[8] = zero;
            for (int a = 0; a < 3; ++a)
                for (int b = 0; b < 3; ++b) {
                    rb_dual s = rb_const(0.0), yr = rb_const(0.0), rr = rb_const(0.0);
                    for (int c = 0; c < 3; ++c) {
                        s = rb_add(s, rb_mul(EI[a * 3 + c], E[c * 3 + b]));
                        yr = rb_add(yr, rb_add(rb_mul(Y[a * 3 + c], R[c * 3 + b]), rb_mul(R[a * 3 + c], Y[c * 3 + b])));
                        rr = rb_add(rr, rb_mul(R[a * 3 + c], R[c * 3 + b]));
                    }
                    P[a * 3 + b] = rb_sub(s, rb_add(yr, rb_mul(m[j], rr)));
                }
            m[i] = rb_add(m[i], m[j]);
            for (int c = 0; c < 3; ++c) h[i][c] = rb_add(h[i][c], rb_add(y[c], rb_mul(m[j], r[c])));
            for (int c = 0; c < 9; ++c) I[i][c] = rb_add(I[i][c], P[c]);
        }
    }
    for (int i = 0; i < RB_N; ++i) {
        rb_dual S[6], F[6];
        rb_subspace(i, rb_const(1.0), S);
        rb_inertia_mul(m[i], h[i], I[i], S, F);
        M[i * RB_N + i] = rb_dot6(i, F);
        for (int j = i; j > 0; --j) {
            rb_dual up[6];
            rb_force_out(k, j, F, up);
            for (int c = 0; c < 6; ++c) F[c] = up[c];
            M[(j - 1) * RB_N + i] = M[i * RB_N + j - 1] = rb_dot6(j - 1, F);
        }
    }
}
"""


def _array(values):
    """A C initializer of nested lists of floats (repr: the double round-trips exactly)."""
    if isinstance(values, list | tuple | np.ndarray):
        return "{" + ", ".join(_array(v) for v in values) + "}"
    return repr(float(values)) if not isinstance(values, int | np.integer) else str(int(values))


def constants(model):
    """{C name: nested list} of the chain's constants (see the module docstring)."""
    out = {"RB_PRISMATIC": [int(j.prismatic) for j in model.joints]}
    out["RB_AXIS"] = [j.axis for j in model.joints]
    out["RB_K"] = [skew(j.axis).ravel() for j in model.joints]
    out["RB_K2"] = [(skew(j.axis) @ skew(j.axis)).ravel() for j in model.joints]
    out["RB_ET"] = [j.rotation.T.ravel() for j in model.joints]
    out["RB_PT"] = [j.translation for j in model.joints]
    out["RB_RTAXIS"] = [j.rotation @ j.axis for j in model.joints]
    out["RB_MASS"] = [j.body.mass for j in model.joints]
    out["RB_H"] = [j.body.mass * j.body.com for j in model.joints]
    out["RB_IBAR"] = [j.body.spatial()[:3, :3].ravel() for j in model.joints]
    out["RB_GRAVITY"] = model.gravity
    return out


def core_c(model):
    """The constants and the dual-number RNEA/CRBA of ``model`` as C (all ``static``)."""
    n = model.n
    lines = [f"#define RB_N {n}", "#if N_DOF != RB_N", f"#error \"this chain has {n} joints: N_DOF must be {n}\"", "#endif"]
    for name, value in constants(model).items():
        kind = "int" if name == "RB_PRISMATIC" else "double"
        shape = "[RB_N]" + ("" if name in ("RB_PRISMATIC", "RB_MASS") else f"[{len(value[0])}]") if name != "RB_GRAVITY" else "[3]"
        lines.append(f"static const {kind} {name}{shape} = {_array(value)};")
    return "\n".join(lines) + "\n" + _CORE
