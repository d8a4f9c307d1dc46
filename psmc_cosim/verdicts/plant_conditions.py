r"""The conditions a plant spec adds to ``psmc check``, evaluated over its operating range.

For n coordinates, $\ddot q = f + B u + d$ (the plant) and $\ddot q = \hat f + \hat B u$ (the model), $x_1 = q$,
$x_2 = \dot q$, $\hat f_1 = \hat f + \hat B f_{PD}$ and the working surface (Concepts: Several degrees of freedom):

* the sign check: every eigenvalue of $B \hat B^{-1}$ has a positive real part on the range and t in
  $[0, T]$ ($n = 1$: $b/\hat b > 0$; else in some direction u pushes the plant against where the model
  says it goes: the coupling feeds back positively);
* $\hat B$ nonsingular on the range with $\det \hat B$ of one sign ($n = 1$: $\hat b$ bounded away from 0 with one
  sign; the law (12) solves with $J_4 = \partial \hat f_1 / \partial x_4 = \hat B D$);
* $J_4 = \hat B D$ invertible: its smallest singular value $\min \sigma(\hat B D) > 0$
  ($n = 1$: $\min \lvert \hat b \rvert D$);
* $\hat B$ well conditioned: $\operatorname{cond}_2(\hat B) \le$ COND_LIMIT $= 10^8$ over the range. The law solves
  $J_4 X = \operatorname{diag}(m_p)$ at each step; an LU's relative error is about $\operatorname{cond} \cdot \varepsilon$,
  so $10^8$ keeps it below about $2 \cdot 10^{-8}$ ($\varepsilon = 2.2 \cdot 10^{-16}$), seven correct digits of
  $f_{SMC}$, whereas the verdicts resolve effects down to $10^{-9}$ m (the proxy-mass claim): past $10^8$ the
  solve's rounding is no longer negligible beside them. ($n = 1$: $\mathrm{cond} = 1$ identically, the row is left out: `keys`.)
* reaching, per coordinate i: $\dot s = -k \circ \operatorname{sgn} s - \lambda \circ s + (C_2 + J_2) d$ with
  $J_2 = \partial \hat f_1 / \partial x_2 = \partial F / \partial \dot q - \hat B D$ ($F = \hat f + \hat B u$,
  u over operating_range.u) and the model error
  $d = \ddot q - \hat f_1 = (f - \hat f) + (B - \hat B) u + d_{true}$, so $s_i$ reaches 0 where
  $k_i > \sum_j \sup \lvert (C_2 + J_2)_{ij} \rvert \sup \lvert d_j \rvert$
  ($n = 1$: $k > \sup \lvert g \rvert \sup \lvert d \rvert$), suprema over q, $\dot q$ in the
  range, u in operating_range.u and t in $[0, T]$; with ``[operating_range] switching`` (a robot's) u over
  $U + \hat M(q) Z$, $\lvert z_l \rvert \le h k_l$: $\sup_z \lvert d_j \rvert$ adds `switching_set.sampled_reach` at each sample;
* sampling: $h \le D_i / P_i$ for every coordinate.

Gains are scalars (every coordinate) or (n,) arrays. Each check returns one `PlantCheck`
(``coordinates`` holds the per-coordinate rows of several coordinates); `evaluate_all` runs them all.
Every check is written once, for n coordinates; what it is called for one coordinate and for
several is `NAMES` and `QUANTITIES` (`name`, `quantity`), shared with the proofs of `proved`.
They hold on a run only while it stays in the range: `premises` verifies that on one run.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from typing import TYPE_CHECKING

import numpy as np

from ..analysis.conditions import sampling_condition
from ..plants.numeric import samples, view
from ..plants.symbols import listed, wording

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from ..plants.spec import PlantSpec

GRID = 41
HORIZON = 10.0     # [s] of t over which f, B, d are sampled
COND_LIMIT = 1e8   # largest cond₂(B̂) accepted (see the module docstring)
KEYS = ("sign", "b_hat", "dfhat1_dx4", "conditioning", "reaching", "sampling")
"""The conditions' keys, in the order `evaluate_all` and `proved.prove_all` return them (`keys`)."""
# The conditions' names by key (a proof's own name under "<key> proved"): (one coordinate, several), or one text for both.
NAMES = {
    "sign": ("b and b̂ of one sign: b/b̂ > 0", "B·B̂⁻¹ with eigenvalues of positive real part"),
    "b_hat": ("b̂ bounded away from 0 on the operating range", "det B̂ bounded away from 0 on the operating range"),
    "b_hat proved": ("b̂ bounded away from 0 on the operating range", "B̂ nonsingular on the operating range: λ_min(B̂ᵀB̂) > 0"),
    "dfhat1_dx4": ("∂f̂1/∂x4 = b̂·D invertible", "∂f̂1/∂x4 = B̂·D invertible"),
    "dfhat1_dx4 proved": "∂f̂1/∂x4 = B̂·D invertible",
    "conditioning": "B̂ well conditioned: cond(B̂) <= {limit:g}",
    "reaching": ("reaching: k > sup|g|·sup|d|", "reaching: k_i > Σ_j sup|(C2 + J2)_ij|·sup|d_j|"),
    "reaching proved": ("reaching: k > W = sup|(c2 + J2)·d|", "reaching: k_i > W_i = sup|((C2 + J2)·d)_i|"),
    "sampling": ("sampling: h <= D/P", "sampling: h <= D_i/P_i"),
}
# The quantity each condition bounds, by key as NAMES: (one coordinate, several).
QUANTITIES = {
    "sign": ("b/b̂", "Re λ(B·B̂⁻¹)"), "sign proved": ("b/b̂", "min Re λ(B·B̂⁻¹)"), "b_hat": ("b̂", "det B̂"),
    "dfhat1_dx4": ("|b̂·D|", "σ_min(B̂·D)"), "reaching proved": ("W/k", "max_i W_i/k_i"), "sampling": ("D/P", "D_i/P_i"),
}


