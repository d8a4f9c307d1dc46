"""Independent numpy oracle of the n-DOF closed loop (DESIGN.md section 7), for the tests.

Written from DESIGN.md section 7 alone, sharing no code with the FMUs: a 2-link planar arm in
the horizontal plane (Slotine & Li's arm with a load), the PSMC with diagonal gains sampled at h,
the plant integrated with RK4 (one sub-step per sample), Gauss-Seidel order (reference ->
controller -> plant), u held over [t_k, t_k + h), the proxy advanced exactly over the step.

Arm (Slotine & Li, Applied Nonlinear Control, example 9.2), H(q) q'' + C(q, q') q' = tau:
  a1 = I1 + m1 lc1^2 + Ie + me lce^2 + me l1^2,  a2 = Ie + me lce^2,
  a3 = me l1 lce cos(delta_e),  a4 = me l1 lce sin(delta_e),
  H = [[a1 + 2 a3 cos q2 + 2 a4 sin q2, a2 + a3 cos q2 + a4 sin q2], [a2 + a3 cos q2 + a4 sin q2, a2]],
  h = a3 sin q2 - a4 cos q2,  C = [[-h q2', -h (q1' + q2')], [h q1', 0]].
The true plant: q'' = H^-1 (u - C q') + d, d a constant acceleration disturbance per joint.
The 2 x 2 solves are Cramer's rule (the FMU factors with LU: a different rounding).
The controller's model: the same arm with me and I1 20 % high (MODEL_ERROR).

PSMC (x1..x4 = q, q', p, p'):  f_PD = P(p - q) + D(p' - q') = u,  f^1 = H^^-1 (f_PD - C^ q'),
  e1 = q - q_d, e2 = q' - q_d', e3 = f^1 - q_d'',  s = C1 e1 + C2 e2 + e3,
  J_i = d f^1 / d x_i by complex-step differentiation of f^1 itself (a finite difference in the
  imaginary direction: exact to rounding, and independent of the analytic J1..J4 of the FMU),
  K = C1 e2 + C2 e3 + J1 q' + J2 f^1 + J3 p' + J4 f2 - q_d''',  f2 = -f_PD / m_p,
  f_smc = -m_p o J4^-1 (K + k o sgn s + lambda o s),   m_p (p'' ) = f_smc - f_PD (per joint).

Measured (python tests/oracle_ndof.py: 1 s at h = 1e-5, the paper's gains, q_d from rest, constant
d = 0.5 rad/s^2 on each joint): max|e1| = 1.24e-4 and 1.36e-4 rad, sup|s| = 1.0526 and 1.0527.
DESIGN.md section 7 states 1.2e-4 and 8.8e-5 rad and 1.05: joint 1 and sup|s| agree; joint 2 does
not, and DESIGN.md does not state the reference's phase and period or the disturbance's form (with
d = 0.5 sin t instead: 1.15e-4 and 1.25e-4 rad; with q_d = A sin(w t): 6.5e-3 rad from the initial
velocity error). Over 0.2 s (the timed self-test): sup|s| = 1.0526 on both joints.
"""
from __future__ import annotations

import cmath
import math

import numpy as np

ARM = dict(m1=1.0, l1=1.0, me=2.0, delta_e=math.radians(30.0), I1=0.12, lc1=0.5, Ie=0.25, lce=0.6)
MODEL_ERROR = 1.2  # the controller's me and I1 are 20 % high
GAINS = dict(P=1e4, D=1.0, lam=1.0, c1=1e4, c2=10.0, k=1e5, m_p=1.0)  # the paper's, per joint
AMPLITUDES = (0.5, 0.3)   # rad
PERIOD = 4.0              # s
DISTURBANCE = 0.5         # rad/s^2, on each joint
CS_STEP = 1e-30           # complex-step increment


def model_arm(arm=ARM, error=MODEL_ERROR):
    """The controller's arm: me and I1 scaled by ``error``."""
    return dict(arm, me=arm["me"] * error, I1=arm["I1"] * error)


def arm_terms(q2, arm):
    """(H11, H12, H22, h) of the arm at joint angle q2 (a float, or a complex for the complex step)."""
    m1, l1, me, de, I1, lc1, Ie, lce = (arm[k] for k in ("m1", "l1", "me", "delta_e", "I1", "lc1", "Ie", "lce"))
    a1 = I1 + m1 * lc1 ** 2 + Ie + me * lce ** 2 + me * l1 ** 2
    a2 = Ie + me * lce ** 2
    a3 = me * l1 * lce * math.cos(de)
    a4 = me * l1 * lce * math.sin(de)
    trig = cmath if isinstance(q2, complex) else math
    c, s = trig.cos(q2), trig.sin(q2)
    return a1 + 2 * a3 * c + 2 * a4 * s, a2 + a3 * c + a4 * s, a2, a3 * s - a4 * c


def arm_accel(q, qd, tau, arm):
    """q'' = H^-1 (tau - C q') by Cramer's rule (q, qd, tau: sequences of 2 floats or complexes)."""
    H11, H12, H22, h = arm_terms(q[1], arm)
    r1 = tau[0] + h * qd[1] * qd[0] + h * (qd[0] + qd[1]) * qd[1]
    r2 = tau[1] - h * qd[0] * qd[0]
    det = H11 * H22 - H12 * H12
    return (H22 * r1 - H12 * r2) / det, (H11 * r2 - H12 * r1) / det


