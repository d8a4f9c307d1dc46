"""The one RNEA and the one CRBA of a serial chain, over any scalar type (as pinocchio templates
its algorithms on the scalar): floats, `tape.Var`s (recording the straight-line program that
`recordings` turns into the C and that `tape.replay` runs on floats, partials or intervals), or
`tape.Dual`s over either. Vectors are 3-lists; the chain's constants enter as Python floats, so a
recording folds them in.

Kinematics (joint i, parent p): body axes E_i = R_q(q_i)ᵀ·E_T,i with R_q = 1 + sin q·K + (1 − cos q)·K²
(K = [axis]×; prismatic: E_i = E_T,i), body origin in the parent r_i = p_T,i (+ q_i·R_T,i·axis,
prismatic). A motion [w; v] goes to the body as [E w; E(v − r × w)], a force [n; f] to the parent as
[Eᵀn + r × Eᵀf; Eᵀf]. A rigid-body inertia (m, h = m·c, Ibar about the frame origin) acts as
I·[w; v] = [Ibar w + h × v; m v − h × w], and moves to the parent frame as m, y + m r and
Eᵀ Ibar E − ([y]×[r]× + [r]×[y]× + m[r]×²) with y = Eᵀh.

RNEA: v_i = X_i v_p + S_i q̇_i, a_i = X_i a_p + S_i q̈_i + v_i ×ₘ S_i q̇_i (a_base = −[0; g], so
that gravity enters as an acceleration of the base), f_i = I_i a_i + v_i ×f I_i v_i; backward
τ_i = S_iᵀ F_i, F_p += X_iᵀ F_i. With q̈ = 0 (``qdd=None``: no operation at all) it gives
h(q, q̇) = C(q, q̇)q̇ + g(q). ×ₘ is the motion cross product [[ω×, 0], [v×, ω×]], ×f = −(×ₘ)ᵀ.
CRBA: Ic_i = I_i + X_{i+1}ᵀ Ic_{i+1} X_{i+1}; M_ii = S_iᵀ Ic_i S_i, F = Ic_i S_i carried up by Xᵀ,
M_{j-1,i} = M_{i,j-1} = S_{j-1}ᵀ F.

Frames and conventions: `model`'s module docstring.
"""
from __future__ import annotations

from . import tape
from .model import skew


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _rot(E, x):
    return [E[i][0] * x[0] + E[i][1] * x[1] + E[i][2] * x[2] for i in range(3)]


def _rot_t(E, x):
    return [E[0][i] * x[0] + E[1][i] * x[1] + E[2][i] * x[2] for i in range(3)]


def _add(a, b):
    return [x + y for x, y in zip(a, b)]


def _sub(a, b):
    return [x - y for x, y in zip(a, b)]


def kinematics(model, q):
    """[(E_i, r_i)] at q (any scalars)."""
    out = []
    for joint, qi in zip(model.joints, q):
        ET = joint.rotation.T.tolist()
        if joint.prismatic:
            ra = (joint.rotation @ joint.axis).tolist()
            out.append((ET, [float(p) + a * qi for p, a in zip(joint.translation, ra)]))
            continue
        K, K2 = skew(joint.axis), skew(joint.axis) @ skew(joint.axis)
        s, c1 = tape.sin(qi), 1.0 - tape.cos(qi)
        Rt = [[(1.0 if a == b else 0.0) - K[a, b] * s + K2[a, b] * c1 for b in range(3)] for a in range(3)]
        E = [[Rt[a][0] * ET[0][b] + Rt[a][1] * ET[1][b] + Rt[a][2] * ET[2][b] for b in range(3)] for a in range(3)]
        out.append((E, [float(p) for p in joint.translation]))
    return out


def _motion_in(E, r, w, v):
    return _rot(E, w), _rot(E, _sub(v, _cross(r, w)))


def _force_out(E, r, n, f):
    fp = _rot_t(E, f)
    return _add(_rot_t(E, n), _cross(r, fp)), fp


def _inertia(m, h, Ibar, w, v):
    return _add(_rot(Ibar, w), _cross(h, v)), _sub([m * x for x in v], _cross(h, w))


def _body(joint):
    spatial = joint.body.spatial()
    return float(joint.body.mass), (joint.body.mass * joint.body.com).tolist(), spatial[:3, :3].tolist()


