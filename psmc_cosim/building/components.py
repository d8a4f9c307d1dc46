"""The component declarations as Python objects, and components by name: the public face of
declared.py (Variable, Experiment, Component), sizing.py (sized, MAX_DOF) and registry.py
(`load` and `register` on the registry every part of psmc shares, registry.DEFAULT).
"""
from __future__ import annotations

from .declared import COMPONENTS, FMUS_DIR, Component, Experiment, SourceText, Variable, format_number
from .registry import DEFAULT, Registry
from .sizing import MAX_DOF, check_dof, sized

__all__ = ["COMPONENTS", "DEFAULT", "FMUS_DIR", "MAX_DOF", "Component", "Experiment", "Registry", "SourceText", "Variable",
           "check_dof", "format_number", "load", "register", "sized"]

load = DEFAULT.load
register = DEFAULT.register
