"""The crossbar as a general resistive network, solved by sparse direct factorisation.

This is the reference path of the nodal solver: it handles every case (zero
wire, driver or sense resistances merge nodes or fix them at a source voltage;
floating lines; cells switched off by their access transistor; nonlinear
cells by Newton's method), assembles the conductance matrix vectorised and
factors it once with SuperLU.  :mod:`xbar.array.nodal` uses the much faster
line-structured solver whenever every wire, driver and sense resistance is
positive, and this module otherwise.

Node numbering: the word node of cell ``(i, j)`` and its bit node are mapped
to ids; ids ``< n_free`` are unknown node voltages, ids ``>= n_free`` are
*terminals* held at a known voltage: ``drive_i`` (the source of word line
``i``) and ``sense_j`` (the virtual ground, or the bias, of bit line ``j``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spl

from xbar.array.errors import ConvergenceError, FloatingNodeError
from xbar.array.params import CrossbarParams


@dataclass(frozen=True)
class ResistorNetwork:
    """A crossbar mapped to free nodes, terminals and branches.

    Attributes
    ----------
    params
        The array.
    word_id, bit_id
        ``(rows, cols)`` node ids of each cell's word-side and bit-side node.
    n_free
        Number of unknown node voltages.
    n_rows_term, n_cols_term
        Terminal ids ``n_free + i`` are word-line sources, ``n_free + rows + j``
        bit-line sense/bias terminals.
    lin_a, lin_b, lin_g
        Linear branches (wires, drivers, sense resistors): end ids and conductance in S.
    cell_mask
        ``(rows, cols)`` bool, cells that conduct (False: access transistor off).
    isolated
        Ids of free nodes with no path to any terminal and no cell (an isolated
        unselected line of a 1T1R array); they are dropped from the solve and
        their voltage is reported as NaN.
    """

    params: CrossbarParams
    word_id: np.ndarray
    bit_id: np.ndarray
    n_free: int
    lin_a: np.ndarray
    lin_b: np.ndarray
    lin_g: np.ndarray
    cell_mask: np.ndarray
    isolated: np.ndarray

    @property
    def rows(self) -> int:
        return self.params.rows

    @property
    def cols(self) -> int:
        return self.params.cols

    def terminal_voltages(self, v_rows_V: np.ndarray, v_cols_V: np.ndarray) -> np.ndarray:
        """Stack word-line source and bit-line terminal voltages: ``(n, rows + cols)``."""
        return np.concatenate([np.atleast_2d(v_rows_V), np.atleast_2d(v_cols_V)], axis=1)


def build_network(
    params: CrossbarParams,
    *,
    drive_rows: np.ndarray | None = None,
    sense_cols: np.ndarray | None = None,
    cell_mask: np.ndarray | None = None,
) -> ResistorNetwork:
    """Number the nodes of a crossbar and list its linear branches.

    Parameters
    ----------
    params
        The array.
    drive_rows
        ``(rows,)`` bool, word lines connected to their source (default all);
        an unconnected word line floats.
    sense_cols
        ``(cols,)`` bool, bit lines connected to their sense/bias terminal
        (default all); an unconnected bit line floats.
    cell_mask
        ``(rows, cols)`` bool, cells that conduct (default all).

    Returns
    -------
    ResistorNetwork
    """
    R, C = params.rows, params.cols
    drive_rows = np.ones(R, bool) if drive_rows is None else np.asarray(drive_rows, bool)
    sense_cols = np.ones(C, bool) if sense_cols is None else np.asarray(sense_cols, bool)
    cell_mask = np.ones((R, C), bool) if cell_mask is None else np.asarray(cell_mask, bool)

    # provisional ids: -1 - k marks terminal k (k < R: drive_k, else sense_{k-R})
    word = np.empty((R, C), np.int64)
    bit = np.empty((R, C), np.int64)
    nxt = 0
    if params.r_wire_row_ohm > 0:
        word[:] = np.arange(R * C).reshape(R, C)
        nxt = R * C
    else:
        word[:] = np.arange(R)[:, None]
        nxt = R
    if params.r_driver_ohm == 0:
        rows_fixed = np.flatnonzero(drive_rows)
        if params.r_wire_row_ohm > 0:
            word[rows_fixed, 0] = -1 - rows_fixed
        else:
            word[rows_fixed, :] = (-1 - rows_fixed)[:, None]
    if params.r_wire_col_ohm > 0:
        bit[:] = nxt + np.arange(R * C).reshape(R, C)
        nxt += R * C
    else:
        bit[:] = nxt + np.arange(C)[None, :]
        nxt += C
    if params.r_sense_ohm == 0:
        fix = sense_cols
        if params.r_wire_col_ohm > 0:
            bit[R - 1, fix] = -1 - (R + np.arange(C)[fix])
        else:
            bit[:, fix] = -1 - (R + np.arange(C)[fix])[None, :]

    a_list, b_list, g_list = [], [], []
    if params.r_wire_row_ohm > 0 and C > 1:
        a_list.append(word[:, :-1].ravel())
        b_list.append(word[:, 1:].ravel())
        g_list.append(np.full((C - 1) * R, 1.0 / params.r_wire_row_ohm))
    if params.r_wire_col_ohm > 0 and R > 1:
        a_list.append(bit[:-1, :].ravel())
        b_list.append(bit[1:, :].ravel())
        g_list.append(np.full((R - 1) * C, 1.0 / params.r_wire_col_ohm))
    if params.r_driver_ohm > 0:
        rows = np.flatnonzero(drive_rows)
        a_list.append(-1 - rows)
        b_list.append(word[rows, 0])
        g_list.append(np.full(rows.size, 1.0 / params.r_driver_ohm))
    if params.r_sense_ohm > 0:
        cols = np.flatnonzero(sense_cols)
        a_list.append(bit[R - 1, cols])
        b_list.append(-1 - (R + cols))
        g_list.append(np.full(cols.size, 1.0 / params.r_sense_ohm))
    lin_a = np.concatenate(a_list) if a_list else np.zeros(0, np.int64)
    lin_b = np.concatenate(b_list) if b_list else np.zeros(0, np.int64)
    lin_g = np.concatenate(g_list) if g_list else np.zeros(0)

    # compress the free ids actually used, then put terminals after them
    used = np.unique(np.concatenate([word.ravel(), bit.ravel(), lin_a, lin_b]))
    free_used = used[used >= 0]
    n_free = free_used.size
    remap = np.full(nxt, -1, np.int64)
    remap[free_used] = np.arange(n_free)

    def final(ids: np.ndarray) -> np.ndarray:
        out = np.where(ids >= 0, remap[np.maximum(ids, 0)], n_free + (-1 - ids))
        return out

    word_f, bit_f = final(word), final(bit)
    lin_a_f, lin_b_f = final(lin_a), final(lin_b)

    # free nodes that reach no terminal: an error if a cell touches them, dropped otherwise
    n_all = n_free + R + C
    ca = np.concatenate([lin_a_f, word_f[cell_mask]])
    cb = np.concatenate([lin_b_f, bit_f[cell_mask]])
    term = np.arange(n_free, n_all)
    # join every terminal to the first so one component holds all of them
    ca = np.concatenate([ca, term])
    cb = np.concatenate([cb, np.full(term.size, n_free)])
    graph = sp.coo_matrix((np.ones(ca.size), (ca, cb)), shape=(n_all, n_all))
    _, label = csgraph.connected_components(graph, directed=False)
    floating = np.flatnonzero(label[:n_free] != label[n_free])
    if floating.size:
        touched = np.zeros(n_all, bool)
        touched[word_f[cell_mask]] = True
        touched[bit_f[cell_mask]] = True
        bad = floating[touched[floating]]
        if bad.size:
            raise FloatingNodeError(
                "the network has floating nodes (no resistive path to any source or "
                f"sense terminal): {_describe(bad, word_f, bit_f)}",
                nodes=tuple(_names(bad, word_f, bit_f)),
            )
    return ResistorNetwork(
        params=params,
        word_id=word_f,
        bit_id=bit_f,
        n_free=n_free,
        lin_a=lin_a_f,
        lin_b=lin_b_f,
        lin_g=lin_g,
        cell_mask=cell_mask,
        isolated=floating,
    )


def _names(ids: np.ndarray, word: np.ndarray, bit: np.ndarray) -> list[str]:
    out = []
    for k in ids[:]:
        w = np.argwhere(word == k)
        if w.size:
            out.append(f"wl_{w[0, 0]}_{w[0, 1]}")
            continue
        b = np.argwhere(bit == k)
        out.append(f"bl_{b[0, 0]}_{b[0, 1]}" if b.size else f"node{k}")
    return out


def _describe(ids: np.ndarray, word: np.ndarray, bit: np.ndarray) -> str:
    names = _names(ids[:8], word, bit)
    more = f" and {ids.size - 8} more" if ids.size > 8 else ""
    return ", ".join(names) + more


class SparseSystem:
    """The assembled, factored linear system of a :class:`ResistorNetwork` for given cell
    conductances.

    Parameters
    ----------
    net
        The network.
    g_cell_S
        ``(rows, cols)`` conductance of each cell element (for 1T1R the series
        pair), S, >= 0; masked-off cells are ignored.
    """

    def __init__(self, net: ResistorNetwork, g_cell_S: np.ndarray) -> None:
        self.net = net
        m = net.cell_mask
        a = np.concatenate([net.lin_a, net.word_id[m]])
        b = np.concatenate([net.lin_b, net.bit_id[m]])
        g = np.concatenate([net.lin_g, np.asarray(g_cell_S, float)[m]])
        self.br_a, self.br_b, self.br_g = a, b, g
        n_all = net.n_free + net.rows + net.cols
        rows = np.concatenate([a, b, a, b])
        cols = np.concatenate([a, b, b, a])
        vals = np.concatenate([g, g, -g, -g])
        full = sp.coo_matrix((vals, (rows, cols)), shape=(n_all, n_all)).tocsr()
        keep = np.ones(net.n_free, bool)
        keep[net.isolated] = False
        self.keep = np.flatnonzero(keep)
        free = full[: net.n_free, : net.n_free]
        self.k_ff = free[self.keep][:, self.keep].tocsc()
        self.k_ft = full[: net.n_free, net.n_free :][self.keep]
        self.lu = None
        if self.keep.size:
            try:
                self.lu = spl.splu(self.k_ff, permc_spec="COLAMD")
            except RuntimeError as exc:  # SuperLU: "Factor is exactly singular"
                raise ConvergenceError(
                    f"the sparse LU factorisation failed ({exc}); the conductances "
                    f"(largest {np.nanmax(np.abs(g), initial=0.0):.3e} S) are not a solvable system"
                ) from None

    def solve(self, v_term_V: np.ndarray) -> np.ndarray:
        """Node voltages ``(n, n_free + rows + cols)`` (terminals appended) for terminal voltages.

        Parameters
        ----------
        v_term_V
            ``(n, rows + cols)`` terminal voltages, V.
        """
        v_term_V = np.atleast_2d(v_term_V)
        x = np.full((v_term_V.shape[0], self.net.n_free), np.nan)
        if self.lu is not None:
            rhs = -(self.k_ft @ v_term_V.T)
            sol = self.lu.solve(np.asarray(rhs))
            # one step of iterative refinement
            res = rhs - self.k_ff @ sol
            sol += self.lu.solve(np.asarray(res))
            x[:, self.keep] = sol.T
        return np.concatenate([x, v_term_V], axis=1)


def terminal_currents(net: ResistorNetwork, x: np.ndarray, a, b, i_branch) -> np.ndarray:
    """Current flowing *into* each terminal from the network: ``(n, rows + cols)``.

    ``a, b`` are branch ends and ``i_branch`` ``(n, n_branches)`` the current
    flowing from ``a`` to ``b``.
    """
    nt = net.rows + net.cols
    out = np.zeros((x.shape[0], nt))
    tb = b >= net.n_free
    ta = a >= net.n_free
    for k in range(x.shape[0]):
        out[k] += np.bincount(b[tb] - net.n_free, weights=i_branch[k, tb], minlength=nt)
        out[k] -= np.bincount(a[ta] - net.n_free, weights=i_branch[k, ta], minlength=nt)
    return out


def grid_voltages(net: ResistorNetwork, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Word-node and bit-node voltages ``(n, rows, cols)`` from the id-indexed vector ``x``."""
    return x[:, net.word_id], x[:, net.bit_id]


