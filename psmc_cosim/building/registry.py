"""Components by name: the built-in ones (``fmus/<Name>/component.toml``, read once), each sized
to n on demand ("Reference2" is the Reference sized to 2), and the generated ones a caller adds
(a plant spec's, plants.generate). A Registry holds the generated ones; DEFAULT is the one every
part of psmc loads from (the System, the master, the build, the export), and plants.generate adds
a spec's components to the registry it is given.
"""
from __future__ import annotations

import re
from functools import cache

from ..errors import ParameterError, PsmcError
from .declaration import parse
from .declared import COMPONENTS, FMUS_DIR, Component
from .sizing import MAX_DOF, check_dof, sized

SIZED_NAME = re.compile(r"(?P<family>[A-Za-z_]\w*?)(?P<n>[1-9][0-9]*)")


@cache
def builtin(name: str) -> Component:
    """The built-in component ``name`` (one of COMPONENTS) at n = 1."""
    if name not in COMPONENTS:
        raise ParameterError(f"unknown component {name!r}; known: {', '.join(COMPONENTS)}")
    path = FMUS_DIR / name / "component.toml"
    if not path.is_file():
        raise PsmcError(f"the FMU sources are missing: no {path} (reinstall psmc-cosim)")
    return parse(path)


@cache
def builtin_sized(name: str, n: int) -> Component:
    return sized(builtin(name), n)


class Registry:
    """The generated components known by name, beside the built-ins."""

    def __init__(self):
        self.generated = {}

    def register(self, component: Component) -> None:
        """Make a generated component (a plant spec's) known to `load` by its name."""
        m = SIZED_NAME.fullmatch(component.name)
        if component.name in COMPONENTS or (m and m["family"] in COMPONENTS):
            raise ParameterError(f"{component.name!r} is the name of a built-in component (or of one sized to n)")
        self.generated[component.name] = component

    def load(self, name: str, n: int | None = None) -> Component:
        """The declaration of component ``name``: a registered (generated) one, or one of COMPONENTS,
        sized to ``n`` degrees of freedom (1..MAX_DOF; None: as registered, a built-in at n = 1).
        A built-in's sized name ("Reference2") loads as load("Reference", n=2)."""
        if n is not None:
            check_dof(n)
        if name in self.generated:
            component = self.generated[name]
        elif name in COMPONENTS:
            return builtin_sized(name, n or 1)
        else:
            component = self._sized_name(name)
        return component if n is None else sized(component, n)

    def _sized_name(self, name):
        m = SIZED_NAME.fullmatch(name)
        if m and m["family"] in COMPONENTS:
            k = int(m["n"])
            if not 2 <= k <= MAX_DOF:
                raise ParameterError(f"component {name!r}: {m['family']} sizes to n in 2..{MAX_DOF} "
                                     f"(\"{m['family']}2\" ... \"{m['family']}{MAX_DOF}\"), got n = {k}")
            return builtin_sized(m["family"], k)
        known = ", ".join((*COMPONENTS, *self.generated))
        raise ParameterError(f"unknown component {name!r}; known: {known}")


DEFAULT = Registry()