def keys(n, drop=()):
    """The keys of KEYS a spec of n coordinates has (but ``drop``): cond₂ of a 1 x 1 B̂ is 1, so the
    conditioning row is left out for one coordinate."""
    return tuple(k for k in KEYS if k not in drop and (k != "conditioning" or n > 1))


def name(key, n, **values):
    """The name of condition ``key`` (a NAMES key) for n coordinates (``values`` fill in a limit)."""
    text = NAMES[key]
    return (text if isinstance(text, str) else wording(n, *text)).format(**values)


def quantity(key, n):
    """The quantity condition ``key`` bounds (a QUANTITIES key), for n coordinates."""
    return wording(n, *QUANTITIES[key])


def coordinate_rows(n, rows):
    """A check's per-coordinate rows as `PlantCheck.coordinates` keeps them: none for one coordinate
    (its check is the row), else ``rows``."""
    return wording(n, (), tuple(rows))


@dataclass(frozen=True)
class PlantCheck:
    """One condition or premise checked on a plant spec: its name, whether it holds (None: not checked), the number
    measured, a detail text, and where it applies (key, first failure time, per-coordinate rows, proof status, point)."""
    name: str
    """The condition's printed name (`name`)."""
    holds: bool | None
    """Whether it holds; None: not checked (what is missing is in ``detail``)."""
    value: float | None
    """The number measured (the worst over the range), or None."""
    detail: str
    """A one-line text: the range measured, or where it fails."""
    key: str = ""
    """Short id: the condition's (`KEYS`, premises.CONDITION_PREMISES) or the premise's."""
    at: float | None = None
    """A premise: the time [s] it first failed (None: it held, or no time known)."""
    coordinates: tuple = ()
    """Several coordinates: ({"coordinate", "holds", "value"}, ...) per coordinate; () for one."""
    status: str | None = None
    """A proved condition (verdicts.proved): "proved", "fails" or "not proved"; None otherwise."""
    point: dict | None = None
    """Where it fails: {"q": [...], "qd": [...], "u": [...], "t": ...} (status "fails")."""

    def to_dict(self) -> dict:
        """As JSON allows: a non-finite value (an infinite bound B, say) is null; the detail names it.

        Returns:
            The fields as a JSON-ready dict (``status`` and ``point`` only for a proved condition,
            ``coordinates`` only for several coordinates).
        """
        data = {"name": self.name, "key": self.key, "holds": self.holds, "value": _finite(self.value),
                "detail": self.detail, "at": _finite(self.at)}
        if self.status is not None:
            data |= {"status": self.status, "point": self.point}
        if self.coordinates:
            data["coordinates"] = [c | {"value": _finite(c["value"])} for c in self.coordinates]
        return data


def _finite(x):
    return x if x is None or math.isfinite(x) else None


