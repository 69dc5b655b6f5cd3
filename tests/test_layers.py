"""The package's layers: each subpackage imports only the layers below it, and no module
imports itself back in a circle (imports inside functions and under ``TYPE_CHECKING`` count).

From the top (docs/design.md): commands -> sweeps -> experiments -> snn -> {synapses,
learning} -> {array, devices} -> base.  Within a layer the subpackages do not import each
other, except that ``spice`` sits above ``array`` and ``array`` above ``devices``; ``synapses``
and ``learning`` share no import either way.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "xbar"

#: Each part of the package and its rank: a part imports only parts of lower rank.
RANKS = {
    "cli": 10,
    "commands": 9,
    "configref": 8,
    "sweeps": 7,
    "experiments": 6,
    "snn": 5,
    "synapses": 4,
    "learning": 4,
    "spice": 3,
    "array": 2,
    "devices": 1,
    "data": 0.5,
    # the base layer
    "compiled": 0,
    "errors": 0,
    "numba_cache": 0,
    "ranges": 0,
    "records": 0,
    "resources": 0,
    "schema": 0,
    "schemadoc": 0,
    "setaside": 0,
    "tomlread": 0,
    "tomlwrite": 0,
    "units": 0,
    "xoshiro": 0,
    "__init__": 0,
}
#: Pairs of one rank that may import each other in this direction only.
ALLOWED_SAME_RANK = {("array", "devices"), ("spice", "array")}
#: What the base layer may import of itself (the base modules, one job each).
BASE = {name for name, rank in RANKS.items() if rank == 0} - {"data"}


def _module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    """Every ``xbar`` module ``path`` imports, anywhere in the file (``from xbar.a import b``
    counts as ``xbar.a.b`` when ``xbar/a/b.py`` exists, else as ``xbar.a``)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    here = _module_name(path)
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "xbar"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")[: -node.level]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if module.split(".")[0] != "xbar":
                continue
            for alias in node.names:
                sub = f"{module}.{alias.name}"
                sub_path = PACKAGE.parent / Path(*sub.split("."))
                out.add(
                    sub if sub_path.with_suffix(".py").is_file() or sub_path.is_dir() else module
                )
    out.discard(here)
    return out


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _graph() -> dict[str, set[str]]:
    return {_module_name(p): _imports(p) for p in sorted(PACKAGE.rglob("*.py"))}


def test_every_part_has_a_rank():
    assert {_part(m) for m in _graph()} <= set(RANKS)


def test_no_part_imports_a_higher_or_a_sibling_part():
    bad = []
    for module, targets in _graph().items():
        a = _part(module)
        for target in sorted(targets):
            b = _part(target)
            if a == b or (a == "__init__" and b in BASE) or target == "xbar":
                continue
            if a in BASE and b in BASE:
                continue
            ra, rb = RANKS[a], RANKS[b]
            if rb < ra or (a, b) in ALLOWED_SAME_RANK:
                continue
            bad.append(f"{module} imports {target} ({a} may not import {b})")
    assert not bad, "\n".join(bad)


def test_the_loop_and_the_rules_keep_to_their_layers():
    """snn/ imports nothing of array/ or devices/; learning/ nothing of devices/, array/,
    synapses/ or snn/; a store nothing of snn/ or experiments/."""
    forbidden = {
        "snn": {"array", "devices"},
        "learning": {"devices", "array", "synapses", "snn"},
        "synapses": {"snn", "experiments"},
    }
    bad = [
        f"{module} imports {target}"
        for module, targets in _graph().items()
        for target in targets
        if _part(target) in forbidden.get(_part(module), ())
    ]
    assert not bad, "\n".join(bad)


def test_no_import_circle():
    graph = _graph()
    modules = set(graph)
    edges = defaultdict(set)
    for module, targets in graph.items():
        for target in targets:
            # an import of a package is an import of its __init__
            if target in modules:
                edges[module].add(target)
    index, low, on_stack, stack, circles = {}, {}, set(), [], []

    def visit(v):  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            # a package's __init__ re-exporting its modules is not a circle
            if len(comp) > 1 and not all(_is_reexport(graph, comp, m) for m in comp):
                circles.append(sorted(comp))

    for v in sorted(modules):
        if v not in index:
            visit(v)
    assert not circles, "import circles: " + "; ".join(" <-> ".join(c) for c in circles)


def _is_reexport(graph, comp, module):
    """Whether every edge of ``module`` inside ``comp`` is a package importing its own
    submodule, or a submodule importing a sibling through the package."""
    for target in graph[module]:
        if target not in comp:
            continue
        if target.startswith(module + ".") or module.startswith(target + "."):
            continue
        return False
    return True


@pytest.mark.parametrize("path", sorted(PACKAGE.rglob("*.py")), ids=lambda p: str(p.name))
def test_every_module_is_short_and_says_its_job(path):
    """At most 600 lines, and a docstring that names the module's job."""
    text = path.read_text(encoding="utf-8")
    assert text.count("\n") <= 600, f"{path.relative_to(PACKAGE)} has {text.count(chr(10))} lines"
    doc = ast.get_docstring(ast.parse(text))
    assert doc and len(doc.split()) >= 4, f"{path.relative_to(PACKAGE)} has no docstring"