def sine_reference(t, amplitudes=AMPLITUDES, period=PERIOD):
    """q_d = A (1 - cos(w t)) / 2 per joint (from rest at 0, like the scalar sine): q_d .. q_d'''."""
    a = np.asarray(amplitudes, dtype=float) / 2
    w = 2 * math.pi / period
    c, s = math.cos(w * t), math.sin(w * t)
    return a * (1 - c), a * w * s, a * w * w * c, -a * w ** 3 * s


def plant_accel(q, qd, u, arm=ARM, disturbance=DISTURBANCE, t=0.0):
    """q'' of the true arm; ``disturbance`` a constant (every joint), a sequence per joint, or a
    function of t."""
    d = disturbance(t) if callable(disturbance) else disturbance
    return np.array(arm_accel(q, qd, u, arm)) + d


def rk4(q, qd, u, h, t=0.0, **plant):
    """One classical RK4 step of h from (q, qd) at t, u held."""
    a1 = plant_accel(q, qd, u, t=t, **plant)
    v2 = qd + 0.5 * h * a1
    a2 = plant_accel(q + 0.5 * h * qd, v2, u, t=t + 0.5 * h, **plant)
    v3 = qd + 0.5 * h * a2
    a3 = plant_accel(q + 0.5 * h * v2, v3, u, t=t + 0.5 * h, **plant)
    v4 = qd + h * a3
    a4 = plant_accel(q + h * v3, v4, u, t=t + h, **plant)
    return q + h / 6 * (qd + 2 * v2 + 2 * v3 + v4), qd + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)


def fhat1(x, g, arm):
    """f^1(x1, x2, x3, x4) with x the stacked state (8 floats or complexes)."""
    x1, x2, x3, x4 = x[0:2], x[2:4], x[4:6], x[6:8]
    u = [g["P"][i] * (x3[i] - x1[i]) + g["D"][i] * (x4[i] - x2[i]) for i in range(2)]
    return arm_accel(x1, x2, u, arm)


def jacobians(x, g, arm):
    """[J1, J2, J3, J4], J_i = d f^1 / d x_i (2 x 2 each), by complex step."""
    cols = []
    for j in range(8):
        z = [complex(v) for v in x]
        z[j] += 1j * CS_STEP
        cols.append([v.imag / CS_STEP for v in fhat1(z, g, arm)])
    J = np.array(cols).T  # (2, 8): column j = d f^1 / d x_j
    return [J[:, 2 * i:2 * i + 2] for i in range(4)]


def psmc_law(g, arm, q, qd, p, pd, ref):
    """(u, s, f_smc, e1, J2) at t_k."""
    qd_ref, qdd_ref, qddd_ref = ref[1], ref[2], ref[3]
    x = [float(v) for v in np.concatenate([q, qd, p, pd])]
    u = g["P"] * (p - q) + g["D"] * (pd - qd)
    f1 = np.array(fhat1(x, g, arm))
    J1, J2, J3, J4 = jacobians(x, g, arm)
    e1, e2, e3 = q - ref[0], qd - qd_ref, f1 - qdd_ref
    s = g["c1"] * e1 + g["c2"] * e2 + e3
    f2 = -u / g["m_p"]
    K = g["c1"] * e2 + g["c2"] * e3 + J1 @ qd + J2 @ f1 + J3 @ pd + J4 @ f2 - qddd_ref
    f_smc = -g["m_p"] * np.linalg.solve(J4, K + g["k"] * np.sign(s) + g["lam"] * s)
    return u, s, f_smc, e1, J2


def simulate(stop, h, gains=None, arm=ARM, model=None, disturbance=DISTURBANCE, reference=sine_reference):
    """The closed loop on [0, stop] at sample time h: dict of arrays (rows t_0..t_N) time, q, qd,
    p, pd, u, s, f_smc, e1 (each (N+1, n)). Gains are scalars (every joint) or per joint."""
    g = {k: np.broadcast_to(np.asarray(v, dtype=float), (2,)) for k, v in (GAINS | (gains or {})).items()}
    model = model_arm(arm) if model is None else model
    steps = int(round(stop / h))
    q, qd, p, pd = (np.zeros(2) for _ in range(4))
    rows = {k: [] for k in ("time", "q", "qd", "p", "pd", "u", "s", "f_smc", "e1")}
    for i in range(steps + 1):
        t = i * h
        u, s, f_smc, e1, _ = psmc_law(g, model, q, qd, p, pd, reference(t))
        for k, v in zip(rows, (t, q, qd, p, pd, u, s, f_smc, e1)):
            rows[k].append(np.copy(v))
        if i == steps:
            break
        q, qd = rk4(q, qd, u, h, t=t, arm=arm, disturbance=disturbance)
        a = (f_smc - u) / g["m_p"]
        p, pd = p + pd * h + 0.5 * a * h * h, pd + a * h
    return {k: np.array(v) for k, v in rows.items()}


def summary(run):
    """(max|e1| per joint, sup|s| per joint) over the run."""
    return np.abs(run["e1"]).max(axis=0), np.abs(run["s"]).max(axis=0)


if __name__ == "__main__":  # DESIGN.md's figures: python tests/oracle_ndof.py (about a minute)
    e1, s = summary(simulate(1.0, 1e-5))
    print("max|e1| =", e1, " sup|s| =", s)
