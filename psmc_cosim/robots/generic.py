"""RNEA (q̈ = 0) and CRBA over any scalar type (floats, tape Vars, Duals): the formulas of
dynamics_c.py's module docstring written on 3-vectors as Python lists, so that running them on
`tape.Var`s records straight-line C with the chain's constants folded in.

Per joint i: E_i (3x3, body axes from the parent's), r_i (body origin in the parent); a motion
[w; v] goes to the body as [E w; E(v − r × w)], a force [n; f] to the parent as
[Eᵀn + r × Eᵀf; Eᵀf]; an inertia (m, h, Ibar) acts as [Ibar w + h × v; m v − h × w].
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


def rnea(model, kin, qd):
    """h = C(q, q̇)q̇ + g(q) (the RNEA with q̈ = 0)."""
    w, v = [0.0] * 3, [0.0] * 3
    aw, av = [0.0] * 3, [-float(g) for g in model.gravity]
    forces = []
    for joint, (E, r), qdi in zip(model.joints, kin, qd):
        s = [float(a) * qdi for a in joint.axis]
        w, v = _motion_in(E, r, w, v)
        aw, av = _motion_in(E, r, aw, av)
        if joint.prismatic:         # v ×ₘ [0; s] = [0; w × s]
            v = _add(v, s)
            av = _add(av, _cross(w, s))
        else:                       # v ×ₘ [s; 0] = [w × s; v × s]
            w = _add(w, s)
            aw, av = _add(aw, _cross(w, s)), _add(av, _cross(v, s))
        m, h, Ibar = _body(joint)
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


def crba(model, kin):
    """M(q) as a list of rows."""
    nj = model.n
    comp = [None] * nj
    for i in reversed(range(nj)):
        m, h, Ibar = _body(model.joints[i])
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
