"""What compiled code shares: generic functions on a state's type, constants from records.

The network's compiled loop serves every learning rule and every weight store through the
same few calls (a rule's ``on_pre`` and ``on_post``, a store's ``read_row`` and
``apply_column``, ...).  Each rule and each store keeps its state in a
:class:`typing.NamedTuple` of its own class, and a generic function picks the implementation
registered for the class of its first argument while numba types the call: the loop is
compiled once per (rule, store) pair, with no branch on a rule code and no dummy state for a
store that lacks some part.

.. code-block:: python

    @generic
    def on_pre(rc, traces, i, step, dt_s, dw_row):
        '''The weight change of input row ``i`` at its spike.'''

    @on_pre.implement(STDPConstants)
    def _stdp_on_pre(rc, traces, i, step, dt_s, dw_row):
        ...

A registered implementation takes exactly the generic function's parameters (checked when it
is registered); ``default`` serves a class that registers none (a rule without a decay phase,
say).  Called from Python, a generic function calls the implementation for the class of its
first argument.  The chosen implementation is compiled into its caller, and numba's on-disk
cache of the caller holds it (:mod:`xbar.numba_cache` clears that cache when a source changes).

Constants reach compiled code as NamedTuples of scalars built from the validated parameter
records by :func:`constants_from`: each field is the record's value of that name, so a
parameter is named once.
"""

from __future__ import annotations

import inspect
import sys
import typing
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
from numba.extending import overload


def _parameters(fn: Callable) -> list[str]:
    return list(inspect.signature(getattr(fn, "py_func", fn)).parameters)


class Generic:
    """A generic function on the NamedTuple class of its first argument (see the module notes).

    Parameters
    ----------
    stub
        A function whose name, parameters and docstring are the generic function's.
    default
        The implementation for classes that register none (a numba-compiled function with the
        stub's parameters), or ``None``: a call for such a class does not compile.
    inline
        numba's ``inline`` option for the chosen implementation (``"never"`` or ``"always"``).
    """

    def __init__(
        self, stub: Callable, *, default: Callable | None = None, inline: str = "never"
    ) -> None:
        self.__name__ = stub.__name__
        self.__qualname__ = stub.__qualname__
        self.__module__ = stub.__module__
        self.__doc__ = stub.__doc__
        self.__wrapped__ = stub
        self.parameters = _parameters(stub)
        #: Class -> its implementation.
        self.implementations: dict[type, Callable] = {}
        self.default = default
        if default is not None:
            self._check(default, "default")
        names = ", ".join(self.parameters)
        namespace = {"pick": self._pick}
        exec(f"def typing({names}):\n    return pick({self.parameters[0]})\n", namespace)
        overload(self, inline=inline)(namespace["typing"])

    def __hash__(self) -> int:
        return id(self)

    def __repr__(self) -> str:
        return f"<generic {self.__module__}.{self.__name__}({', '.join(self.parameters)})>"

    def _check(self, fn: Callable, what: str) -> None:
        got = _parameters(fn)
        if got != self.parameters:
            raise TypeError(
                f"{what} {getattr(fn, '__name__', fn)}({', '.join(got)}) must take the "
                f"parameters of {self.__name__}({', '.join(self.parameters)})"
            )

    def _pick(self, first_type):
        fn = self.implementations.get(getattr(first_type, "instance_class", None), self.default)
        return None if fn is None else getattr(fn, "py_func", fn)

    def register(self, cls: type) -> Callable[[Callable], Callable]:
        """A decorator registering the implementation for states of class ``cls``."""

        def decorate(fn: Callable) -> Callable:
            self._check(fn, "implementation")
            self.implementations[cls] = fn
            return fn

        return decorate

    def implement(self, cls: type) -> Callable[[Callable], Callable]:
        """A decorator compiling a function (``numba.njit(cache=True)``) and registering it as
        the implementation for states of class ``cls``."""

        def decorate(fn: Callable) -> Callable:
            return self.register(cls)(numba.njit(cache=True)(fn))

        return decorate

    def __call__(self, *args: Any) -> Any:
        fn = self.implementations.get(type(args[0]), self.default) if args else None
        if fn is None:
            raise TypeError(
                f"{self.__name__} has no implementation for "
                f"{type(args[0]).__name__ if args else 'no arguments'}"
            )
        return fn(*args)


def generic(
    stub: Callable | None = None, *, default: Callable | None = None, inline: str = "never"
) -> Any:
    """Decorator form of :class:`Generic` (``@generic`` or ``@generic(default=...)``).

    Parameters
    ----------
    stub
        The function whose name, parameters and docstring the generic function takes.
    default, inline
        As :class:`Generic`.

    Returns
    -------
    Generic
        The generic function (or, without ``stub``, a decorator that makes one).
    """
    if stub is None:
        return lambda s: Generic(s, default=default, inline=inline)
    return Generic(stub, default=default, inline=inline)


def constants_from(cls: type, params: Any, **derived: Any) -> Any:
    """A rule's constants record ``cls`` (a NamedTuple) from its parameter record.

    Every field of ``cls`` is the parameter record's attribute of that name (a field or a
    property), unless ``derived`` gives it (values the network supplies, or choices turned
    into flags); a field found in neither is an error.  Each value is converted to its field's
    annotated type (``float``, ``int`` or ``bool``), so compiled code sees one type whatever
    the record held (an ``int`` written for a float, say).

    Parameters
    ----------
    cls
        The constants class.
    params
        The rule's parameter record.
    **derived
        Values for the fields the parameter record does not hold.

    Returns
    -------
    NamedTuple
        An instance of ``cls``.
    """
    hints = typing.get_type_hints(cls)
    values = {}
    for name in cls._fields:
        if name in derived:
            value = derived[name]
        elif hasattr(params, name):
            value = getattr(params, name)
        else:
            raise TypeError(f"{cls.__name__}.{name}: {type(params).__name__} has no such value")
        values[name] = hints[name](value)
    return cls(**values)


def record_loader(dtype: np.dtype, name: str) -> tuple[type, Any]:
    """A NamedTuple class of ``dtype``'s fields and a compiled function loading one record of
    that dtype into it.

    Compiled code reads a record's fields from memory at every use, and a store to any array
    may alias them, so a loop cannot keep them in registers; the loaded NamedTuple is plain
    values, which it can.  A kernel loads its settings (and a shared parameter record) once,
    before its loop.

    Parameters
    ----------
    dtype
        A structured dtype of scalar fields.
    name
        The NamedTuple class's name.

    Returns
    -------
    tuple
        ``(cls, load)``: the class, and an inlined numba function ``load(record) -> cls``.
    """
    py_types = {"b": bool, "i": int, "u": int, "f": float}
    fields_ = [(f, py_types[dtype[f].kind]) for f in dtype.names]
    cls = typing.NamedTuple(name, fields_)
    cls.__module__ = sys._getframe(1).f_globals.get("__name__", __name__)
    args = ", ".join(f"rec.{f}" for f in dtype.names)
    namespace = {"cls": cls}
    exec(f"def load(rec):\n    return cls({args})\n", namespace)
    load = numba.njit(inline="always")(namespace["load"])
    return cls, load