def _where(nv, pts, i, with_t=True):
    """The sample point ``i`` (an index into the points' shape) as text."""
    def vec(x):
        return listed([f"{x[j][i]:g}" for j in range(nv.n)])
    return f"q = {vec(pts['q'])}, qd = {vec(pts['qd'])}" + (f", t = {pts['t'][i]:g} s" if with_t else "")


def _right_divide(B, B_hat):
    """B·B̂⁻¹ at every point, (n, n, *shape): for n = 1 the quotient b/b̂ itself."""
    if B.shape[0] == 1:
        return B / B_hat
    Bs, Hs = np.moveaxis(B, (0, 1), (-2, -1)), np.moveaxis(B_hat, (0, 1), (-2, -1))
    X = np.swapaxes(np.linalg.solve(np.swapaxes(Hs, -1, -2), np.swapaxes(Bs, -1, -2)), -1, -2)
    return np.moveaxis(X, (-2, -1), (0, 1))


def _real_eigenvalues(M):
    """(min, max) over the eigenvalues' real parts at each point, each of shape ``shape``."""
    if M.shape[0] == 1:
        return M[0, 0], M[0, 0]
    re = np.linalg.eigvals(np.moveaxis(M, (0, 1), (-2, -1))).real
    return re.min(axis=-1), re.max(axis=-1)


def same_sign(spec: PlantSpec, horizon: float = HORIZON) -> PlantCheck:
    r"""Every eigenvalue of $B \hat B^{-1}$ with positive real part on the range, t in [0, horizon].

    For one coordinate: $b / \hat b > 0$. The range of $b/\hat b$ (of $\operatorname{Re} \lambda$) is the detail.

    Args:
        spec: The plant spec (its model, plant and operating range).
        horizon: The span [s] of t sampled where the plant depends on time.

    Returns:
        The "sign" check; its value is the least real part found.
    """
    nv = view(spec)
    pts = samples(nv, horizon, t_points=GRID)
    _, B, _ = nv.plant(pts["t"], pts["q"], pts["qd"])
    low, high = _real_eigenvalues(_right_divide(B, nv.model(pts["q"], pts["qd"])[1]))
    lo, hi = float(np.min(low)), float(np.max(high))
    what, title = quantity("sign", nv.n), name("sign", nv.n)
    if lo > 0:
        return PlantCheck(title, True, lo, f"{what} in [{lo:.4g}, {hi:.4g}] over the range and t in [0, {horizon:g}] s",
                          "sign")
    i = np.unravel_index(np.argmin(low), low.shape)
    return PlantCheck(title, False, lo, f"{what} in [{lo:.4g}, {hi:.4g}]: the sign differs ({what} = {lo:.4g} at "
                                       f"{_where(nv, pts, i)}): the loop feeds back positively", "sign")


def _model_on_range(spec, D=None):
    nv = view(spec)
    pts = samples(nv, HORIZON, with_t=False)
    B_hat = nv.model(pts["q"], pts["qd"])[1]
    if D is not None:
        B_hat = B_hat * np.reshape(np.broadcast_to(np.asarray(D, float), (nv.n,)), (1, nv.n) + (1,) * (B_hat.ndim - 2))
    return nv, pts, B_hat


def _det(M):
    return M[0, 0] if M.shape[0] == 1 else np.linalg.det(np.moveaxis(M, (0, 1), (-2, -1)))


def _smallest_singular(M):
    if M.shape[0] == 1:
        return np.abs(M[0, 0])
    return np.linalg.svd(np.moveaxis(M, (0, 1), (-2, -1)), compute_uv=False)[..., -1]


def b_hat_away_from_zero(spec: PlantSpec) -> PlantCheck:
    r"""$\det \hat B$ (one coordinate: $\hat b$) of one strict sign on the range.

    Args:
        spec: The plant spec (its model and operating range).

    Returns:
        The "b_hat" check; its value is $\min \lvert \det \hat B \rvert$.
    """
    nv, _, B_hat = _model_on_range(spec)
    b = _det(B_hat)
    low = float(np.min(np.abs(b)))
    one_sign = bool(np.all(b > 0) or np.all(b < 0))
    what = quantity("b_hat", nv.n)
    return PlantCheck(name("b_hat", nv.n), one_sign, low,
                      f"min |{what}| = {low:.4g}, sign {'+' if np.all(b > 0) else '-' if np.all(b < 0) else 'changes'}",
                      "b_hat")


