"""Independent plain-Python implementation of the closed loop, used as a test oracle.

Written from the paper (eqs. 2, 3, 7, 12, 13, 17) and DESIGN.md section 3, without
sharing any code with the FMUs or the co-simulation master.  It reproduces the same
sampled-data scheme: at t_k the controller reads the measured q, qd and the reference,
outputs u held over [t_k, t_k + h); the plant integrates eq. 17 with RK4 sub-steps;
the PSMC's proxy acceleration (f_smc - f_PD)/m_p is constant over the step.

Faults (each off by default), as the Plant FMU's declaration states them:
  actuator loss   the plant applies no force on sub-steps starting in [loss_start, loss_end);
  contact         f_contact = min(0, wall_stiffness (q_wall - q) - wall_damping qd) for q > q_wall,
                  in the plant's ODE (every RK4 stage);
  sensor noise    the controller reads q + noise_q_std z0, qd + noise_qd_std z1, (z0, z1) the
                  Box-Muller pair of sample k (the step index) of a splitmix64 stream of noise_seed.
"""
import math

import numpy as np


def sine_reference(t, amplitude=0.015, period=4.0, offset=0.015, phase=-math.pi / 2):
    w = 2 * math.pi / period
    a = w * t + phase
    return (offset + amplitude * math.sin(a), amplitude * w * math.cos(a),
            -amplitude * w * w * math.sin(a), -amplitude * w ** 3 * math.cos(a))


M_HAT = math.sqrt(5)  # the controller's nominal mass, as in the PSMC FMU
MASK64 = (1 << 64) - 1
GOLDEN = 0x9E3779B97F4A7C15


# ------------------------------------------------------------------ sensor noise
def splitmix64(x):
    z = (x + GOLDEN) & MASK64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
    return z ^ (z >> 31)


def normal_pair(seed, n):
    """Two independent standard normals, sample n of the stream of ``seed`` (Box-Muller)."""
    base = splitmix64(seed)
    r0 = splitmix64((base + 2 * n * GOLDEN) & MASK64)
    r1 = splitmix64((base + (2 * n + 1) * GOLDEN) & MASK64)
    u1, u2 = ((r0 >> 11) + 0.5) * 2.0 ** -53, (r1 >> 11) * 2.0 ** -53
    radius = math.sqrt(-2.0 * math.log(u1))
    return radius * math.cos(2 * math.pi * u2), radius * math.sin(2 * math.pi * u2)


class Faults:
    """The Plant's fault parameters; the defaults disable every fault."""

    def __init__(self, loss_start=0.0, loss_end=0.0, q_wall=0.0, wall_stiffness=0.0, wall_damping=0.0,
                 noise_q_std=0.0, noise_qd_std=0.0, noise_seed=0):
        self.loss = (loss_start, loss_end)
        self.wall = (q_wall, wall_stiffness, wall_damping)
        self.noise = (noise_q_std, noise_qd_std, noise_seed)

    def contact(self, x1, x2):
        q_wall, k, c = self.wall
        if not x1 > q_wall or (k == 0.0 and c == 0.0):
            return 0.0
        return min(0.0, k * (q_wall - x1) - c * x2)

    def applied(self, t, u):
        tol = 1e-9 * max(1.0, abs(t))
        return 0.0 if self.loss[0] - tol <= t < self.loss[1] - tol else u

    def measured(self, q, qd, n):
        sq, sv, seed = self.noise
        if sq == 0.0 and sv == 0.0:
            return q, qd
        z0, z1 = normal_pair(seed, n)
        return (q + sq * z0 if sq > 0 else q), (qd + sv * z1 if sv > 0 else qd)


# ------------------------------------------------------------------ plants
class Underwater:
    """Eq. 17 (the true plant) and the controller's model f = -(c_hat/m_hat) qd|qd|, b = 1/m_hat."""

    def accel(self, faults, t, x1, x2, u):
        m = 3.0 + 1.5 * math.sin(abs(x2) * t)
        c = 1.2 + 0.2 * math.sin(abs(x2) * t)
        f = u + faults.contact(x1, x2)
        return (f + 0.1 * math.sin(t) - c * x2 * abs(x2)) / m

    def model(self, g, x1, x2):
        """f, df/dx1, df/dx2, b, db/dx1, db/dx2 of the controller's model."""
        m_hat, c_hat = g["m_hat"], g["c_hat"]
        return -(c_hat / m_hat) * x2 * abs(x2), 0.0, -2 * (c_hat / m_hat) * abs(x2), 1 / m_hat, 0.0, 0.0


class SpecPlant:
    """A plant spec (psmc_cosim.plants.spec): its f, b, d and model f-hat, b-hat as plain-Python
    functions of the spec's default parameter values (sympy's lambdify with the math module)."""

    def __init__(self, spec):
        import sympy

        from psmc_cosim.plants.spec import QD, T, Q, model_partials

        def fn(expr, values):
            return sympy.lambdify((Q, QD, T), expr.subs(values), modules="math")

        plant, model = spec.values("plant"), spec.values("model")
        self.f, self.b, self.d = (fn(e, plant) for e in (spec.f, spec.b, spec.d))
        partials = model_partials(spec)
        self.partials = [fn(partials[k], model) for k in ("f", "df_dx1", "df_dx2", "b", "db_dx1", "db_dx2")]

    def accel(self, faults, t, x1, x2, u):
        return self.f(x1, x2, t) + self.b(x1, x2, t) * (u + faults.contact(x1, x2)) + self.d(x1, x2, t)

    def model(self, g, x1, x2):
        return tuple(float(p(x1, x2, 0.0)) for p in self.partials)


