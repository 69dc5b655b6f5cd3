"""The public API is documented like scipy's: every function and class a subpackage exports
(its ``__all__``) has a numpydoc docstring with a ``Parameters`` section (classes: or
``Attributes``) when it takes arguments and a ``Returns`` section when it returns a value."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

import xbar

#: The command-line front end is not a library API.
NOT_API = {"xbar.commands"}
PACKAGES = [
    f"xbar.{m.name}"
    for m in pkgutil.iter_modules(xbar.__path__)
    if m.ispkg and f"xbar.{m.name}" not in NOT_API
]


def _exports():
    for name in PACKAGES:
        module = importlib.import_module(name)
        for symbol in getattr(module, "__all__", []):
            yield f"{name}.{symbol}", getattr(module, symbol)


def _section(doc: str, title: str) -> bool:
    lines = doc.splitlines()
    return any(
        a.strip() == title and b.strip() == "-" * len(title)
        for a, b in zip(lines, lines[1:], strict=False)
    )


@pytest.mark.parametrize("name", sorted(PACKAGES))
def test_every_subpackage_declares_its_exports(name):
    module = importlib.import_module(name)
    assert getattr(module, "__all__", None), f"{name} has no __all__"
    for symbol in module.__all__:
        assert hasattr(module, symbol), f"{name}.__all__ names {symbol}, which it lacks"


@pytest.mark.parametrize(
    ("name", "obj"),
    sorted(_exports(), key=lambda e: e[0]),
    ids=lambda x: x if isinstance(x, str) else "",
)
def test_every_export_has_a_numpydoc_docstring(name, obj):
    doc = inspect.getdoc(obj) or ""
    assert doc, f"{name} has no docstring"
    if inspect.isclass(obj):
        try:
            params = list(inspect.signature(obj).parameters)
        except (TypeError, ValueError):
            params = []
        if params:
            assert _section(doc, "Parameters") or _section(doc, "Attributes"), (
                f"{name} takes {params} but documents neither Parameters nor Attributes"
            )
        return
    if not callable(obj):
        return  # a constant: its docstring is the module's
    fn = getattr(obj, "py_func", obj)
    sig = inspect.signature(fn)
    if list(sig.parameters):
        assert _section(doc, "Parameters"), f"{name}{sig} has no Parameters section"
    if sig.return_annotation not in (None, "None", inspect.Signature.empty):
        assert _section(doc, "Returns") or _section(doc, "Yields"), f"{name} has no Returns"
