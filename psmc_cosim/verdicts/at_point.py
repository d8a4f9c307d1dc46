"""``psmc check --plant SPEC --at POINT``: the conditions' quantities at one point, in floats.

POINT is ``q=…,qd=…,u=…,t=…`` (each a comma list of n numbers; t one number; u and t optional:
u defaults to the centre of operating_range.u, t to 0), the text a "fails at" verdict prints. The
quantities come from the spec's numeric API (`plants.numeric.view`: the lambdified expressions or
the robot's algorithms, not the interval code), so they check a proof's witness independently:

    d = (f − f̂) + (B − B̂)·u + d_true,   w = (C2 + J2)·d with J2 = ∂F/∂q̇ − B̂·D,
    λ_min(M) and λ_min(M̂) (M = B⁻¹, M̂ = B̂⁻¹), cond₂(B̂), b/b̂ or min Re λ(B·B̂⁻¹), b̂.
"""
from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..plants.numeric import view

KEYS = ("q", "qd", "u", "t")


def parse(text, n):
    """``q=…,qd=…,u=…,t=…`` → {"q": (n,), "qd": (n,), "u": (n,) or None, "t": float}; ParameterError naming --at."""
    out, key = {}, None
    for token in (s.strip() for s in str(text).split(",")):
        if "=" in token:
            key, _, token = (s.strip() for s in token.partition("="))
            if key not in KEYS or key in out:
                raise ParameterError(f"--at: '{key}' is not one of q, qd, u, t (each once), in {text!r}")
            out[key] = []
        if key is None:
            raise ParameterError(f"--at must be q=…,qd=…[,u=…][,t=…], got {text!r}")
        try:
            value = float(token)
        except ValueError:
            raise ParameterError(f"--at: {key} has {token!r}, not a number") from None
        if not np.isfinite(value):
            raise ParameterError(f"--at: {key} must be finite, got {token!r}")
        out[key].append(value)
    for k in ("q", "qd", "u"):
        if k in out and len(out[k]) != n:
            raise ParameterError(f"--at: {k} has {len(out[k])} values, the plant has n = {n}")
    if "q" not in out or "qd" not in out:
        raise ParameterError("--at needs q=… and qd=… (and optionally u=…, t=…)")
    if "t" in out and len(out["t"]) != 1:
        raise ParameterError("--at: t takes one value")
    return {"q": np.array(out["q"]), "qd": np.array(out["qd"]), "u": None if "u" not in out else np.array(out["u"]),
            "t": out.get("t", [0.0])[0]}


def quantities(spec, point, c2, D):
    """{name: float or (n,) array} of the conditions' quantities at ``point`` (from `parse`)."""
    nv = view(spec)
    n = nv.n
    u = point["u"]
    if u is None:
        u = np.zeros(n) if nv.ranges["u"] is None else nv.ranges["u"].mean(axis=1)
    q, qd, uu = (np.asarray(x, float).reshape(n, 1) for x in (point["q"], point["qd"], u))
    t = np.array([point["t"]])
    f, B, d_true = (np.asarray(x)[..., 0] for x in nv.plant(t, q, qd))
    f_hat, B_hat = (np.asarray(x)[..., 0] for x in nv.model(q, qd))
    dF_dqd = np.asarray(nv.jacobians(q, qd, uu)[1])[..., 0]
    c2, D = (np.broadcast_to(np.asarray(x, float), (n,)) for x in (c2, D))
    d = f + B @ u + d_true - (f_hat + B_hat @ u)
    A = np.diag(c2) + dF_dqd - B_hat * D[None, :]
    out = {"u": u, "d": d, "C2 + J2": A, "w = (C2 + J2)·d": A @ d}
    if n == 1:
        return out | {"b/b̂": B[0, 0] / B_hat[0, 0], "b̂": B_hat[0, 0]}
    with np.errstate(all="ignore"):
        M, M_hat = np.linalg.inv(B), np.linalg.inv(B_hat)
        out |= {"min Re λ(B·B̂⁻¹)": float(np.linalg.eigvals(B @ M_hat).real.min()), "cond₂(B̂)": float(np.linalg.cond(B_hat))}
        if np.allclose(M, M.T, rtol=1e-9, atol=1e-12) and np.allclose(M_hat, M_hat.T, rtol=1e-9, atol=1e-12):
            out |= {"λ_min(M)": float(np.linalg.eigvalsh(0.5 * (M + M.T))[0]),
                    "λ_min(M̂)": float(np.linalg.eigvalsh(0.5 * (M_hat + M_hat.T))[0])}
        out["λ_min(B̂ᵀB̂)"] = float(np.linalg.eigvalsh(B_hat.T @ B_hat)[0])
    return out


def inside(spec, point):
    """The coordinates of ``point`` outside the operating range (names), [] when inside."""
    nv = view(spec)
    out = []
    for key in ("q", "qd", "u"):
        v, r = point.get(key), nv.ranges.get(key)
        if v is None or r is None:
            continue
        out += [f"{key}[{i + 1}]" for i in range(nv.n) if not r[i, 0] <= v[i] <= r[i, 1]]
    return out


def lines(spec, point, c2, D, k):
    """The text ``psmc check --at`` prints."""
    def show(v):
        a = np.asarray(v, float)
        return f"{float(a):.10g}" if a.ndim == 0 else "[" + ", ".join(show(x) for x in a) + "]"
    outside = inside(spec, point)
    head = "at " + ", ".join(f"{k_} = {show(point[k_])}" for k_ in KEYS if point.get(k_) is not None)
    found = quantities(spec, point, c2, D)
    rows = [head + ("" if not outside else f" (outside the operating range: {', '.join(outside)})")]
    rows += [f"  {name:22s} {show(value)}" for name, value in found.items()]
    rows.append(f"  {'k':22s} {show(np.broadcast_to(np.asarray(k, float), (spec.n,)))}")
    return rows