def parameters(joint):
    """The body's inertial parameters as the algorithms use them: (m, h = m·c (3-list), Ibar about the
    frame origin (3 x 3 lists)), floats. RNEA and CRBA are linear in them (gravity included)."""
    return _body(joint)


def _params(model, params, i):
    """Body i's (m, h, Ibar): its own floats, or ``params[i]`` (any scalars; fresh lists: CRBA writes Ibar)."""
    if params is None:
        return _body(model.joints[i])
    m, h, Ibar = params[i]
    return m, list(h), [list(row) for row in Ibar]


def rnea(model, kin, qd, qdd=None, params=None):
    """τ = M(q)q̈ + C(q, q̇)q̇ + g(q); with ``qdd`` None, h = C(q, q̇)q̇ + g(q) (module docstring). ``params``:
    per body (m, h, Ibar) in place of the chain's own (`parameters`; e.g. recorded inputs)."""
    w, v = [0.0] * 3, [0.0] * 3
    aw, av = [0.0] * 3, [-float(g) for g in model.gravity]
    forces = []
    for i, (joint, (E, r), qdi) in enumerate(zip(model.joints, kin, qd)):
        s = [float(a) * qdi for a in joint.axis]
        w, v = _motion_in(E, r, w, v)
        aw, av = _motion_in(E, r, aw, av)
        if qdd is not None:         # + S q̈
            sa = [float(a) * qdd[i] for a in joint.axis]
            aw, av = (aw, _add(av, sa)) if joint.prismatic else (_add(aw, sa), av)
        if joint.prismatic:         # v ×ₘ [0; s] = [0; w × s]
            v = _add(v, s)
            av = _add(av, _cross(w, s))
        else:                       # v ×ₘ [s; 0] = [w × s; v × s]
            w = _add(w, s)
            aw, av = _add(aw, _cross(w, s)), _add(av, _cross(v, s))
        m, h, Ibar = _params(model, params, i)
        fn, ff = _inertia(m, h, Ibar, aw, av)
        iw, iv = _inertia(m, h, Ibar, w, v)
        fn = _add(fn, _add(_cross(w, iw), _cross(v, iv)))
        ff = _add(ff, _cross(w, iv))
        forces.append([fn, ff])
    out = [None] * model.n
    for i in reversed(range(model.n)):
        fn, ff = forces[i]
        out[i] = _project(model.joints[i], fn, ff)
        if i > 0:
            un, uf = _force_out(*kin[i], fn, ff)
            forces[i - 1] = [_add(forces[i - 1][0], un), _add(forces[i - 1][1], uf)]
    return out


def _project(joint, n, f):
    x = f if joint.prismatic else n
    return float(joint.axis[0]) * x[0] + float(joint.axis[1]) * x[1] + float(joint.axis[2]) * x[2]


def crba(model, kin, params=None):
    """M(q) as a list of rows (``params`` as for `rnea`)."""
    nj = model.n
    comp = [None] * nj
    for i in reversed(range(nj)):
        m, h, Ibar = _params(model, params, i)
        if i + 1 < nj:
            (E, r), (mc, hc, Ic) = kin[i + 1], comp[i + 1]
            y = _rot_t(E, hc)
            EI = [[sum(E[c][a] * Ic[c][b] for c in range(3)) for b in range(3)] for a in range(3)]
            R, Y = _skew_list(r), _skew_list(y)
            for a in range(3):
                for b in range(3):
                    Ibar[a][b] = Ibar[a][b] + sum(EI[a][c] * E[c][b] for c in range(3)) - sum(
                        Y[a][c] * R[c][b] + R[a][c] * Y[c][b] + mc * (R[a][c] * R[c][b]) for c in range(3))
            h = [h[c] + y[c] + mc * r[c] for c in range(3)]
            m = m + mc
        comp[i] = (m, h, Ibar)
    M = [[None] * nj for _ in range(nj)]
    for i, joint in enumerate(model.joints):
        axis = [float(a) for a in joint.axis]
        w, v = ([0.0] * 3, axis) if joint.prismatic else (axis, [0.0] * 3)
        n, f = _inertia(*comp[i], w, v)
        M[i][i] = _project(joint, n, f)
        for j in range(i, 0, -1):
            n, f = _force_out(*kin[j], n, f)
            M[i][j - 1] = M[j - 1][i] = _project(model.joints[j - 1], n, f)
    return M


def _skew_list(p):
    return [[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]]