def dfhat1_dx4_invertible(spec: PlantSpec, D: ArrayLike) -> PlantCheck:
    r"""$J_4 = \hat B D$ invertible on the range: $\min \sigma_{\min}(\hat B D) > 0$.

    For one coordinate: $\min \lvert \hat b \rvert D > 0$.

    Args:
        spec: The plant spec (its model and operating range).
        D: The PD coupling's damping, a scalar or an (n,) array.

    Returns:
        The "dfhat1_dx4" check; its value is the least singular value found.
    """
    nv, _, J4 = _model_on_range(spec, D)
    low = float(np.min(_smallest_singular(J4)))
    D = np.broadcast_to(np.asarray(D, float), (nv.n,))
    return PlantCheck(name("dfhat1_dx4", nv.n), low > 0, low,
                      f"min {quantity('dfhat1_dx4', nv.n)} = {low:.4g}" + wording(nv.n, f" (D = {D[0]:g})", ""), "dfhat1_dx4")


def conditioning(spec: PlantSpec, limit: float = COND_LIMIT) -> PlantCheck:
    r"""$\operatorname{cond}_2(\hat B) \le$ limit over the range (several coordinates only, `keys`).

    The module docstring says why the limit.

    Args:
        spec: The plant spec (its model and operating range).
        limit: The largest condition number accepted.

    Returns:
        The "conditioning" check; its value is the largest condition number found.
    """
    nv, pts, B_hat = _model_on_range(spec)
    with np.errstate(all="ignore"):
        cond = np.linalg.cond(np.moveaxis(B_hat, (0, 1), (-2, -1)))
    cond = np.where(np.isfinite(cond), cond, math.inf)
    worst = float(np.max(cond))
    i = np.unravel_index(np.argmax(cond), cond.shape)
    holds = worst <= limit
    return PlantCheck(name("conditioning", nv.n, limit=limit), holds, worst,
                      f"max cond₂(B̂) = {worst:.4g} at {_where(nv, pts, i, with_t=False)}"
                      + ("" if holds else f": above {limit:g}, the LU solve of the law loses more than 8 of its 16 digits"),
                      "conditioning")


def _sup_abs_rows(x):
    """sup |x_i| over the points, per row (x of shape (n, *shape))."""
    return np.max(np.abs(x).reshape(x.shape[0], -1), axis=1)


def _matvec(M, v):
    """M·v at every point: M (n, n, *shape), v (n, *shape)."""
    return np.einsum("ij...,j...->i...", M, v)


def reaching(spec: PlantSpec, c2: ArrayLike, k: ArrayLike, D: ArrayLike, horizon: float = HORIZON,
             step: float | None = None) -> PlantCheck:
    r"""Per coordinate i: $k_i > \sum_j \sup \lvert (C_2 + J_2)_{ij} \rvert \sup \lvert d_j \rvert$.

    For one coordinate: $k > \sup |g| \sup |d|$. Not checked (holds None) without an operating_range.u.
    The samples' $(q, \dot q, u)$ are those of the operating range's box, slices or not. With ``[operating_range]
    switching`` u is $v + \hat M(q) z$, v a sample of the u box and $\lvert z_l \rvert \le h k_l$: each sample's $\lvert d_j \rvert$
    is its worst over z (`switching_set.sampled_reach`; $J_2$ of a robot does not depend on u).

    Args:
        spec: The plant spec (its model, plant and operating range).
        c2: The surface's c2, a scalar or an (n,) array.
        k: The switching gain, a scalar or an (n,) array.
        D: The PD coupling's damping, a scalar or an (n,) array.
        horizon: The span [s] of t sampled where the plant depends on time.
        step: The controller's step h [s] of the switching set; required with ``switching`` (unused without).

    Returns:
        The "reaching" check; its value is the worst coordinate's needed k.

    Raises:
        ValueError: A spec with ``switching`` and no step $h > 0$.
    """
    nv = view(spec)
    title = name("reaching", nv.n)
    if nv.ranges["u"] is None:
        return PlantCheck(title, None, None, "not checked: the spec gives no operating_range.u to bound the input over",
                          "reaching")
    n = nv.n
    c2, k, D = (np.broadcast_to(np.asarray(x, float), (n,)) for x in (c2, k, D))
    pts = samples(nv, horizon, with_u=True)
    q, qd, t, u = pts["q"], pts["qd"], pts["t"], pts["u"]
    f_hat, B_hat = nv.model(q, qd)
    dF_dqd = nv.jacobians(q, qd, u)[1]
    col = (slice(None),) * 2 + (None,) * (B_hat.ndim - 2)
    g = np.eye(n)[col] * c2[:, None][col] + dF_dqd - B_hat * D[None, :][col]       # C2 + J2
    f, B, d_true = nv.plant(t, q, qd)
    d = f + _matvec(B, u) + d_true - (f_hat + _matvec(B_hat, u))
    sup_g = np.max(np.abs(g).reshape(n, n, -1), axis=2)
    hk = None
    if getattr(spec, "switching", False):
        from .switching_set import sampled_reach, sampled_step    # here: the intervals stay out of a check without it
        hk = sampled_step(k, step)
        d = np.abs(d) + sampled_reach(B, B_hat, hk)
    sup_d = _sup_abs_rows(d)
    need = (sup_g * sup_d[None, :]).sum(axis=1)
    holds = k > need
    rows = ({"coordinate": nv.coordinates[i], "holds": bool(holds[i]), "value": float(need[i])} for i in range(n))
    worst = int(np.argmin(k - need))
    sums = "; ".join(f"{nv.label(i)}: Σ_j sup|(C2+J2)_ij|·sup|d_j| = {need[i]:.4g} vs k = {k[i]:g}"
                     f"{'' if holds[i] else ' FAILS'}" for i in range(n)) + f" (sup|d| = [{', '.join(f'{x:.4g}' for x in sup_d)}])"
    product = f"sup|g| = {sup_g[0, 0]:.4g}, sup|d| = {sup_d[0]:.4g}, product {need[0]:.4g}, k = {k[0]:g}"
    over = "" if hk is None else f" [u over U + M̂(q)·Z, |z_j| <= h·k_j (h = {float(step):g} s)]"
    return PlantCheck(title, bool(np.all(holds)), float(need[worst]), wording(n, product, sums) + over, "reaching",
                      coordinates=coordinate_rows(n, rows))


