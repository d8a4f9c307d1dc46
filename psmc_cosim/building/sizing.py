"""A component sized to n degrees of freedom: every ``dims`` variable of its declaration
becomes n (vector) or n x n (matrix, row-major) element variables ``q[i]`` / ``J[i,j]``,
with consecutive value references in declaration order and each element's own start, min
and max where the declaration lists them. A scalar, and every variable at n = 1, stays one
variable. The model memory grows by ``memory_per_dof`` doubles per coordinate beyond the
first; a sized component's instantiation token is made from its declaration, memory and n.
"""
from __future__ import annotations

import hashlib
import itertools
import uuid
from dataclasses import replace

from ..errors import ParameterError
from .declared import Component

MAX_DOF = 12  # the largest n a component can be sized to


def _element_values(v, flat, count):
    """{start, min, max} of element ``flat`` (0-based) of a dims variable with ``count`` elements."""
    values = {}
    for key, xs in v.per_element:
        if len(xs) not in (1, count):
            raise ParameterError(f"{v.base}: {key} has {len(xs)} values, expected a scalar or {count} "
                                 f"(one per element)")
        values[key] = xs[flat] if len(xs) == count else xs[0]
    return values


def _elements(v, n):
    """(name, index, dims) of each element of declared variable ``v`` at size ``n``, row-major;
    a scalar (or any variable at n = 1) is its own one element."""
    if not v.shape or n == 1:
        return [(v.base, (), ())]
    dims = (n,) * len(v.shape)
    return [(f"{v.base}[{','.join(map(str, idx))}]", idx, dims)
            for idx in itertools.product(*(range(1, k + 1) for k in dims))]


def expand(declaration, n):
    """The variables of a declaration sized to ``n``: one per element, value references
    consecutive in declaration order (time keeps 0); an element depends on every element of
    each variable its declaration depends on."""
    layout = [(v, _elements(v, n)) for v in declaration]
    names = {v.base: [name for name, _, _ in els] for v, els in layout}
    out = []
    for v, els in layout:
        depends = tuple(e for d in v.depends for e in names.get(d, [d]))
        for flat, (name, index, dims) in enumerate(els):
            out.append(replace(v, name=name, vr=len(out), index=index, dims=dims, depends=depends,
                               **_element_values(v, flat, len(els))))
    return tuple(out)


def sized_name(family, n):
    """The name of component ``family`` sized to n: the family's own name for n = 1 (the component
    itself), f"{family}{n}" for more (e.g. "Reference2")."""
    return family if n == 1 else f"{family}{n}"


def check_dof(n):
    """``n`` as a number of degrees of freedom, or ParameterError naming the allowed range."""
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_DOF:
        raise ParameterError(f"n (degrees of freedom) must be an integer in 1..{MAX_DOF}, got {n!r}")
    return n


def sized(component: Component, n: int, name: str | None = None) -> Component:
    """``component``'s declaration sized to ``n`` degrees of freedom: every dims variable an
    array of n (vector) or n x n (matrix) elements, named ``q[i]`` / ``J[i,j]``. Its name is
    ``name``, else the n = 1 name for n = 1 and f"{name}{n}" otherwise (e.g. "Reference2").
    For n = 1 and no name, the n = 1 component itself. Works on generated components too:
    their variables (with ``shape`` and ``per_element`` set) are the declaration."""
    check_dof(n)
    family = component.family or component.name
    declaration = component.declaration or component.variables
    if n == component.n and name in (None, component.name):
        return component
    memory = component.memory - (component.n - 1) * component.memory_per_dof + (n - 1) * component.memory_per_dof
    unsized = component.family_token or component.token
    digest = hashlib.sha256(repr((declaration, memory)).encode()).hexdigest()
    token = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"psmc-cosim/{unsized}/n={n}/{digest}")) + "}"
    # a sized component keeps its family (name, token and declaration); at n = 1 it is the family's own component
    own = dict(family=family, family_token=unsized, token=token, declaration=declaration)
    if n == 1:
        own = dict(family="", family_token="", token=unsized, declaration=())
    return replace(component, name=name or sized_name(family, n), n=n, memory=memory, variables=expand(declaration, n), **own)
