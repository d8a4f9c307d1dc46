r"""Rigorous enclosures for the verdicts: interval arithmetic with outward rounding (numpy, many
boxes at once), sympy expressions and tapes evaluated over boxes (natural and mean-value form),
branch and bound for sup/inf with a witness, the affine-in-u supremum, and definiteness proofs.

Modules: `arith` (Interval, $+$ $-$ $\times$ $/$ ``**`` sqrt abs sign min max), `elementary` (sin cos exp log tanh
atan), `linalg` (matmul, matvec, inverse), `definite` ($\lambda_{\min}$/$\lambda_{\max}$/cond bounds, Lyapunov),
`expressions` (IntervalFunction), `forms` (mean_value, inverse_mean_value,
intersect), `jets` (forward-mode derivatives over boxes, the centred form of a composite:
``intervals.jets.centred``, and its second-order Taylor form ``intervals.jets.taylor_centred``), `taylor`
(second-order Jets: value, gradient and Hessian over boxes), `ops` (a namespace for tape replay), `problems` (objectives),
`bnb` (maximize, minimize, Bound, Verdict), `splits` (its split rules: sensitivity, overshoot, the per-box excess).
The names below are the public API.

For example, a proof that $\sup \lvert x \sin y + x^2 \rvert < 3.8$ on $[0.5, 1.5] \times [-1, 2]$ (the sup is 3.75):

```python
f = IntervalFunction(x * sympy.sin(y) + x**2, (x, y))          # sympy → interval function
b = maximize(abs_component(f, ()), [0.5, -1], [1.5, 2], budget=5, names=("x", "y"))
b.verdict(3.8).text        # 'proved: sup g ≤ 3.7500… < 3.8'; b.verdict(3.7) → 'fails at x = 1.5, y = 1.5708: …'
```

An uncertain parameter is one more coordinate of the box (split like the state), or a constant
given as an Interval (not split: enclosed, more loosely, as one interval).
"""
from . import jets, splits, taylor
from .arith import Interval, absolute, box, maximum, minimum, sign, sqrt, stack
from .bnb import clock, maximize, minimize
from .bound import Bound, Verdict
from .definite import (condition_upper, largest_eigenvalue_upper, least_eigenvalue_lower, least_eigenvalue_upper,
                       positive_stable_lower)
from .elementary import atan, cos, exp, log, power, sin, tanh
from .expressions import IntervalFunction, UnsupportedExpression
from .forms import intersect, inverse_mean_value, mean_value
from .linalg import inverse, matmul, matvec, transpose
from .ops import IntervalOps, ops
from .problems import AffineInU, abs_component, component, condition, least_eigenvalue, positive_stable

__all__ = [
    "AffineInU", "Bound", "Interval", "IntervalFunction", "IntervalOps", "UnsupportedExpression", "Verdict",
    "abs_component", "absolute", "atan", "box", "clock", "component", "condition", "condition_upper", "cos", "exp",
    "intersect", "inverse", "inverse_mean_value", "jets", "splits", "taylor",
    "largest_eigenvalue_upper", "least_eigenvalue", "least_eigenvalue_lower", "least_eigenvalue_upper",
    "log", "matmul", "matvec", "maximize", "maximum", "mean_value", "minimize", "minimum", "ops", "positive_stable",
    "positive_stable_lower", "power", "sign", "sin", "sqrt", "stack", "tanh", "transpose",
]
