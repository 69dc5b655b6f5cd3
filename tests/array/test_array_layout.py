"""The layout of xbar.array: public names, import rules, and one dispatch table for the paths."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import numpy as np
import pytest

import xbar.array
from xbar.array import (
    ConvergenceError,
    CrossbarParams,
    CrossbarSolver,
    SinhIV,
    checks,
    linesolver,
    nodal,
    reads,
)

ARRAY_DIR = Path(xbar.array.__file__).resolve().parent
SPICE_DIR = ARRAY_DIR.parent / "spice"

#: Names other modules import from ``xbar.array.nodal``, and where each lives.
NODAL_NAMES = {
    "CrossbarSolver": nodal,
    "NodalResult": nodal,
    "LineSolver": linesolver,
    "ZERO_END_FRACTION": linesolver,
    "check_conductances": checks,
    "check_rows_on": checks,
    "check_voltages": checks,
    "cell_voltage": reads,
    "effective_conductance": reads,
    "element_law": reads,
    "ideal_element_read": reads,
    "ideal_read": reads,
    "kcl_residual": reads,
}


def _params(r=6, c=5):
    return CrossbarParams(r, c, "1R", 2.5, 2.5, 1.0, 1.0)


def _state(r=6, c=5, n=3):
    rng = np.random.default_rng(11)
    return rng.uniform(1e-6, 1e-4, (r, c)), rng.uniform(0.0, 0.3, (n, r))


# --------------------------------------------------------------------- public names


def test_every_public_name_of_xbar_array_imports():
    assert xbar.array.__all__, "xbar.array declares its public names"
    for name in xbar.array.__all__:
        assert getattr(xbar.array, name) is not None, name
    namespace: dict = {}
    exec("from xbar.array import *", namespace)  # noqa: S102 - the star import is the test
    assert set(xbar.array.__all__) <= set(namespace)


@pytest.mark.parametrize("name", sorted(NODAL_NAMES))
def test_nodal_keeps_its_names_and_they_are_the_home_modules_objects(name):
    home = NODAL_NAMES[name]
    assert getattr(nodal, name) is getattr(home, name)
    assert name in nodal.__all__


def test_each_new_module_imports_on_its_own():
    for mod in ("checks", "reads", "linesolver", "newton", "nodal"):
        assert importlib.import_module(f"xbar.array.{mod}").__doc__


def _private_uses(tree: ast.Module) -> list[str]:
    """Underscore names a module takes from ``xbar.array``, sorted: imported, or read as an
    attribute of an ``xbar.array`` module it imported."""
    found: list[str] = []
    modules: set[str] = set()  # local names bound to a module of xbar.array
    private = lambda dotted: any(p.startswith("_") for p in dotted.split("."))  # noqa: E731
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("xbar.array"):
            for alias in node.names:
                dotted = f"{node.module}.{alias.name}"
                if private(dotted):
                    found.append(dotted)
                elif node.module == "xbar.array" and (ARRAY_DIR / f"{alias.name}.py").exists():
                    modules.add(alias.asname or alias.name)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("xbar.array"):
                    if private(alias.name):
                        found.append(alias.name)
                    elif alias.asname:
                        modules.add(alias.asname)
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and node.attr.startswith("_")
            and not node.attr.startswith("__")
            and isinstance(node.value, ast.Name)
            and node.value.id in modules
        ):
            found.append(f"{node.value.id}.{node.attr}")
    return sorted(found)


def test_the_private_use_finder_finds_private_uses():
    src = (
        "from xbar.array import _lines\nfrom xbar.array.nodal import _PATHS\n"
        "from xbar.array import network as net\nnet._norm(1)\n"
        "import xbar.array.network as nw\nnw._names\n"
        "import xbar.array._lines as kern\nfrom xbar.array.checks import check_voltages\n"
        "from xbar.array import CrossbarSolver as cs\ncs._factor\n"
    )
    assert _private_uses(ast.parse(src)) == [
        "net._norm",
        "nw._names",
        "xbar.array._lines",
        "xbar.array._lines",
        "xbar.array.nodal._PATHS",
    ]


def test_spice_uses_only_public_names_of_xbar_array():
    files = sorted(SPICE_DIR.glob("*.py"))
    assert files
    bad = {f.name: u for f in files if (u := _private_uses(ast.parse(f.read_text())))}
    assert not bad, f"xbar/spice takes private names from xbar.array: {bad}"


# --------------------------------------------------------------------- one dispatch table


def test_every_method_has_a_path_for_ohmic_and_nonlinear_cells():
    assert set(nodal._PATHS) == {(m, lin) for m in nodal.METHODS for lin in (True, False)}
    # only the line paths leave for sparse LU; the others report their failures
    assert {k for k, p in nodal._PATHS.items() if p.falls_back} == {
        ("lines", True),
        ("lines", False),
    }


def _fail(self, b_w, b_b, *, max_iter=None):
    raise ConvergenceError("forced line failure")


def test_a_line_failure_in_solve_falls_back_to_sparse(monkeypatch):
    g, v = _state()
    ref = CrossbarSolver(_params(), g, method="sparse").solve(v)
    monkeypatch.setattr(linesolver.LineSolver, "solve", _fail)
    s = CrossbarSolver(_params(), g)
    res = s.solve(v)
    assert s.method == "sparse" and "forced line failure" in s.fallback
    np.testing.assert_allclose(res.currents_A, ref.currents_A, rtol=1e-12)
    np.testing.assert_allclose(res.w_V, ref.w_V, rtol=1e-12)


def test_a_line_failure_in_the_transfer_matrix_falls_back_to_sparse(monkeypatch):
    g, v = _state()
    ref = CrossbarSolver(_params(), g, method="sparse").transfer_matrix()

    def fail(self):
        raise ConvergenceError("forced elimination failure")

    monkeypatch.setattr(linesolver.LineSolver, "transfer_matrix", fail)
    s = CrossbarSolver(_params(), g)
    t = s.transfer_matrix()
    assert s.method == "sparse" and "forced elimination failure" in s.fallback
    np.testing.assert_allclose(t, ref, rtol=1e-12)
    np.testing.assert_allclose(s.read(v), v @ ref, rtol=1e-12)


def test_a_line_failure_under_newton_falls_back_but_newtons_own_failure_is_raised(monkeypatch):
    g, v = _state()
    iv = SinhIV(0.05)
    ref = CrossbarSolver(_params(), g, iv=iv, method="sparse").read(v)
    s = CrossbarSolver(_params(), g, iv=iv, max_newton=1)
    with pytest.raises(ConvergenceError, match="did not converge in 1 steps"):
        s.read(10 * v)
    assert s.method == "lines" and s.fallback is None
    monkeypatch.setattr(linesolver.LineSolver, "solve", _fail)
    s = CrossbarSolver(_params(), g, iv=iv)
    np.testing.assert_allclose(s.read(v), ref, rtol=1e-10)
    assert s.method == "sparse" and "forced line failure" in s.fallback