UNDERWATER = Underwater()


def plant_step(plant, faults, t, h, n_sub, q, qd, u):
    """RK4 with n_sub sub-steps, the applied force held over each sub-step."""
    _accel = plant.accel
    dt = h / n_sub
    for j in range(n_sub):
        tj = t + j * dt
        ua = faults.applied(tj, u)
        k1x, k1v = qd, _accel(faults, tj, q, qd, ua)
        k2x = qd + 0.5 * dt * k1v
        k2v = _accel(faults, tj + 0.5 * dt, q + 0.5 * dt * k1x, k2x, ua)
        k3x = qd + 0.5 * dt * k2v
        k3v = _accel(faults, tj + 0.5 * dt, q + 0.5 * dt * k2x, k3x, ua)
        k4x = qd + dt * k3v
        k4v = _accel(faults, tj + dt, q + dt * k3x, k4x, ua)
        q += dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        qd += dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return q, qd


# ------------------------------------------------------------------ controllers
def psmc_law(g, model, q, qd, p, pd, ref):
    """(u = f_PD, s, f_smc) of the PSMC for gains ``g`` (a dict) at measured q, qd; ``model(g, x1, x2)``
    gives the controller's f, df/dx1, df/dx2, b, db/dx1, db/dx2."""
    P, D, c1, c2, m_p = (g[n] for n in ("P", "D", "c1", "c2", "m_p"))
    x1d, x2d, x2dd, x2ddd = ref

    def coupled(x1, x2, force):  # f-hat1 = f + b force and its partials in x1..x4
        f, f1, f2, b, b1, b2 = model(g, x1, x2)
        return f + b * force, f1 + b1 * force - b * P, f2 + b2 * force - b * D, b * P, b * D

    fpd = P * (p - q) + D * (pd - qd)
    fhat1, a1, a2, a3, a4 = coupled(q, qd, fpd)
    if g["surface"] == "reference_acceleration":
        e3 = fhat1 - x2dd
        dfhat1d = x2ddd
    else:
        fhat1_d, a1d, a2d, _, _ = coupled(x1d, x2d, P * (p - x1d) + D * (pd - x2d))
        e3 = fhat1 - fhat1_d
        dfhat1d = a1d * x2d + a2d * x2dd
    s = c1 * (q - x1d) + c2 * (qd - x2d) + e3
    f2 = -fpd / m_p
    K = (c1 * qd + c2 * fhat1 + a1 * qd + a2 * fhat1 + a3 * pd + a4 * f2
         - c1 * x2d - c2 * x2dd - dfhat1d)
    sgn = (s > 0) - (s < 0)
    return fpd, s, -(m_p / a4) * (K + g["k"] * sgn + g["lam"] * s)


def pid_law(g, q, qd, integral, ref):
    """u of the PID baseline: P e + I integral(e) + D (qd_d - qd), e = q_d - q."""
    return g["P"] * (ref[0] - q) + g["I"] * integral + g["D"] * (ref[1] - qd)


PID_GAINS = {"P": 5e4, "I": 50.0, "D": 100.0}
COLUMNS = ("time", "q", "qd", "p", "pd", "u", "s", "q_d", "q_meas", "qd_meas", "f_contact", "u_applied")


def simulate(stop, h, P=1e4, D=1.0, lam=1.0, c1=1e4, c2=10.0, k=1e5, m_p=1.0,
             m_hat=M_HAT, c_hat=1.0, n_sub=1, surface="reference_acceleration",
             reference=sine_reference, controller="PSMC", pid=None, plant=UNDERWATER, model=None, q0=0.0, **faults):
    """The closed loop from t = 0 to ``stop`` at sample time ``h``: PSMC with the given gains,
    or ``controller="PID"`` with ``pid`` gains (default PID_GAINS); ``faults`` are Faults'
    keyword arguments (the Plant FMU's parameter names). ``plant`` is Underwater (eq. 17) or a
    SpecPlant; ``model`` the controller's model parameters (default m_hat, c_hat)."""
    fault = Faults(**faults)
    gains = dict(P=P, D=D, lam=lam, c1=c1, c2=c2, k=k, m_p=m_p, m_hat=m_hat, c_hat=c_hat, surface=surface) | (model or {})
    pid = PID_GAINS | (pid or {})
    n = int(round(stop / h))
    out = {name: np.empty(n + 1) for name in COLUMNS}
    qd = pd = integral = 0.0
    q = p = q0
    for i in range(n + 1):
        t = i * h
        ref = reference(t)
        qm, qdm = fault.measured(q, qd, i)
        if controller == "PSMC":
            u, s, fsmc = psmc_law(gains, plant.model, qm, qdm, p, pd, ref)
        else:
            u, s, fsmc = pid_law(pid, qm, qdm, integral, ref), math.nan, math.nan
        row = (t, q, qd, p, pd, u, s, ref[0], qm, qdm, fault.contact(q, qd), fault.applied(t, u))
        for name, val in zip(COLUMNS, row):
            out[name][i] = val
        if i == n:
            break
        q, qd = plant_step(plant, fault, t, h, n_sub, q, qd, u)
        if controller == "PSMC":  # proxy: constant acceleration over the step, integrated exactly
            a = (fsmc - u) / m_p
            p += pd * h + 0.5 * a * h * h
            pd += a * h
        else:
            integral += (ref[0] - qm) * h
        if not (math.isfinite(q) and abs(q) < 1e3):
            for name in out:
                out[name] = out[name][: i + 2]
            out["diverged_at"] = t + h
            break
    return out
