"""A numpy closed loop of the vector PSMC law (DESIGN.md section 7) on a chain's generated C,
with the spec writer's default gains (not a test: a sanity check of the gain rule).

    PYTHONPATH=$PWD python benchmarks/robot_closed_loop.py [h] [T] [mass factor of the model]

The plant is the URDF's robot (plant_dynamics, RK4 with 10 substeps, τ clipped to the
efforts); the controller's model has every link mass times the factor (default 1.2);
the reference is the spec's sine per joint. Prints max |e1| per joint after the first period."""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path[:0] = [str(Path(__file__).parent), str(Path(__file__).resolve().parents[1] / "tests" / "robots")]
import bench_codegen  # noqa: E402
import harness  # noqa: E402

from psmc_cosim.robots import spec_writer, urdf  # noqa: E402


def run(path, h=1e-3, T=4.0, factor=1.2, n_sub=10):
    plant = urdf.load(path)
    masses = {j.link: j.body.mass for j in plant.joints}
    estimate = urdf.load(path, overrides={link: {"mass": m * factor} for link, m in masses.items() if m > 0})
    data = spec_writer.spec_data(plant, path.name, step=h, model_model=estimate)
    g = {k: np.array(v) for k, v in data["controller"].items() if k != "sample_time"}
    ref = data["reference"]
    A, w, c = np.array(ref["amplitude"]), 2 * np.pi / np.array(ref["period"]), np.array(ref["offset"])
    phase = np.array(ref["phase"])
    with tempfile.TemporaryDirectory() as folder:
        lib = harness.compile_shared(folder, plant, estimate)
        n = plant.n
        q, qd = np.array(data["initial"]["q0"]), np.zeros(n)
        p, pd = q.copy(), np.zeros(n)
        worst, sup_s = np.zeros(n), np.zeros(n)

        def accel(q, qd, tau):
            d = lib.dynamics(q, qd)
            return np.linalg.solve(d["A"], d["f"] + tau)

        for step in range(int(round(T / h))):
            t = step * h
            th = w * t + phase
            qdes, qd_des = c + A * np.sin(th), A * w * np.cos(th)
            qdd_des, qddd_des = -A * w ** 2 * np.sin(th), -A * w ** 3 * np.cos(th)
            u = g["P"] * (p - q) + g["D"] * (pd - qd)
            m = lib.model(q, qd)
            fhat1 = np.linalg.solve(m["A"], m["f"] + u)
            J1 = np.linalg.solve(m["A"], m["df_dx1"] - np.stack([m["dA_dx1"][j] @ fhat1 for j in range(n)], 1) - np.diag(g["P"]))
            J2 = np.linalg.solve(m["A"], m["df_dx2"] - np.diag(g["D"]))
            J3, J4 = np.linalg.solve(m["A"], np.diag(g["P"])), np.linalg.solve(m["A"], np.diag(g["D"]))
            f2 = -u / g["m_p"]
            e1, e2, e3 = q - qdes, qd - qd_des, fhat1 - qdd_des
            s = g["c1"] * e1 + g["c2"] * e2 + e3
            K = g["c1"] * e2 + g["c2"] * e3 + J1 @ qd + J2 @ fhat1 + J3 @ pd + J4 @ f2 - qddd_des
            f_smc = -np.linalg.solve(J4, np.diag(g["m_p"])) @ (K + g["k"] * np.sign(s) + g["lambda"] * s)
            if t >= ref["period"][0]:
                worst, sup_s = np.maximum(worst, np.abs(e1)), np.maximum(sup_s, np.abs(s))
            tau = lib.actuator(u)
            dt = h / n_sub
            for _ in range(n_sub):           # RK4 of the plant with tau held
                k1q, k1v = qd, accel(q, qd, tau)
                k2q, k2v = qd + 0.5 * dt * k1v, accel(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v, tau)
                k3q, k3v = qd + 0.5 * dt * k2v, accel(q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v, tau)
                k4q, k4v = qd + dt * k3v, accel(q + dt * k3q, qd + dt * k3v, tau)
                q, qd = q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q), qd + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
            acc = (f_smc - u) / g["m_p"]
            p, pd = p + pd * h + 0.5 * acc * h * h, pd + acc * h
            if not np.all(np.isfinite(q)) or np.max(np.abs(q - c)) > 10:
                print(f"diverged at t = {t:.4f}")
                return None
        return worst, sup_s, A


if __name__ == "__main__":
    h, T, factor = (float(x) for x in (sys.argv[1:] + ["1e-3", "4", "1.2"][len(sys.argv) - 1:]))
    worst, sup_s, A = run(bench_codegen.CHAINS["UR5 (6)"], h, T, factor)
    print("max |e1| per joint after one period:", np.array2string(worst, precision=3), "(amplitudes", A, ")")
    print("sup |s|:", np.array2string(sup_s, precision=3))
