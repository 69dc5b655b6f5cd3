"""Errors of the crossbar solvers (not user-input errors: those are :mod:`xbar.errors`)."""

from __future__ import annotations


class SolverError(RuntimeError):
    """A crossbar solve cannot produce a trustworthy answer."""


class FloatingNodeError(SolverError):
    """The network has nodes with no resistive path to any source.

    Parameters
    ----------
    message
        What failed.
    nodes
        The floating nodes' names.
    """

    def __init__(self, message: str, *, nodes: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.nodes = nodes


class ConvergenceError(SolverError):
    """An iterative solve (Newton, or preconditioned CG) missed its tolerance.

    Parameters
    ----------
    message
        What failed.
    iterations
        The iterations it took.
    """

    def __init__(self, message: str, *, iterations: int = 0) -> None:
        super().__init__(message)
        self.iterations = iterations
