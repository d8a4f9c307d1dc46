r"""The model's $\hat B$ over the box of $(q, \dot q)$ a premise run visited (its min..max of each coordinate, from
the Monitor's row): the $\hat b$ of the sampled bound $B$ on s (`premises.sampled_bound_premise`, the report's rows)."""
from __future__ import annotations

import numpy as np

from ..plants.numeric import box_points, view
from .gains import element_name


def visited_b_hat(spec, psmc, row, n):
    """|B̂| at the points of the box of (q, q̇) the run visited (its min..max of each), (n_c, n_c, points)."""
    nv = view(spec, psmc)
    lo = [(row[element_name("min_q", i, nv.n)], row[element_name("min_qd", i, nv.n)]) for i in range(nv.n)]
    hi = [(row[element_name("max_q", i, nv.n)], row[element_name("max_qd", i, nv.n)]) for i in range(nv.n)]
    q, qd = box_points(nv, np.array(lo), np.array(hi), n)
    return np.abs(nv.model(q, qd)[1]).reshape(nv.n, nv.n, -1)


def sup_b_hat(spec, psmc, row, n=21, i=0):
    """b̂_i = sup Σ_j |B̂_ij| of coordinate i over the box of (q, q̇) the run visited (its min..max
    of each; n = 1: sup |b̂|), the model at the PSMC's values."""
    return float(np.max(visited_b_hat(spec, psmc, row, n)[i].sum(axis=0)))


def b_hat_abs(spec, psmc, row, n=21):
    r"""$\bar B_{lj} = \sup \lvert \hat B_{lj} \rvert$ entry by entry over the box of `sup_b_hat`, (n, n): the
    coupled $W_i$ of several coordinates (`analysis.bounds.coupled_step_perturbation`), as the report's."""
    return visited_b_hat(spec, psmc, row, n).max(axis=2)