def solve_linear(
    net: ResistorNetwork, g_cell_S: np.ndarray, v_rows_V: np.ndarray, v_cols_V: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Solve an ohmic network.

    Returns
    -------
    w_V, b_V : ndarray, shape (n, rows, cols)
        Word-node and bit-node voltages.
    i_term_A : ndarray, shape (n, rows + cols)
        Current into each terminal; ``i_term_A[:, rows + j]`` is bit line j's
        output current (flowing into its sense amplifier).
    """
    system = SparseSystem(net, g_cell_S)
    x = system.solve(net.terminal_voltages(v_rows_V, v_cols_V))
    i_br = system.br_g * (np.nan_to_num(x[:, system.br_a]) - np.nan_to_num(x[:, system.br_b]))
    w, bv = grid_voltages(net, x)
    return w, bv, terminal_currents(net, x, system.br_a, system.br_b, i_br)


def _norm(f: np.ndarray) -> float:
    """2-norm that does not overflow for huge residuals (Newton's far trial points)."""
    m = float(np.max(np.abs(f), initial=0.0))
    if m == 0 or not np.isfinite(m):
        return m
    return m * float(np.sqrt(np.sum((f / m) ** 2)))


def solve_nonlinear(
    net: ResistorNetwork,
    g_S: np.ndarray,
    iv,
    v_rows_V: np.ndarray,
    v_cols_V: np.ndarray,
    *,
    abstol_A: float = 1e-15,
    vtol_V: float = 1e-12,
    max_iter: int = 100,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Solve a network whose cells follow a nonlinear law by damped Newton iterations.

    The Jacobian has the sparsity of the ohmic system (cells replaced by their
    differential conductance).  Convergence: every Newton update below
    ``vtol_V`` and every free node's KCL residual below ``abstol_A`` plus
    ``1e-12`` times the largest branch current.

    Returns
    -------
    w_V, b_V, i_term_A
        As :func:`solve_linear`.
    iterations : int
        Newton iterations of the worst read.

    Raises
    ------
    ConvergenceError
        When ``max_iter`` iterations do not reach the tolerance.
    """
    m = net.cell_mask
    lin_sys = SparseSystem(net, np.where(m, iv.didv(g_S, np.zeros_like(g_S)), 0.0))
    vt = net.terminal_voltages(v_rows_V, v_cols_V)
    ca, cb = net.word_id[m], net.bit_id[m]
    gm = np.asarray(g_S, float)[m]
    keep = lin_sys.keep
    nf = net.n_free
    worst = 0
    xs = []
    for k in range(vt.shape[0]):
        x = lin_sys.solve(vt[k : k + 1])[0]  # the small-signal (ohmic) solution as the start
        x = np.nan_to_num(x)

        def residual(xv):
            i_lin = net.lin_g * (xv[net.lin_a] - xv[net.lin_b])
            i_cell = iv.current(gm, xv[ca] - xv[cb])
            f = np.zeros(nf + net.rows + net.cols)
            np.add.at(f, net.lin_a, i_lin)
            np.subtract.at(f, net.lin_b, i_lin)
            np.add.at(f, ca, i_cell)
            np.subtract.at(f, cb, i_cell)
            scale = max(np.max(np.abs(i_lin), initial=0.0), np.max(np.abs(i_cell), initial=0.0))
            return f[keep], scale

        f, scale = residual(x)
        for it in range(1, max_iter + 1):
            if keep.size == 0:  # every node is held by a source
                break
            gd = np.zeros_like(np.asarray(g_S, float))
            gd[m] = iv.didv(gm, x[ca] - x[cb])
            jac = SparseSystem(net, gd)
            dx = jac.lu.solve(-f)
            step = 1.0
            for _ in range(40):
                xn = x.copy()
                xn[keep] += step * dx
                fn, scale_n = residual(xn)
                if _norm(fn) <= _norm(f) or np.max(np.abs(step * dx)) <= vtol_V:
                    break
                step *= 0.5
            x, f, scale = xn, fn, scale_n
            if (
                np.max(np.abs(step * dx)) <= vtol_V
                and np.max(np.abs(f)) <= abstol_A + 1e-12 * scale
            ):
                worst = max(worst, it)
                break
        else:
            raise ConvergenceError(
                f"Newton iterations did not converge in {max_iter} steps for read {k}: "
                f"largest KCL residual {np.max(np.abs(f)):.3e} A (tolerance "
                f"{abstol_A:.1e} A + 1e-12 x {scale:.3e} A), last update "
                f"{np.max(np.abs(step * dx)):.3e} V (tolerance {vtol_V:.1e} V); "
                "lower the read voltage or raise max_iter",
                iterations=max_iter,
            )
        x[nf:] = vt[k]
        if net.isolated.size:
            x[net.isolated] = np.nan
        xs.append(x)
    X = np.array(xs)
    i_lin = net.lin_g * (np.nan_to_num(X[:, net.lin_a]) - np.nan_to_num(X[:, net.lin_b]))
    i_cell = iv.current(gm, np.nan_to_num(X[:, ca]) - np.nan_to_num(X[:, cb]))
    a = np.concatenate([net.lin_a, ca])
    b = np.concatenate([net.lin_b, cb])
    i_term = terminal_currents(net, X, a, b, np.concatenate([i_lin, i_cell], axis=1))
    w, bv = grid_voltages(net, X)
    return w, bv, i_term, worst
