"""The alternative to the dual-number C, measured (not a test): M(q) and h(q, q̇) as sympy
expressions (the same RNEA/CRBA over sympy matrices), the partials by sympy.diff, common
subexpressions eliminated (cse) and printed as C with the plant_model_eval interface.

    PYTHONPATH=$PWD python benchmarks/bench_sympy.py [max joints, default 6]

Prints per chain: the time sympy takes, the C's size, and ns per plant_model_eval call (same
timing main as bench_codegen.py), and checks the result against the dual-number C."""
from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import sympy

sys.path[:0] = [str(Path(__file__).parent), str(Path(__file__).resolve().parents[1] / "tests" / "robots")]
import bench_codegen  # noqa: E402
import harness  # noqa: E402

from psmc_cosim.robots import urdf  # noqa: E402


def _skew(p):
    return sympy.Matrix([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])


def _xform(E, r):
    """Motion transform [[E, 0], [-E [r]x, E]] as a sympy 6x6."""
    X = sympy.zeros(6, 6)
    X[:3, :3] = E
    X[3:, 3:] = E
    X[3:, :3] = -E * _skew(r)
    return X


def _crm(m):
    out = sympy.zeros(6, 6)
    out[:3, :3] = _skew(m[:3])
    out[3:, 3:] = _skew(m[:3])
    out[3:, :3] = _skew(m[3:])
    return out


def symbolic(model):
    """(q, qd symbols, M, h) of ``model`` as sympy expressions."""
    n = model.n
    q, qd = sympy.symbols(f"x1_0:{n}", real=True), sympy.symbols(f"x2_0:{n}", real=True)
    X, S, inertia = [], [], []
    for i, j in enumerate(model.joints):
        K = sympy.Matrix(3, 3, [float(x) for x in _np_skew(j.axis).ravel()])
        ET = sympy.Matrix(3, 3, [float(x) for x in j.rotation.T.ravel()])
        pT = sympy.Matrix([float(x) for x in j.translation])
        if j.prismatic:
            E, r = ET, pT + sympy.Matrix([float(x) for x in j.rotation @ j.axis]) * q[i]
        else:
            E, r = (sympy.eye(3) - sympy.sin(q[i]) * K + (1 - sympy.cos(q[i])) * K * K) * ET, pT
        X.append(_xform(E, r))
        S.append(sympy.Matrix([float(x) for x in j.subspace()]))
        inertia.append(sympy.Matrix(6, 6, [float(x) for x in j.body.spatial().ravel()]))
    v, a = sympy.zeros(6, 1), sympy.Matrix([0, 0, 0] + [-float(g) for g in model.gravity])
    f = []
    for i in range(n):
        v = X[i] * v + S[i] * qd[i]
        a = X[i] * a + _crm(v) * S[i] * qd[i]
        f.append(inertia[i] * a - _crm(v).T * inertia[i] * v)
    h, F = [0] * n, sympy.zeros(6, 1)
    for i in reversed(range(n)):
        F = f[i] + F
        h[i] = (S[i].T * F)[0]
        F = X[i].T * F
    Ic = [None] * n
    for i in reversed(range(n)):
        Ic[i] = inertia[i] + (X[i + 1].T * Ic[i + 1] * X[i + 1] if i + 1 < n else sympy.zeros(6, 6))
    M = sympy.zeros(n, n)
    for i in range(n):
        Fi = Ic[i] * S[i]
        M[i, i] = (S[i].T * Fi)[0]
        for j in range(i, 0, -1):
            Fi = X[j].T * Fi
            M[i, j - 1] = M[j - 1, i] = (S[j - 1].T * Fi)[0]
    return q, qd, M, h


def _np_skew(p):
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])


