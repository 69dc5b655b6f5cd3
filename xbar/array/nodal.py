"""Exact nodal analysis of a crossbar with wire parasitics: the solver front end.

:class:`CrossbarSolver` checks its inputs (:mod:`xbar.array.checks`), combines each
cell with its access transistor (:mod:`xbar.array.reads`) and reads one conductance
state along one of three paths, chosen when the state is factored:

``"lines"``
    every wire segment resistance > 0: the line-structured solver
    (:mod:`xbar.array.linesolver`), or for nonlinear cells damped Newton on it
    (:mod:`xbar.array.newton`).  Should the line solver fail, or its answer miss
    KCL, the state falls back to ``"sparse"`` and says so (``fallback``).
``"sparse"``
    the general network of :mod:`xbar.array.network` (sparse LU, exact node
    merging): a zero wire resistance, or any array on request.
``"ideal"``
    every wire, driver and sense resistance zero: each cell sees its full driver
    voltage (``Gᵀ·V`` for ohmic cells).

Each path is one row of ``_PATHS``: how it factors a state, solves reads, reads
currents and computes the transfer matrix.  Every solve of an array whose wire,
driver and sense resistances are all > 0 is checked against KCL
(:attr:`CrossbarSolver.KCL_RTOL`) before it is returned.

The input checks, element laws, ideal reads and :class:`~xbar.array.linesolver.LineSolver`
are re-exported here for callers that import them from this module.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from xbar.array import network as _net
from xbar.array.checks import check_conductances, check_rows_on, check_voltages
from xbar.array.errors import ConvergenceError, SolverError
from xbar.array.iv import OhmicIV
from xbar.array.linesolver import ZERO_END_FRACTION, LineSolver, LineSolverFailure, line_params
from xbar.array.newton import newton_lines
from xbar.array.params import CrossbarParams
from xbar.array.reads import (
    NodalResult,
    cell_voltage,
    effective_conductance,
    element_law,
    ideal_element_read,
    ideal_read,
    kcl_residual,
    kcl_terms,
)
from xbar.errors import ConfigError

__all__ = [
    "ZERO_END_FRACTION",
    "CrossbarSolver",
    "LineSolver",
    "NodalResult",
    "cell_voltage",
    "check_conductances",
    "check_rows_on",
    "check_voltages",
    "effective_conductance",
    "element_law",
    "ideal_element_read",
    "ideal_read",
    "kcl_residual",
    "transfer_matrices",
    "worker_threads",
]

_log = logging.getLogger(__name__)

#: The solve methods a :class:`CrossbarSolver` takes besides ``"auto"``.
METHODS = ("lines", "sparse", "ideal")


# ---------------------------------------------------------------------------
# The paths: plain functions of a CrossbarSolver, one row of _PATHS per path
# ---------------------------------------------------------------------------

#: ``(w, b, currents, iterations)`` of a batch of reads, as a path's ``solve`` returns it.
_Solution = tuple[np.ndarray, np.ndarray, np.ndarray, int]


@dataclass(frozen=True)
class _Path:
    """How one method reads a conductance state.

    Attributes
    ----------
    factor
        Prepares the state (the line solver's factors, the sparse network).
    solve
        ``(w, b, currents, iterations)`` of checked ``(reads, rows)`` voltages.
    read
        The currents alone, where that is cheaper than ``solve``; ``None``: the
        currents of ``solve``.
    transfer
        The transfer matrix; ``None``: the currents of the unit reads.
    falls_back
        Whether a :class:`~xbar.array.linesolver.LineSolverFailure`, or a solution
        that misses KCL, moves the state to the sparse path (else they are errors).
    """

    factor: Callable[[CrossbarSolver], None]
    solve: Callable[[CrossbarSolver, np.ndarray], _Solution]
    read: Callable[[CrossbarSolver, np.ndarray], np.ndarray] | None = None
    transfer: Callable[[CrossbarSolver], np.ndarray] | None = None
    falls_back: bool = False


def _on_lines(fn, *args):
    """``fn(*args)`` of a :class:`LineSolver`, its ConvergenceError raised as a
    :class:`LineSolverFailure`."""
    try:
        return fn(*args)
    except ConvergenceError as exc:
        raise LineSolverFailure(exc) from None


def _factor_nothing(s: CrossbarSolver) -> None:
    """The ideal path and Newton on the lines keep no factors between reads."""


def _factor_lines(s: CrossbarSolver) -> None:
    s._lines = LineSolver(line_params(s.params), s._g_eff, rtol=s.rtol)


def _factor_network(s: CrossbarSolver) -> None:
    s._net = _net.build_network(s.params)


def _factor_sparse(s: CrossbarSolver) -> None:
    _factor_network(s)
    s._sparse = _net.SparseSystem(s._net, s._g_eff)


def _solve_ideal(s: CrossbarSolver, v: np.ndarray) -> _Solution:
    R, C = s.params.shape
    w = np.broadcast_to(v[:, :, None], (v.shape[0], R, C)).copy()
    b = np.zeros_like(w)
    return w, b, np.einsum("kij->kj", s.law.current(s.g_S, w - b)), 0


def _solve_lines(s: CrossbarSolver, v: np.ndarray) -> _Solution:
    w, b, i_out = _on_lines(s._lines.solve_reads, v)
    return w, b, i_out, s._lines.last_iterations


def _solve_newton_lines(s: CrossbarSolver, v: np.ndarray) -> _Solution:
    return newton_lines(s.params, s.law, s.g_S, v, rtol=s.rtol, **s.newton)


def _solve_sparse(s: CrossbarSolver, v: np.ndarray) -> _Solution:
    sp, net = s._sparse, s._net
    x = sp.solve(net.terminal_voltages(v, np.zeros((v.shape[0], s.params.cols))))
    i_br = sp.br_g * (x[:, sp.br_a] - x[:, sp.br_b])
    w, b = _net.grid_voltages(net, x)
    i_term = _net.terminal_currents(net, x, sp.br_a, sp.br_b, i_br)
    return w, b, i_term[:, s.params.rows :], 0


def _solve_newton_sparse(s: CrossbarSolver, v: np.ndarray) -> _Solution:
    zeros = np.zeros((v.shape[0], s.params.cols))
    w, b, i_term, its = _net.solve_nonlinear(s._net, s.g_S, s.law, v, zeros, **s.newton)
    return w, b, i_term[:, s.params.rows :], its


#: The path of each ``(method, linear cells)``.
_PATHS: dict[tuple[str, bool], _Path] = {
    ("lines", True): _Path(
        _factor_lines,
        _solve_lines,
        read=lambda s, v: _on_lines(s._lines.read, v),
        transfer=lambda s: _on_lines(s._lines.transfer_matrix),
        falls_back=True,
    ),
    ("lines", False): _Path(_factor_nothing, _solve_newton_lines, falls_back=True),
    ("sparse", True): _Path(_factor_sparse, _solve_sparse),
    ("sparse", False): _Path(_factor_network, _solve_newton_sparse),
    ("ideal", True): _Path(
        _factor_nothing,
        _solve_ideal,
        read=lambda s, v: v @ s._g_eff,
        transfer=lambda s: s._g_eff.copy(),
    ),
    ("ideal", False): _Path(_factor_nothing, _solve_ideal),
}


# ---------------------------------------------------------------------------
# Public solver
# ---------------------------------------------------------------------------


class CrossbarSolver:
    """Nodal solver for a crossbar in one conductance state, factored once and reused.

    Parameters
    ----------
    params
        Geometry and parasitics.
    g_S
        ``(rows, cols)`` cell conductances, S (finite, >= 0).
    iv
        Cell law (:class:`~xbar.array.iv.OhmicIV` by default, or
        :class:`~xbar.array.iv.SinhIV`); nonlinear laws are solved by Newton's method.
    method
        ``"auto"`` (fast line solver when every wire, driver and sense resistance
        is > 0; the ideal read when all are zero; sparse LU otherwise),
        ``"lines"``, ``"sparse"`` or ``"ideal"``.
    rtol
        CG tolerance (relative residual) of the line solver.
    newton_vtol_V
        Newton stops when every update is below this voltage (and KCL holds to
        1e-12 of the largest branch current plus ``newton_abstol_A``).
    newton_abstol_A
        Absolute KCL tolerance of Newton's method, A.
    max_newton
        Newton iteration limit; beyond it :class:`~xbar.array.errors.ConvergenceError`.
    rows_on
        ``(rows,)`` bool, 1T1R only: the word lines whose access transistors are on
        (default all).  The cells of an off row are isolated (open).

    Examples
    --------
    >>> p = CrossbarParams(2, 2, r_wire_row_ohm=1.0, r_wire_col_ohm=1.0,
    ...                    r_driver_ohm=1.0, r_sense_ohm=1.0)
    >>> s = CrossbarSolver(p, np.full((2, 2), 1e-4))
    >>> i = s.read(np.array([0.2, 0.2]))
    >>> bool(np.all(i < 2 * 0.2 * 1e-4))
    True
    """

    def __init__(
        self,
        params: CrossbarParams,
        g_S: np.ndarray,
        *,
        iv=None,
        method: str = "auto",
        rtol: float = 1e-13,
        newton_vtol_V: float = 1e-12,
        newton_abstol_A: float = 1e-15,
        max_newton: int = 100,
        rows_on: np.ndarray | None = None,
    ) -> None:
        self.params = params
        self.rows_on = check_rows_on(params, rows_on)
        self.g_S = check_conductances(params, g_S).copy()
        self.g_S[~self.rows_on] = 0.0
        self.iv = OhmicIV() if iv is None else iv
        self.law = element_law(params, self.iv)
        if method == "auto":
            wires = params.r_wire_row_ohm > 0 and params.r_wire_col_ohm > 0
            method = "ideal" if params.is_ideal else ("lines" if wires else "sparse")
        if method not in METHODS:
            raise ValueError(
                f"method must be 'auto', 'lines', 'sparse' or 'ideal' (got {method!r})"
            )
        if method == "lines" and not (params.r_wire_row_ohm > 0 and params.r_wire_col_ohm > 0):
            raise ValueError("method='lines' needs word- and bit-line segment resistances > 0")
        if method == "ideal" and not params.is_ideal:
            raise ValueError("method='ideal' needs zero wire, driver and sense resistances")
        self.method = method
        #: Why this solver left the line solver for sparse LU, or None (see ``method_used``).
        self.fallback: str | None = None
        self.rtol = rtol
        self.newton = dict(vtol_V=newton_vtol_V, abstol_A=newton_abstol_A, max_iter=max_newton)
        self._transfer = None
        self._factor()

    def _fall_back_to_sparse(self, exc: ConvergenceError) -> None:
        """Switch this state to the sparse LU path after the line solver failed, and say so."""
        self.fallback = (
            f"the line solver failed ({exc}); fell back to the sparse LU path (method='sparse')"
        )
        _log.warning("xbar.array: %s", self.fallback)
        self.method = "sparse"
        self._transfer = None
        self._factor()

    @property
    def method_used(self) -> str:
        """``self.method``, with the reason when it is the result of a fallback."""
        if self.fallback is None:
            return self.method
        return f"{self.method} (fallback: {self.fallback})"

    @property
    def linear(self) -> bool:
        """Whether the cells are ohmic (then reads are linear in the voltages)."""
        return bool(getattr(self.law, "linear", True))

    def _factor(self) -> None:
        self._g_eff = effective_conductance(self.params, self.g_S)
        self._lines = self._sparse = self._net = None
        self._path = _PATHS[self.method, self.linear]
        self._path.factor(self)

    def update_columns(self, cols, g_cols_S: np.ndarray) -> None:
        """Change the conductances of some columns, refactoring only what they touch.

        Parameters
        ----------
        cols
            Column indices.
        g_cols_S
            ``(rows, len(cols))`` new conductances, S.
        """
        cols = np.atleast_1d(np.asarray(cols, dtype=np.int64))
        g_new = self.g_S.copy()
        g_new[:, cols] = g_cols_S
        self.g_S = check_conductances(self.params, g_new)
        self.g_S[~self.rows_on] = 0.0
        self._transfer = None
        if self._lines is not None:
            g_eff = effective_conductance(self.params, self.g_S)
            self._g_eff = g_eff
            self._lines.update_columns(cols, g_eff[:, cols])
        else:
            self._factor()

    # -- reads -----------------------------------------------------------------

    def read(self, v_V: np.ndarray) -> np.ndarray:
        """Column currents for one read ``(rows,)`` -> ``(cols,)`` or a batch ``(reads, rows)``."""
        single = np.ndim(v_V) == 1
        v = check_voltages(self.params, v_V)
        if self._transfer is not None:
            out = v @ self._transfer
        elif self._path.read is None:
            out = self.solve(v).currents_A
        else:
            try:
                out = self._path.read(self, v)
            except LineSolverFailure as exc:
                self._fall_back_to_sparse(exc.cause)
                out = self.solve(v).currents_A
        return out[0] if single else out

    def solve(self, v_V: np.ndarray) -> NodalResult:
        """Node voltages, cell voltages and column currents of a batch of reads.

        Parameters
        ----------
        v_V
            ``(rows,)`` or ``(reads, rows)`` voltages at the word-line drivers, V.
        """
        v = check_voltages(self.params, v_V)
        try:
            w, b, i_out, its = self._path.solve(self, v)
        except LineSolverFailure as exc:
            self._fall_back_to_sparse(exc.cause)
            return self.solve(v)
        if self.params.all_resistive:
            bad = self._kcl_violation(v, w, b)
            if bad is not None:
                if self._path.falls_back:
                    self._fall_back_to_sparse(ConvergenceError(bad))
                    return self.solve(v)
                raise SolverError(
                    f"the nodal solution does not meet KCL: {bad}; the inputs are "
                    "beyond what double precision resolves"
                )
        cell_v = cell_voltage(self.law, self.g_S, w - b)
        return NodalResult(
            currents_A=i_out,
            w_V=w,
            b_V=b,
            cell_v_V=cell_v,
            iterations=its,
            method=self.method_used,
        )

    #: A solve is accepted when every node's net current is below this share of the largest
    #: current through any element at that read (plus the rounding floor of the check).
    KCL_RTOL = 1e-8

    def _kcl_violation(self, v, w, b) -> str | None:
        """``None`` if the node voltages ``w, b`` meet KCL to :attr:`KCL_RTOL` of the read's
        largest element current, else what is wrong."""
        fw, fb = kcl_terms(self.params, self.law, self.g_S, v, w, b)
        if not (np.isfinite(fw).all() and np.isfinite(fb).all()):
            return "non-finite node voltages"
        i_cell = np.abs(self.law.current(self.g_S, w - b))
        gd = 1 / self.params.r_driver_ohm
        scale = np.maximum(i_cell.max(axis=(-2, -1)), gd * np.abs(w[..., 0] - v).max(axis=-1))
        resid = np.maximum(np.abs(fw).max(axis=(-2, -1)), np.abs(fb).max(axis=(-2, -1)))
        # evaluating KCL itself rounds: each term is a conductance times a voltage difference
        # of nearly equal voltages, good to about eps of the conductance times the voltage
        p = self.params
        g_node = (
            1 / p.r_wire_row_ohm
            + 1 / p.r_wire_col_ohm
            + gd
            + 1 / p.r_sense_ohm
            + float(self.g_S.max(initial=0.0))
        )
        floor = 64 * np.finfo(float).eps * g_node * np.abs(v).max(axis=-1)
        allowed = self.KCL_RTOL * scale + floor + 1e-300
        worst = int(np.argmax(resid / allowed))
        if resid[worst] <= allowed[worst]:
            return None
        return (
            f"a node's net current is {resid[worst]:.3g} A against element currents of "
            f"{scale[worst]:.3g} A (read {worst}; tolerance {self.KCL_RTOL:g} of them)"
        )

    def transfer_matrix(self) -> np.ndarray:
        """The exact ``(rows, cols)`` transfer matrix ``T`` (``I = V @ T``), cached.

        Once computed, :meth:`read` of this state is one matrix product.

        Raises
        ------
        ValueError
            For nonlinear cells (there is no transfer matrix).
        """
        if not self.linear:
            raise ValueError("a crossbar with nonlinear cells has no transfer matrix")
        if self._transfer is None:
            if self._path.transfer is None:
                t = self.solve(np.eye(self.params.rows)).currents_A
            else:
                try:
                    t = self._path.transfer(self)
                except LineSolverFailure as exc:
                    self._fall_back_to_sparse(exc.cause)
                    return self.transfer_matrix()
            self._transfer = t
        return self._transfer


def worker_threads() -> int:
    """The threads :func:`transfer_matrices` uses at most: the CPUs this process may run on
    (``XBAR_TILE_THREADS`` in the environment, a positive integer, overrides it; a sweep's
    worker processes set it to 1).

    Raises
    ------
    ConfigError
        When ``XBAR_TILE_THREADS`` is not a positive integer.
    """
    env = os.environ.get("XBAR_TILE_THREADS", "").strip()
    if env:
        try:
            n = int(env)
        except ValueError:
            n = 0
        if n < 1:
            raise ConfigError(f"must be a positive integer, got {env!r}", field="XBAR_TILE_THREADS")
        return n
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def transfer_matrices(solvers: Sequence[CrossbarSolver]) -> list[np.ndarray]:
    """Each solver's :meth:`~CrossbarSolver.transfer_matrix`, several at once in threads.

    The tiles of a tiled array are independent crossbars.  The line solver's wide elimination
    (rows <= 2 cols, every tile of 128 or 196 rows by 102 columns) runs without the GIL
    (:mod:`xbar.array._transfer`), so threads solve such tiles side by side, each with
    single-threaded BLAS (:func:`worker_threads` of them at most); other paths (tall tiles,
    the sparse fallback) take turns on the GIL and gain little.  Each solver owns its state;
    with ``XBAR_PARALLEL`` unset the results are those of solving the tiles one after
    another, bit for bit.
    """
    if len(solvers) <= 1:
        return [s.transfer_matrix() for s in solvers]
    n = min(len(solvers), worker_threads())
    if n <= 1:
        return [s.transfer_matrix() for s in solvers]
    # threads of BLAS threads only contend
    with threadpool_limits(limits=1, user_api="blas"), ThreadPoolExecutor(n) as pool:
        return list(pool.map(CrossbarSolver.transfer_matrix, solvers))
