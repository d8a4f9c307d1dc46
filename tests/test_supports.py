"""`verdicts.supports`: forms on the symbols they depend on compute the same coefficients as `verdicts.quadratic`'s
dense forms (the same floats), remainders equal to rounding (Σ|a|, Σ|q| summed over fewer zeros), and a replay on them
(the quadratic forms' own ops) gives the dense replay's enclosures."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from psmc_cosim.robots import recordings, urdf
from psmc_cosim.robots.tape import Ops, replay
from psmc_cosim.verdicts import quadratic, supports

ARM3 = Path(__file__).parent / "robots" / "arm3.urdf"


def scalar_forms(rng, k, d, supports_list):
    """Dense scalar forms (K,) with nonzero coefficients only on the given symbol sets."""
    out = []
    for used in supports_list:
        a, q = np.zeros((k, d)), np.zeros((k, d, d))
        used = np.array(used, int)
        a[:, used] = rng.normal(size=(k, len(used)))
        q[:, used[:, None], used[None, :]] = 0.1 * rng.normal(size=(k, len(used), len(used)))
        out.append(quadratic.Quadratic(rng.normal(size=k), a, 1e-6 * rng.random(k), q))
    return out


def leave(x):
    return quadratic.QUADRATIC_OPS.leave(x)


@pytest.mark.parametrize("op", ["add", "sub", "mul", "sin", "cos", "scale", "rsub"])
def test_sparse_operations_give_the_dense_coefficients(op):
    """Operands on the symbols {1, 4}, {4, 6, 7} and {} of 9 (K = 5): every coefficient of the result on the union
    equals the dense form's bitwise, the symbols outside it are zero, and r agrees to 1e-14."""
    rng = np.random.default_rng(3)
    x, y, z = scalar_forms(rng, 5, 9, [(1, 4), (4, 6, 7), ()])
    sx, sy, sz = (supports.enter(v) for v in (x, y, z))
    assert sx.support == (1, 4) and sy.support == (4, 6, 7) and sz.support == ()
    with quadratic.quiet():
        dense, sparse = {
            "add": (x + y, sx + sy), "sub": (y - x, sy - sx), "mul": (x * y, sx * sy),
            "sin": (quadratic.sin(x * y), quadratic.sin(sx * sy)),
            "cos": (quadratic.cos(z * x), quadratic.cos(sz * sx)), "scale": (x * 2.5 - 1.0, sx * 2.5 - 1.0),
            "rsub": (3.0 - y * z, 3.0 - sy * sz)}[op]
    back = leave(sparse)
    assert np.array_equal(back.c, dense.c) and np.array_equal(back.a, dense.a) and np.array_equal(back.q, dense.q)
    np.testing.assert_allclose(back.r, dense.r, rtol=1e-14, atol=0)


def test_a_replay_on_supports_equals_the_dense_replay():
    """arm3's model (M̂, f̂, ∂f̂/∂q̇) replayed over 4 boxes on sparse forms (QUADRATIC_OPS) and on dense ones (the same
    sin, cos without enter/leave): the same coefficients, remainders to 1e-12 relative."""
    chain = urdf.load(ARM3)
    rng = np.random.default_rng(1)
    lo = rng.uniform(-1.0, 1.0, (4, 6))
    hi = lo + 0.1
    where = quadratic.symbols(lo, hi)
    x = quadratic.inputs(lo, hi, range(6), where)
    names = [f"out->A[{a}]" for a in range(9)] + [f"out->f[{i}]" for i in range(3)] + [f"out->df_dx2[{a}]" for a in range(9)]
    program = recordings.plant_model(chain)
    with quadratic.quiet():
        sparse = replay(program, recordings.inputs(x1=x[:3], x2=x[3:]), quadratic.QUADRATIC_OPS, names)
        dense = replay(program, recordings.inputs(x1=x[:3], x2=x[3:]), Ops(sin=quadratic.sin, cos=quadratic.cos), names)
    for name in names:
        s, t = sparse[name], dense[name]
        if not isinstance(t, quadratic.Quadratic):          # a recorded constant (a float) either way
            assert s == t
            continue
        assert isinstance(s, quadratic.Quadratic)
        assert np.array_equal(s.c, t.c) and np.array_equal(s.a, t.a) and np.array_equal(s.q, t.q), name
        np.testing.assert_allclose(s.r, t.r, rtol=1e-12, atol=0)


def test_forms_over_different_symbol_counts_are_refused():
    rng = np.random.default_rng(0)
    (x,), (y,) = scalar_forms(rng, 2, 4, [(1,)]), scalar_forms(rng, 2, 5, [(1,)])
    with pytest.raises(ValueError, match="4 and 5 symbols"):
        supports.enter(x) * supports.enter(y)


def test_enter_passes_floats_and_non_scalar_forms_through_unchanged():
    """Only a scalar form (c of shape (K,)) is made sparse: a float, and a form of shape (K, 2), come back as they are
    (the replay's constants, and forms the caller stacks)."""
    assert supports.enter(2.5) == 2.5
    rng = np.random.default_rng(1)
    vector = quadratic.Quadratic(rng.normal(size=(3, 2)), rng.normal(size=(3, 2, 4)), np.zeros((3, 2)))
    assert supports.enter(vector) is vector
    (scalar,) = scalar_forms(rng, 3, 4, [(0, 2)])
    sparse = supports.enter(scalar)
    assert isinstance(sparse, supports.Sparse) and sparse.support == (0, 2)