def model_c(model):
    """plant_model_eval from sympy (cse + ccode); the actuator and the plant from codegen_c."""
    n = model.n
    q, qd, M, h = symbolic(model)
    outputs = {}
    for i in range(n):
        outputs[f"out->f[{i}]"] = -h[i]
        for j in range(n):
            outputs[f"out->A[{i * n + j}]"] = M[i, j]
            outputs[f"out->df_dx1[{i * n + j}]"] = -sympy.diff(h[i], q[j])
            outputs[f"out->df_dx2[{i * n + j}]"] = -sympy.diff(h[i], qd[j])
            for k in range(n):
                outputs[f"out->dA_dx1[{k}][{i * n + j}]"] = sympy.diff(M[i, j], q[k])
    temps, reduced = sympy.cse(list(outputs.values()), symbols=sympy.numbered_symbols("w"), optimizations="basic")
    body = [f"    const double x1_{i} = x1[{i}], x2_{i} = x2[{i}];" for i in range(n)]
    body += [f"    const double {w} = {sympy.ccode(e)};" for w, e in temps]
    body += [f"    {t} = {sympy.ccode(e)};" for t, e in zip(outputs, reduced)]
    body += [f"    for (int a = 0; a < {n * n}; ++a) out->b[a] = a % {n + 1} == 0 ? 1.0 : 0.0;",
             f"    for (int j = 0; j < {n}; ++j) for (int a = 0; a < {n * n}; ++a) out->db_dx1[j][a] = out->db_dx2[j][a] = 0.0;",
             "    out->A_identity = 0;"]
    unused = [f"    (void)x1_{i};\n    (void)x2_{i};" for i in range(n)]
    from psmc_cosim.robots.codegen_c import actuator_c
    return ('#include <math.h>\n#include "plant_model.h"\n'
            "void plant_model_eval(const Instance *inst, const double *x1, const double *x2, PlantModel *out) {\n"
            "    (void)inst;\n" + "\n".join(body[:n] + unused + body[n:]) + "\n}\n" + actuator_c("plant_model_actuator", model))


def main(limit=6):
    for label, path in bench_codegen.CHAINS.items():
        model = urdf.load(path)
        if model.n > limit:
            continue
        t0 = time.perf_counter()
        text = model_c(model)
        seconds = time.perf_counter() - t0
        with tempfile.TemporaryDirectory() as folder:
            sources = harness.write_sources(folder, model)
            sources[1].write_text(text)
            (Path(folder) / "main.c").write_text(bench_codegen.MAIN)
            exe = Path(folder) / "bench"
            t1 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "ziglang", "cc", *harness.FLAGS, "-Wno-unused-variable", f"-I{folder}",
                            *map(str, sources), str(Path(folder) / "main.c"), "-o", str(exe), "-lm"], check=True)
            compile_s = time.perf_counter() - t1
            _, mod, _ = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()
            lib = harness.compile_shared(Path(folder) / "lib", model)     # the dual-number C, to compare with
            sym = harness.compile_shared(Path(folder) / "sym", model)
            (Path(folder) / "sym" / "model.c").write_text(text)
            subprocess.run([sys.executable, "-m", "ziglang", "cc", "-shared", *harness.FLAGS, "-Wno-unused-variable",
                            f"-I{Path(folder) / 'sym'}", str(Path(folder) / "sym" / "plant.c"), str(Path(folder) / "sym" / "model.c"),
                            "-o", str(Path(folder) / "sym" / "sym.so"), "-lm"], check=True)
            sym = harness.Robot(__import__("ctypes").CDLL(str(Path(folder) / "sym" / "sym.so")), model.n)
            rng = np.random.default_rng(0)
            worst = 0.0
            for _ in range(100):
                x1, x2 = rng.uniform(-2, 2, (2, model.n))
                a, b = lib.model(x1, x2), sym.model(x1, x2)
                worst = max(worst, *(np.max(np.abs(a[k] - b[k])) / max(np.max(np.abs(a[k])), 1e-300)
                                     for k in ("A", "f", "df_dx1", "df_dx2", "dA_dx1")))
        print(f"{label}: sympy {seconds:.1f} s, {len(text) / 1e3:.0f} kB of C, compile {compile_s:.1f} s, "
              f"plant_model_eval {mod} ns, max relative difference to the dual C {worst:.1e}", flush=True)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 6)
