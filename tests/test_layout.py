"""The package's layout, as docs/reference/layout.md states it: each package imports only the packages
below it, no module imports a private name of another, no two modules import each other (directly or
round a circle), no module is over 400 lines and no function over 60.

The imports are read from the sources (ast), not by importing anything."""
import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1] / "psmc_cosim"

# What each package (or top-level module) may import from the others: docs/reference/layout.md.
BASE = {"errors", "specfile", "figures", "interactive", "__init__"}  # __init__: the version
ALLOWED = {
    "errors": set(), "specfile": {"errors"}, "figures": set(), "interactive": set(),
    "intervals": BASE, "analysis": BASE,
    "building": BASE,
    "cosim": BASE | {"building"},
    "robots": BASE,
    "plants": BASE | {"building", "cosim", "robots", "intervals"},
    "sweep": BASE | {"building", "cosim", "plants"},
    "verdicts": BASE | {"analysis", "building", "cosim", "plants", "sweep", "intervals", "robots"},
    "design": BASE | {"building", "plants", "robots", "verdicts", "intervals"},
    "report": BASE | {"analysis", "building", "cosim", "plants", "sweep", "verdicts"},
    "tune": BASE | {"analysis", "building", "cosim", "plants", "sweep", "verdicts"},
    "flatten": BASE, "crosscheck": BASE | {"building", "cosim"}, "export": BASE | {"building", "cosim", "crosscheck", "flatten"},
}


def modules():
    return sorted(p for p in ROOT.rglob("*.py"))


def dotted(path):
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path):
    """(line, absolute module, names) of every import of psmc_cosim in ``path``."""
    here = dotted(path).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module.startswith("psmc_cosim"):
                yield node.lineno, module, [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("psmc_cosim"):
                    yield node.lineno, a.name, []


def resolve(module, name):
    """The module an ``from module import name`` reads: ``module.name`` when that is a module."""
    candidate = f"{module}.{name}"
    rel = candidate.split(".")[1:]
    if (ROOT.joinpath(*rel).with_suffix(".py")).exists() or (ROOT.joinpath(*rel) / "__init__.py").exists():
        return candidate
    return module


def area(module):
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_each_package_imports_only_the_packages_below_it():
    found = []
    for path in modules():
        me = area(dotted(path))
        if me in ("cli", "__init__", "__main__"):
            continue
        for line, module, names in imports(path):
            targets = {area(resolve(module, n)) for n in names} if module == "psmc_cosim" else {area(module)}
            for target in targets - {me}:
                if target not in ALLOWED.get(me, set()):
                    found.append(f"{path.relative_to(ROOT.parent)}:{line}: {me} imports {target}")
    assert not found, "\n".join(found)


def test_no_module_imports_a_private_name_of_another():
    found = [f"{path.relative_to(ROOT.parent)}:{line}: {module} {name}"
             for path in modules() for line, module, names in imports(path)
             for name in names if name.startswith("_") and not name.startswith("__")]
    assert not found, "\n".join(found)


def graph():
    edges = {}
    for path in modules():
        me = dotted(path)
        edges[me] = {resolve(m, n) for _, m, names in imports(path) for n in (names or [""])} - {me}
        edges[me] = {e.rstrip(".") for e in edges[me]}
    return edges


def circles(edges):
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in edges:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                out.append(sorted(group))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def test_no_circle_of_imports():
    # a package's __init__ that re-exports its modules is no circle: leave the package faces out
    edges = {k: {w for w in v if not (ROOT.parent / w.replace(".", "/") / "__init__.py").exists()}
             for k, v in graph().items()}
    assert circles(edges) == []


def test_the_circle_finder_finds_a_circle():
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


@pytest.mark.parametrize("limit_module, limit_function", [(400, 60)])
def test_no_module_over_400_lines_and_no_function_over_60(limit_module, limit_function):
    found = []
    for path in modules():
        text = path.read_text(encoding="utf-8")
        if text.count("\n") > limit_module:
            found.append(f"{path.relative_to(ROOT.parent)}: {text.count(chr(10))} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                length = node.end_lineno - node.lineno + 1
                if length > limit_function:
                    found.append(f"{path.relative_to(ROOT.parent)}:{node.lineno}: {node.name} is {length} lines")
    assert not found, "\n".join(found)
