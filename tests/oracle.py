"""Independent plain-Python implementation of the closed loop, used as a test oracle.

Written from the paper (eqs. 2, 3, 7, 12, 13, 17) and DESIGN.md section 3, without
sharing any code with the FMUs or the co-simulation master.  It reproduces the same
sampled-data scheme: at t_k the controller reads q, qd and the reference, outputs
u = f_PD held over [t_k, t_k + h); the plant integrates eq. 17 with RK4 sub-steps;
the proxy acceleration (f_smc - f_PD)/m_p is constant over the step.
"""
import math

import numpy as np


def sine_reference(t, amplitude=0.015, period=4.0, offset=0.015, phase=-math.pi / 2):
    w = 2 * math.pi / period
    a = w * t + phase
    return (offset + amplitude * math.sin(a), amplitude * w * math.cos(a),
            -amplitude * w * w * math.sin(a), -amplitude * w ** 3 * math.cos(a))


M_HAT = math.sqrt(5)  # the controller's nominal mass, as in the PSMC FMU


def simulate(stop, h, P=1e4, D=1.0, lam=1.0, c1=1e4, c2=10.0, k=1e5, m_p=1.0,
             m_hat=M_HAT, c_hat=1.0, n_sub=1, surface="reference_acceleration",
             reference=sine_reference):
    n = int(round(stop / h))
    out = {name: np.empty(n + 1) for name in ("time", "q", "qd", "p", "pd", "u", "s", "q_d")}
    q = qd = p = pd = 0.0

    def accel(t, x2, u):
        m = 3.0 + 1.5 * math.sin(abs(x2) * t)
        c = 1.2 + 0.2 * math.sin(abs(x2) * t)
        return (u + 0.1 * math.sin(t) - c * x2 * abs(x2)) / m

    for i in range(n + 1):
        t = i * h
        x1d, x2d, x2dd, x2ddd = reference(t)
        fpd = P * (p - q) + D * (pd - qd)
        fhat1 = -(c_hat / m_hat) * qd * abs(qd) + fpd / m_hat
        a1, a3, a4 = -P / m_hat, P / m_hat, D / m_hat
        a2 = -2 * (c_hat / m_hat) * abs(qd) - D / m_hat
        if surface == "reference_acceleration":
            e3 = fhat1 - x2dd
            dfhat1d = x2ddd
        else:
            fpd_d = P * (p - x1d) + D * (pd - x2d)
            e3 = fhat1 - (-(c_hat / m_hat) * x2d * abs(x2d) + fpd_d / m_hat)
            dfhat1d = a1 * x2d + (-2 * (c_hat / m_hat) * abs(x2d) - D / m_hat) * x2dd
        s = c1 * (q - x1d) + c2 * (qd - x2d) + e3
        f2 = -fpd / m_p
        K = (c1 * qd + c2 * fhat1 + a1 * qd + a2 * fhat1 + a3 * pd + a4 * f2
             - c1 * x2d - c2 * x2dd - dfhat1d)
        sgn = (s > 0) - (s < 0)
        fsmc = -(m_p / a4) * (K + k * sgn + lam * s)
        for name, val in (("time", t), ("q", q), ("qd", qd), ("p", p), ("pd", pd),
                          ("u", fpd), ("s", s), ("q_d", x1d)):
            out[name][i] = val
        if i == n:
            break
        # plant: RK4 with n_sub sub-steps, u held
        dt = h / n_sub
        for j in range(n_sub):
            tj = t + j * dt
            k1x, k1v = qd, accel(tj, qd, fpd)
            k2x, k2v = qd + 0.5 * dt * k1v, accel(tj + 0.5 * dt, qd + 0.5 * dt * k1v, fpd)
            k3x, k3v = qd + 0.5 * dt * k2v, accel(tj + 0.5 * dt, qd + 0.5 * dt * k2v, fpd)
            k4x, k4v = qd + dt * k3v, accel(tj + dt, qd + dt * k3v, fpd)
            q += dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
            qd += dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        # proxy: constant acceleration over the step, integrated exactly
        a = (fsmc - fpd) / m_p
        p += pd * h + 0.5 * a * h * h
        pd += a * h
        if not (math.isfinite(q) and abs(q) < 1e3):
            for name in out:
                out[name] = out[name][: i + 2]
            out["diverged_at"] = t + h
            break
    return out
