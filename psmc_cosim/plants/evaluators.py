r"""The numeric API of a plant spec (contract section 5), lambdified once per spec.

Each side of a spec is in the uniform form $A \ddot q = f + B u + d$ (`spec.Form`; $A = I$ in the
general form). With its parameter values substituted, every entry of $A, f, B, d$ (the plant)
and of $\hat A, \hat f, \hat B$ and their partials in $q$ and $\dot q$ (the model) is turned into one numpy function
of $(t, q, \dot q)$ by sympy's ``lambdify``; an evaluation calls it and solves with $A$:

- the plant, $\ddot q = A^{-1} f + A^{-1} B u + A^{-1} d$: `Evaluators.plant` returns $(f, B, d)$, each times $A^{-1}$;
- the model, $F = \hat f_1 + \hat B_1 u$ with $\hat f_1 = \hat A^{-1} \hat f$, $\hat B_1 = \hat A^{-1} \hat B$:
  `Evaluators.model` returns $(\hat f_1, \hat B_1)$;
- its Jacobians: `Evaluators.jacobians` returns $(\partial F/\partial q, \partial F/\partial \dot q)$,
  $[i, j] = \partial F_i / \partial x_j$, from $\hat A F = \hat f + \hat B u$, for $x = q$ or $\dot q$
  ($\hat A$ depends on $q$ only):

$$\frac{\partial F}{\partial x_j} = \hat A^{-1} \left( \frac{\partial \hat f}{\partial x_j}
+ \frac{\partial \hat B}{\partial x_j} u - \frac{\partial \hat A}{\partial x_j} F \right).$$

Each entry is lambdified as `symbols.evaluate` does it (no cse), so that for $n = 1$ the numbers are
the scalar spec's expressions' bit for bit. The evaluators take arrays of shape (n,) (float64). The
derivatives of $\lvert x \rvert$, sgn, min and max are taken almost everywhere (`symbols.derivative`), as the generated C takes them.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import sympy

from .symbols import T, derivative, state_symbols

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from .spec import PlantSpec


def _entries(matrix):
    return list(matrix) if matrix is not None else []


class Evaluators:
    """The lambdified plant and model of one spec (built once, by `dynamics.Expressions.numeric`).

    Args:
        spec: The loaded plant spec, its parameter values substituted into every entry.
    """

    def __init__(self, spec: PlantSpec):
        self.n = n = spec.n
        qs, qds = state_symbols(n)
        plant, model = spec.forms["plant"], spec.forms["model"]
        pv, mv = spec.values("plant"), spec.values("model")
        self.plant_A, self.model_A = plant.A is not None, model.A is not None
        d = plant.d if plant.d is not None else sympy.zeros(n, 1)
        self._plant = self._lambdify((T, qs, qds), [_entries(plant.A), list(plant.f), list(plant.B), list(d)], pv)
        A_hat = model.A if model.A is not None else sympy.eye(n)
        parts = [list(A_hat), list(model.f), list(model.B)]
        for xs in (qs, qds):
            parts += [[derivative(e, x) for x in xs for e in A_hat],            # ∂Â/∂x_j, j major
                      [derivative(e, x) for e in model.f for x in xs],          # [i, j] = ∂f̂_i/∂x_j
                      [derivative(e, x) for x in xs for e in model.B]]          # ∂B̂/∂x_j, j major
        self._model = self._lambdify((qs, qds), parts, mv)

    @staticmethod
    def _lambdify(args, parts, values):
        """One numpy function returning the flat list of ``parts``' entries (values substituted)."""
        flat = [sympy.sympify(e).subs(values) for part in parts for e in part]
        fn = sympy.lambdify(args, flat, modules="numpy")
        sizes = np.cumsum([0] + [len(p) for p in parts])

        def call(*xs):
            with np.errstate(all="ignore"):
                out = np.array([float(v) for v in fn(*xs)], dtype=float)
            return [out[a:b] for a, b in zip(sizes[:-1], sizes[1:])]
        return call

    def _vectors(self, *xs):
        return [np.asarray(x, dtype=float).reshape(self.n) for x in xs]

    def plant(self, t: float, q: ArrayLike, qd: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""The plant at $(t, q, \dot q)$ as $\ddot q = f + B u + d$: returns $(f, B, d)$, each times $A^{-1}$ when the form has an A.

        Args:
            t: the time [s].
            q: the position, shape (n,).
            qd: the velocity $\dot q$, shape (n,).

        Returns:
            ``(f, B, d)``: arrays of shape (n,), (n, n) and (n,), with $\ddot q = f + B u + d$.
        """
        n = self.n
        q, qd = self._vectors(q, qd)
        A, f, B, d = self._plant(float(t), q, qd)
        B = B.reshape(n, n)
        if not self.plant_A:
            return f, B, d
        A = A.reshape(n, n)
        return np.linalg.solve(A, f), np.linalg.solve(A, B), np.linalg.solve(A, d)

    def _model_parts(self, q, qd):
        n = self.n
        A, f, B, dA_dq, df_dq, dB_dq, dA_dqd, df_dqd, dB_dqd = self._model(q, qd)
        return (A.reshape(n, n), f, B.reshape(n, n), dA_dq.reshape(n, n, n), df_dq.reshape(n, n),
                dB_dq.reshape(n, n, n), df_dqd.reshape(n, n), dB_dqd.reshape(n, n, n))

    def model(self, q: ArrayLike, qd: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        r"""The controller's model at $(q, \dot q)$, as $F = \hat f_1 + \hat B_1 u$.

        Args:
            q: The position, shape (n,).
            qd: The velocity $\dot q$, shape (n,).

        Returns:
            $(\hat f_1, \hat B_1) = (\hat A^{-1} \hat f, \hat A^{-1} \hat B)$, of shapes (n,) and (n, n).
        """
        q, qd = self._vectors(q, qd)
        A, f, B, *_ = self._model_parts(q, qd)
        if not self.model_A:
            return f, B
        return np.linalg.solve(A, f), np.linalg.solve(A, B)

    def jacobians(self, q: ArrayLike, qd: ArrayLike, u: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        r"""The partials of the model's $F = \hat f_1 + \hat B_1 u$ at $(q, \dot q, u)$.

        Args:
            q: The position, shape (n,).
            qd: The velocity $\dot q$, shape (n,).
            u: The control input, shape (n,).

        Returns:
            $(\partial F/\partial q, \partial F/\partial \dot q)$, each (n, n) with $[i, j] = \partial F_i/\partial x_j$.
        """
        q, qd, u = self._vectors(q, qd, u)
        A, f, B, dA_dq, df_dq, dB_dq, df_dqd, dB_dqd = self._model_parts(q, qd)
        rhs = f + B @ u
        F = np.linalg.solve(A, rhs) if self.model_A else rhs
        # column j: ∂f̂/∂x_j + ∂B̂/∂x_j·u − ∂Â/∂x_j·F  (dB[j] is the matrix ∂B̂/∂x_j)
        dq = df_dq + np.einsum("jik,k->ij", dB_dq, u) - np.einsum("jik,k->ij", dA_dq, F)
        dqd = df_dqd + np.einsum("jik,k->ij", dB_dqd, u)
        if self.model_A:
            dq, dqd = np.linalg.solve(A, dq), np.linalg.solve(A, dqd)
        return dq, dqd