def sampling(step: float, P: ArrayLike, D: ArrayLike) -> PlantCheck:
    r"""$h \le D_i / P_i$ for every coordinate (one coordinate: $h \le D/P$).

    Args:
        step: The sampling step h [s].
        P: The PD coupling's stiffness, a scalar or an (n,) array.
        D: The PD coupling's damping, a scalar or an (n,) array.

    Returns:
        The "sampling" check; its value is h.
    """
    P, D = np.atleast_1d(np.asarray(P, float)), np.atleast_1d(np.asarray(D, float))
    P, D = np.broadcast_arrays(P, D)
    found = [sampling_condition(step, float(p), float(d)) for p, d in zip(P, D)]
    n = len(found)
    return PlantCheck(name("sampling", n), all(s.holds for s in found), float(step),
                      f"h = {step:g}, {quantity('sampling', n)} = {listed([f'{s.limit:.4g}' for s in found])}", "sampling")


def evaluate_all(spec: PlantSpec, *, c2: ArrayLike, k: ArrayLike, D: ArrayLike, P: ArrayLike, step: float,
                 horizon: float = HORIZON) -> list[PlantCheck]:
    """Every plant condition for the gains given (the PSMC FMU's when the CLI has none).

    Args:
        spec: The plant spec.
        c2: The surface's c2, a scalar or an (n,) array.
        k: The switching gain, a scalar or an (n,) array.
        D: The PD coupling's damping, a scalar or an (n,) array.
        P: The PD coupling's stiffness, a scalar or an (n,) array.
        step: The sampling step h [s].
        horizon: The span [s] of t sampled where the plant depends on time.

    Returns:
        One check per key of `keys` (spec.n), in that order.
    """
    checks = {"sign": lambda: same_sign(spec, horizon), "b_hat": lambda: b_hat_away_from_zero(spec),
              "dfhat1_dx4": lambda: dfhat1_dx4_invertible(spec, D), "conditioning": lambda: conditioning(spec),
              "reaching": lambda: reaching(spec, c2, k, D, horizon, step), "sampling": lambda: sampling(step, P, D)}
    return [checks[key]() for key in keys(spec.n)]


def format_lines(checks: list[PlantCheck]) -> list[str]:
    """One printed line per check: its status (holds, FAILS, not checked; proved, NOT PROVED), its name and detail.

    Args:
        checks: The checks, as `evaluate_all` or `proved.prove_all` return them.

    Returns:
        The lines, indented by two spaces, without newlines.
    """
    mark = {True: "holds", False: "FAILS", None: "not checked"}
    status = {"proved": "proved", "fails": "FAILS", "not proved": "NOT PROVED"}
    return [f"  {status[c.status] if c.status else mark[c.holds]:12s} {c.name}: {c.detail}" for c in checks]
