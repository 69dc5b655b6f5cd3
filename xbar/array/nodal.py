"""Exact nodal analysis of a crossbar with wire parasitics: the fast line-structured solver.

The network
-----------
Word line ``i`` is driven at its column-0 end through ``g_d = 1/r_driver``;
its nodes ``W[i, j]`` are joined by segments ``g_w = 1/r_wire_row``.  Bit line
``j`` has nodes ``B[i, j]`` joined by ``g_b = 1/r_wire_col`` and reaches the
virtual ground at row ``rows-1`` through ``g_s = 1/r_sense``.  Cell ``(i, j)``
(for 1T1R the cell in series with the access on-resistance) joins ``W[i, j]``
to ``B[i, j]`` with conductance ``G[i, j]``.  Kirchhoff's current law at every
node gives the symmetric positive definite system

.. math::

    \\begin{pmatrix} T_w + D & -D \\\\ -D & A_b + D \\end{pmatrix}
    \\begin{pmatrix} W \\\\ B \\end{pmatrix} =
    \\begin{pmatrix} g_d V e_0 \\\\ 0 \\end{pmatrix},

with ``D = diag(G)``, ``T_w`` the word lines' (tridiagonal) wire matrix and
``A_b`` the bit lines'.  Column ``j``'s output current is ``I_j = g_s B[rows-1, j]``.

The method
----------
Every node lies on exactly one word line and one bit line, so ``T_w + D`` is a
batch of independent tridiagonal systems: the word nodes are eliminated
*exactly* (``W = (T_w + D)^-1 (f + D B)``), leaving the Schur complement on the
bit nodes

.. math:: S = A_b + D - D (T_w + D)^{-1} D,

which is solved by conjugate gradients preconditioned with ``M = A_b + D`` (a
batch of tridiagonal bit-line solves).  ``M`` captures the wires exactly; what
it leaves out is the cells' coupling ``D (T_w+D)^{-1} D`` whose size relative
to ``M`` is below one because wire conductance dwarfs cell conductance, so the
preconditioned spectrum lies in ``(0, 1]`` with a small condition number
(about 11 iterations at 256×256, 30 at 1024×1024 for a 1–100 µS array on
2.5 Ω wires).  Each iteration is one word-line and one bit-line sweep
(numba, parallel), O(rows·cols).  "Factoring" a conductance state is the
Thomas factorisation of every line, also O(rows·cols); it is done once and
reused by every read and batch of reads.  CG runs to a relative residual of
``rtol`` (1e-13) on the recursively updated residual, then the true residual
is recomputed and refinement passes correct what rounding left, until the
normwise backward error ``||r|| / (||S||·||x|| + ||b||)`` is below ``rtol``
(scale-aware: with wires far stiffer than the cells, rounding in ``S·x`` alone
exceeds any relative residual).  Should CG still miss it, :class:`CrossbarSolver`
falls back to the sparse LU path and says so (``fallback``).

The transfer matrix ``T`` (``I = V @ T``) is exact by superposition; it is
computed directly (no iteration) by a block elimination along the bit lines
with dense ``cols×cols`` Schur complements (O(rows·cols³) in BLAS-3), or for
very wide arrays by batched CG with unit inputs.

A zero driver or sense resistance is given to the line solver as
``ZERO_END_FRACTION`` (1e-12) of a wire segment, which moves the currents by
~1e-13 relative.  When a wire resistance is zero, or for single-cell reads with
floating or biased lines, the general network of :mod:`xbar.array.network`
(sparse LU, exact node merging) is used instead; when all four are zero the read
is ``Gᵀ·V``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg as sla
from scipy.linalg import blas as _blas
from scipy.linalg import lapack as _lapack

from xbar.array import _lines
from xbar.array import network as _net
from xbar.array.errors import ConvergenceError, SolverError
from xbar.array.iv import OhmicIV, SeriesIV
from xbar.array.params import MAX_CONDUCTANCE_S, MAX_VOLTAGE_V, CrossbarParams
from xbar.errors import DataError

_log = logging.getLogger(__name__)

#: A zero driver or sense resistance is given to the line solver as this fraction of the
#: smaller wire segment: the currents then differ from the exact zero-resistance network
#: (sparse LU) by ~1e-13 relative, below the solver's own tolerance (tested).
ZERO_END_FRACTION = 1e-12

#: Doubles of rows×cols batch arrays held at once by the batched solves (24 M: 192 MB each).
_BATCH_DOUBLES = 24_000_000


def check_conductances(params: CrossbarParams, g_S: np.ndarray, *, name: str = "g_S") -> np.ndarray:
    """Validate ``(rows, cols)`` cell conductances (finite, >= 0); return them as float."""
    g = np.asarray(g_S, dtype=float)
    if g.shape != params.shape:
        raise DataError(
            f"must have shape (rows, cols) = {params.shape} (got {g.shape})",
            field=name,
            value=g.shape,
        )
    bad = ~np.isfinite(g)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise DataError(f"must be finite (got {g[i, j]} at [{i}, {j}])", field=name, value=g[i, j])
    if (g < 0).any():
        i, j = np.argwhere(g < 0)[0]
        raise DataError(f"must be >= 0 S (got {g[i, j]} at [{i}, {j}])", field=name, value=g[i, j])
    if (g > MAX_CONDUCTANCE_S).any():
        i, j = np.argwhere(g > MAX_CONDUCTANCE_S)[0]
        raise DataError(f"= {float(g[i, j]):g} S at [{i}, {j}] is outside the supported range "
                        f"0 to {MAX_CONDUCTANCE_S:g} S", field=name, value=float(g[i, j]))
    return g


def check_voltages(params: CrossbarParams, v_V: np.ndarray, *, name: str = "v_V") -> np.ndarray:
    """Validate read voltages, ``(rows,)`` or ``(reads, rows)``, finite; return them 2-D."""
    v = np.asarray(v_V, dtype=float)
    if v.ndim == 1:
        v = v[None, :]
    if v.ndim != 2 or v.shape[1] != params.rows:
        raise DataError(
            f"must have shape (reads, rows) with rows = {params.rows} (got {np.shape(v_V)})",
            field=name,
            value=np.shape(v_V),
        )
    if not np.isfinite(v).all():
        k, i = np.argwhere(~np.isfinite(v))[0]
        raise DataError(f"must be finite (got {v[k, i]} at [{k}, {i}])", field=name, value=v[k, i])
    if (np.abs(v) > MAX_VOLTAGE_V).any():
        k, i = np.argwhere(np.abs(v) > MAX_VOLTAGE_V)[0]
        raise DataError(f"= {float(v[k, i]):g} V at [{k}, {i}] is outside the supported range "
                        f"-{MAX_VOLTAGE_V:g} to {MAX_VOLTAGE_V:g} V", field=name,
                        value=float(v[k, i]))
    return v


def element_law(params: CrossbarParams, iv=None):
    """The law of one cell element: the cell, or for 1T1R the cell in series with the transistor."""
    iv = OhmicIV() if iv is None else iv
    if params.topology == "1T1R" and params.r_access_on_ohm > 0:
        return SeriesIV(iv, params.r_access_on_ohm)
    return iv


def effective_conductance(params: CrossbarParams, g_S: np.ndarray) -> np.ndarray:
    """Conductance of each ohmic cell element (S): ``G``, or ``G / (1 + G r_on)`` for 1T1R."""
    g = np.asarray(g_S, dtype=float)
    if params.topology == "1T1R" and params.r_access_on_ohm > 0:
        return g / (1.0 + g * params.r_access_on_ohm)
    return g


def ideal_read(g_S: np.ndarray, v_V: np.ndarray) -> np.ndarray:
    """The ideal crossbar read ``I = Gᵀ·V``.

    Parameters
    ----------
    g_S
        ``(rows, cols)`` conductances, S.
    v_V
        ``(rows,)`` or ``(reads, rows)`` read voltages, V.

    Returns
    -------
    ndarray
        ``(cols,)`` or ``(reads, cols)`` column currents, A.

    Examples
    --------
    >>> ideal_read(np.array([[1e-6, 2e-6]]), np.array([0.5]))
    array([5.e-07, 1.e-06])
    """
    return np.asarray(v_V, float) @ np.asarray(g_S, float)


def ideal_element_read(
    params: CrossbarParams, g_S: np.ndarray, v_V: np.ndarray, iv=None
) -> np.ndarray:
    """Column currents without wire, driver or sense parasitics (each cell sees its full V_i).

    For ohmic 1R cells this is ``Gᵀ·V``; a 1T1R cell keeps its access
    transistor in series; a nonlinear cell its own law.  ``(reads, cols)``, A.
    """
    v = check_voltages(params, v_V)
    law = element_law(params, iv)
    if getattr(law, "linear", True):
        return v @ effective_conductance(params, g_S)
    return law.current(np.asarray(g_S, float)[None], v[:, :, None]).sum(axis=1)


# ---------------------------------------------------------------------------
# The line-structured solver (every wire, driver and sense resistance > 0)
# ---------------------------------------------------------------------------


class LineSolver:
    """Factored line-structured system for one set of element conductances.

    Parameters
    ----------
    params
        The array; every wire, driver and sense resistance must be > 0.
    g_S
        ``(rows, cols)`` element conductances, S (already combined with the
        access transistor for 1T1R).
    rtol
        Tolerance of the solve: CG stops at a relative residual of ``rtol``, and
        refinement passes run until the normwise backward error
        (:meth:`backward_error`) is below it.

    Raises
    ------
    ConvergenceError
        From :meth:`solve`, when the backward error stays above ``100·rtol``.
    """

    def __init__(self, params: CrossbarParams, g_S: np.ndarray, *, rtol: float = 1e-13) -> None:
        if not params.all_resistive:
            raise ValueError("LineSolver needs every wire, driver and sense resistance > 0")
        self.params = params
        self.rtol = rtol
        R, C = params.shape
        self.g_w = 1.0 / params.r_wire_row_ohm
        self.g_b = 1.0 / params.r_wire_col_ohm
        self.g_d = 1.0 / params.r_driver_ohm
        self.g_s = 1.0 / params.r_sense_ohm
        dw = np.full((R, C), 2 * self.g_w)
        dw[:, -1] = self.g_w
        dw[:, 0] = self.g_w + self.g_d
        if C == 1:
            dw[:, 0] = self.g_d
        db = np.full((R, C), 2 * self.g_b)
        db[0, :] = self.g_b
        db[-1, :] = self.g_b + self.g_s
        if R == 1:
            db[0, :] = self.g_s
        self._dw_wire = dw
        self.db = db
        self.g = np.ascontiguousarray(g_S, dtype=float).copy()
        self.winv = np.empty((R, C))
        self.we = np.empty((R, C))
        self.pinv = np.empty((R, C))
        self.pe = np.empty((R, C))
        _lines.get("factor_rows_par")(dw + self.g, self.g_w, self.winv, self.we, 0)
        _lines.get("factor_cols_par")(
            db + self.g, self.g_b, self.pinv, self.pe, np.arange(C), _lines.column_chunks(C)
        )
        self.last_iterations = 0
        self.last_backward_error = 0.0

    def update_columns(self, cols: np.ndarray, g_cols_S: np.ndarray) -> None:
        """Replace the element conductances of some columns and refactor only what they touch.

        The bit-line factors of the changed columns are recomputed, and the
        word-line factors from the first changed column on (a Thomas sweep
        runs from the driven end): changing the last few columns costs a few
        per cent of a full factorisation.
        """
        cols = np.asarray(cols, dtype=np.int64)
        self.g[:, cols] = g_cols_S
        j0 = int(cols.min())
        _lines.get("factor_rows_par")(self._dw_wire + self.g, self.g_w, self.winv, self.we, j0)
        _lines.get("factor_cols_par")(
            self.db + self.g, self.g_b, self.pinv, self.pe, cols, _lines.column_chunks(cols.size)
        )

    # -- elementary operators ------------------------------------------------

    def _word_solve(self, rhs: np.ndarray) -> np.ndarray:
        out = np.empty_like(rhs)
        _lines.get("solve_rows")(self.winv, self.we, rhs, out)
        return out

    def _schur_difference(self, x: np.ndarray) -> np.ndarray:
        """``S·x`` with every wire term in difference form, for the refinement residuals.

        ``S = A_b + D − D (T_w+D)⁻¹ D = A_b + D (T_w+D)⁻¹ T_w`` (an identity), and
        ``A_b·x``, ``T_w·x`` are summed branch by branch (``g·(x_i − x_k)``): along a
        stiff line the node voltages nearly coincide and the plain product
        ``diag·x − g·(x_up + x_down)`` would lose their differences to cancellation.
        """
        p = self.params
        g_d, g_s = self.g_d, self.g_s
        seg = self.g_b * (x[:, 1:, :] - x[:, :-1, :])
        ab = np.zeros_like(x)
        ab[:, :-1, :] -= seg
        ab[:, 1:, :] += seg
        ab[:, -1, :] += g_s * x[:, -1, :]
        if p.rows == 1:
            ab = g_s * x
        segw = self.g_w * (x[:, :, 1:] - x[:, :, :-1])
        tw = np.zeros_like(x)
        tw[:, :, :-1] -= segw
        tw[:, :, 1:] += segw
        tw[:, :, 0] += g_d * x[:, :, 0]
        return ab + self.g * self._word_solve(np.ascontiguousarray(tw))

    def solve(
        self, b_w: np.ndarray, b_b: np.ndarray, *, max_iter: int | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Solve ``K [W; B] = [b_w; b_b]`` for a batch of right-hand sides.

        Parameters
        ----------
        b_w, b_b
            ``(n, rows, cols)`` current injections into word and bit nodes, A.

        Returns
        -------
        W, B : ndarray, shape (n, rows, cols)
            Node voltages, V.
        """
        R, C = self.params.shape
        g = self.g
        t = self._word_solve(np.ascontiguousarray(b_w))
        rhs = np.ascontiguousarray(b_b + g * t)
        x = np.zeros_like(rhs)
        max_iter = max_iter or 50 + 20 * int(np.sqrt(R * C))
        bn = np.sqrt(np.einsum("bij,bij->b", rhs, rhs))
        bn = np.where(bn > 0, bn, 1.0)
        r = rhs.copy()
        total = self._pcg(x, r, bn, max_iter)
        # iterative refinement: recompute the true residual (in difference form), correct
        # while it helps; the test is the normwise backward error, which rounding in S·x
        # cannot defeat.  A stiff system (||S||·||x|| > 1e6·||b||: wires some 1e6 times the
        # cells) always gets one correction, which the difference-form residual makes
        # worth it (measured: 1e-4 ohm wires, 4e-11 -> 5e-12 from an extended-precision
        # reference); ordinary arrays skip it.
        stiff = False
        for refine in range(4):
            r = rhs - self._schur_difference(x)
            err = self.backward_error(r, x, bn)
            if refine == 0:
                xn = np.sqrt(np.einsum("bij,bij->b", x, x))
                stiff = bool(np.any(self.schur_norm_bound * xn > 1e6 * bn))
            if (np.all(err <= self.rtol) and not (stiff and refine == 0)) or refine == 3:
                break
            total += self._pcg(x, r, bn, max_iter)
        self.last_iterations = total
        self.last_backward_error = float(err.max())
        if np.any(err > max(100 * self.rtol, 1e-12)):
            raise ConvergenceError(
                f"preconditioned CG reached a normwise backward error of {err.max():.2e} "
                f"after {total} iterations (tolerance {self.rtol:.0e}); the conductances "
                "may span too many decades for the line preconditioner",
                iterations=total,
            )
        w = self._word_solve(np.ascontiguousarray(b_w + g * x))
        return w, x

    @property
    def schur_norm_bound(self) -> float:
        """An upper bound of ``||S||`` (the infinity norm, which bounds the 2-norm of the
        symmetric ``S``): bit-line diagonal and neighbours plus twice the largest cell."""
        return float(np.max(self.db) + 2 * self.g_b + 2 * np.max(self.g, initial=0.0))

    def backward_error(self, r: np.ndarray, x: np.ndarray, bn: np.ndarray) -> np.ndarray:
        """Normwise backward error ``||r|| / (||S||·||x|| + ||b||)`` of each batch element.

        Scale-aware where a relative residual ``||r||/||b||`` is not: with wires far
        stiffer than the cells, ``||S||·||x||`` dwarfs ``||b||`` and rounding in ``S·x``
        alone exceeds any relative-residual tolerance, while the backward error
        stays at a few ``eps``.
        """
        rn = np.sqrt(np.einsum("bij,bij->b", r, r))
        xn = np.sqrt(np.einsum("bij,bij->b", x, x))
        return rn / (self.schur_norm_bound * xn + bn)

    def _pcg(self, x: np.ndarray, r: np.ndarray, bn: np.ndarray, max_iter: int) -> int:
        """CG on ``S dx = r`` started from ``dx = 0``; adds ``dx`` to ``x`` in place."""
        nb, R, C = x.shape
        nchunk = _lines.column_chunks(C)
        dx = np.zeros_like(x)
        z = np.empty_like(x)
        rz_p = np.empty((nb, nchunk))
        rn_p = np.empty((nb, nchunk))
        # z = M^-1 r via the fused kernel with alpha = 0
        zero = np.zeros(nb)
        p0 = np.zeros_like(x)
        _lines.get("update_precondition")(dx, r, p0, p0, zero, self.pinv, self.pe, z, rz_p, rn_p)
        rz = rz_p.sum(axis=1)
        rn = np.sqrt(rn_p.sum(axis=1))
        tol = self.rtol * bn
        if np.all(rn <= tol):
            return 0
        p = z.copy()
        q = np.empty_like(x)
        pq_p = np.empty((nb, R))
        active = np.ones(nb, bool)
        for it in range(1, max_iter + 1):  # noqa: B007 - the count is returned
            _lines.get("schur_matvec")(self.winv, self.we, self.g, self.db, self.g_b, p, q, pq_p)
            pq = pq_p.sum(axis=1)
            alpha = np.where(active & (pq > 0), rz / np.where(pq > 0, pq, 1.0), 0.0)
            _lines.get("update_precondition")(dx, r, p, q, alpha, self.pinv, self.pe, z, rz_p, rn_p)
            rz_new = rz_p.sum(axis=1)
            rn = np.sqrt(rn_p.sum(axis=1))
            active &= rn > tol
            if not active.any():
                break
            beta = np.where(active, rz_new / np.where(rz != 0, rz, 1.0), 0.0)
            rz = rz_new
            _lines.get("update_direction")(p, z, beta)
        x += dx
        return it

    def transfer_matrix(self) -> np.ndarray:
        """Exact ``(rows, cols)`` transfer matrix ``T`` with ``I = V @ T`` (driven-end voltages)."""
        R, C = self.params.shape
        if C <= 2048:
            return self._transfer_direct()
        out = np.empty((R, C))
        chunk = max(1, _BATCH_DOUBLES // (R * C))
        for k0 in range(0, R, chunk):
            k1 = min(R, k0 + chunk)
            v = np.zeros((k1 - k0, R))
            v[np.arange(k1 - k0), np.arange(k0, k1)] = 1.0
            out[k0:k1] = self.read(v)
        return out

    def _transfer_direct(self) -> np.ndarray:
        """Block elimination along the bit lines with dense ``cols×cols`` Schur complements."""
        with _blas_threads():
            return self._transfer_sweep()

    def _transfer_sweep_wide(self) -> np.ndarray:
        """Row-by-row elimination carrying each input's injection into the bit nodes (about
        ``rows^2 cols^2`` flops: the faster sweep when rows <= 2 cols)."""
        R, C = self.params.shape
        g_b, g_s, g_d = self.g_b, self.g_s, self.g_d
        eye = np.zeros((C, 1, C))
        eye[np.arange(C), 0, np.arange(C)] = 1.0
        z = np.empty_like(eye)
        P = None  # lower triangle of the inverse of the previous Sigma
        G = None  # Sigma^-1 H of the previous row, (C, i)
        H = np.zeros((C, R), order="F")
        for i in range(R):
            gi = self.g[i]
            _lines.get("solve_rows")(self.winv[i : i + 1], self.we[i : i + 1], eye, z)
            Z = z[:, 0, :]  # (T_i + D_i)^-1, symmetric
            sigma = Z * np.multiply.outer(-gi, gi)
            sigma[np.diag_indices(C)] += gi + self.db[i]
            if P is not None:
                sigma -= (g_b * g_b) * P  # only the lower triangle is used below
                H[:, :i] = g_b * G
            H[:, i] = gi * (g_d * Z[:, 0])
            chol, info = _lapack.dpotrf(sigma, lower=1, overwrite_a=1, clean=0)
            if info != 0:
                raise ConvergenceError(f"transfer-matrix elimination lost definiteness at row {i}")
            if i < R - 1:
                P, info = _lapack.dpotri(chol, lower=1, overwrite_c=1)
                G = _blas.dsymm(1.0, P, H[:, : i + 1], side=0, lower=1)
            else:
                G = sla.cho_solve((chol, True), H[:, : i + 1], check_finite=False)
        return g_s * G.T


    def _transfer_sweep(self) -> np.ndarray:
        """Row ``k`` of ``T`` from a forward and a backward sweep over the bit-line blocks.

        Eliminating each word line leaves a block-tridiagonal system in the bit nodes:
        diagonal blocks ``A_i = diag(db_i + g_i) - D_i Z_i D_i`` (``Z_i`` the inverse of word
        line ``i`` with its cells), off-diagonal ``-g_b I``; a unit drive on word line ``k``
        injects ``h_k = g_d D_k Z_k e_0`` into block ``k`` only, and ``I = g_s B_{R-1}``.
        Forward: the Schur complements ``S_i = A_i - g_b^2 S_{i-1}^{-1}`` and their inverses
        ``P_i``.  Backward: ``M_{R-1} = P_{R-1}``, ``M_k = g_b M_{k+1} P_k`` -- the block
        ``(R-1, k)`` of the inverse -- so ``T[k] = g_s M_k h_k``.  About ``3 rows cols^3``
        flops in dense BLAS-3 (one Cholesky, one inverse and one product per row): the
        faster sweep for tall arrays (rows > 2 cols, e.g. 784 inputs x 101 columns).
        """
        R, C = self.params.shape
        if R <= 2 * C:
            return self._transfer_sweep_wide()
        g_b, g_s, g_d = self.g_b, self.g_s, self.g_d
        P_all = np.empty((R, C, C))
        h = np.empty((R, C))
        sigma = np.empty((C, C), order="F")
        schur_block = _lines.get("schur_block")
        P = np.zeros((C, C))
        for i in range(R):
            # sigma is symmetric: its C-order fill is its Fortran-order transpose
            schur_block(self.winv[i], self.we[i], self.g[i], self.db[i], g_b * g_b, P, i == 0,
                        sigma.T, h[i], g_d)
            chol, info = _lapack.dpotrf(sigma, lower=1, overwrite_a=1, clean=0)
            if info != 0:
                raise ConvergenceError(f"transfer-matrix elimination lost definiteness at row {i}")
            P, info = _lapack.dpotri(chol, lower=1, overwrite_c=1)
            if info != 0:
                raise ConvergenceError(f"transfer-matrix elimination lost definiteness at row {i}")
            P_all[i] = P
            _lines.get("symmetrise_lower")(P_all[i])
            P = P_all[i]
        out = np.empty((R, C))
        M = P_all[R - 1].copy()
        out[R - 1] = g_s * (M @ h[R - 1])
        for k in range(R - 2, -1, -1):
            M = g_b * (M @ P_all[k])
            out[k] = g_s * (M @ h[k])
        return out

    def read(self, v_V: np.ndarray) -> np.ndarray:
        """Column currents ``(n, cols)`` in A for driven-end voltages ``(n, rows)``."""
        return self.solve_reads(v_V)[2]

    def solve_reads(self, v_V: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Word and bit node voltages ``(n, rows, cols)`` and currents ``(n, cols)``."""
        R, C = self.params.shape
        n = v_V.shape[0]
        chunk = max(1, _BATCH_DOUBLES // (R * C))
        W = np.empty((n, R, C))
        B = np.empty((n, R, C))
        for k0 in range(0, n, chunk):
            k1 = min(n, k0 + chunk)
            bw = np.zeros((k1 - k0, R, C))
            bw[:, :, 0] = self.g_d * v_V[k0:k1]
            W[k0:k1], B[k0:k1] = self.solve(bw, np.zeros_like(bw))
        return W, B, self.g_s * B[:, R - 1, :]


def _blas_threads():
    """Single-threaded BLAS unless ``XBAR_PARALLEL=1`` (:func:`xbar.array._lines.parallel_enabled`).

    Many small dense factorisations in a row are where multi-threaded OpenBLAS
    loses most on a shared machine (threads spinning at barriers).
    """
    import contextlib

    if _lines.parallel_enabled():
        return contextlib.nullcontext()
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # optional: without it BLAS keeps its own setting
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


# ---------------------------------------------------------------------------
# Public solver
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class NodalResult:
    """The solution of a batch of reads.

    Attributes
    ----------
    currents_A
        ``(reads, cols)`` output current of each bit line into its sense amplifier, A.
    w_V, b_V
        ``(reads, rows, cols)`` word-side and bit-side node voltage of each cell, V.
    cell_v_V
        ``(reads, rows, cols)`` voltage across each cell itself (for 1T1R without
        the transistor's drop), V.
    iterations
        CG iterations (ohmic, fast path) or Newton iterations (nonlinear) of the
        last solve; 0 for direct solves.
    method
        The path that produced it: ``"lines"``, ``"sparse"`` or ``"ideal"``; after an
        automatic fallback, ``"sparse (fallback: <why>)"``.
    """

    currents_A: np.ndarray
    w_V: np.ndarray
    b_V: np.ndarray
    cell_v_V: np.ndarray
    iterations: int = 0
    method: str = ""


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
        if method not in ("lines", "sparse", "ideal"):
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

    def _line_params(self) -> CrossbarParams:
        """The array as the line solver sees it: a zero driver or sense resistance becomes
        ``ZERO_END_FRACTION`` of the smaller wire segment (see the module notes)."""
        p = self.params
        eps = ZERO_END_FRACTION * min(p.r_wire_row_ohm, p.r_wire_col_ohm)
        return replace(p, r_driver_ohm=p.r_driver_ohm or eps, r_sense_ohm=p.r_sense_ohm or eps)

    @property
    def linear(self) -> bool:
        """Whether the cells are ohmic (then reads are linear in the voltages)."""
        return bool(getattr(self.law, "linear", True))

    def _factor(self) -> None:
        g_eff = effective_conductance(self.params, self.g_S)
        self._g_eff = g_eff
        self._lines = self._sparse = self._net = None
        if self.method == "lines" and self.linear:
            self._lines = LineSolver(self._line_params(), g_eff, rtol=self.rtol)
        elif self.method == "sparse":
            self._net = _net.build_network(self.params)
            if self.linear:
                self._sparse = _net.SparseSystem(self._net, g_eff)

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
        elif self.method == "ideal" and self.linear:
            out = v @ self._g_eff
        elif self._lines is not None:
            try:
                out = self._lines.read(v)
            except ConvergenceError as exc:
                self._fall_back_to_sparse(exc)
                out = self.solve(v).currents_A
        else:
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
        R, C = self.params.shape
        its = 0
        if self.method == "ideal":
            w = np.broadcast_to(v[:, :, None], (v.shape[0], R, C)).copy()
            b = np.zeros_like(w)
            i_out = np.einsum("kij->kj", self.law.current(self.g_S, w - b))
        elif self._lines is not None:
            try:
                w, b, i_out = self._lines.solve_reads(v)
                its = self._lines.last_iterations
            except ConvergenceError as exc:
                self._fall_back_to_sparse(exc)
                return self.solve(v)
        elif self.method == "lines":
            try:
                w, b, i_out, its = self._newton_lines(v)
            except _LineJacobianError as exc:
                self._fall_back_to_sparse(exc.cause)
                return self.solve(v)
        else:
            zeros = np.zeros((v.shape[0], C))
            if self.linear:
                x = self._sparse.solve(self._net.terminal_voltages(v, zeros))
                s = self._sparse
                i_br = s.br_g * (x[:, s.br_a] - x[:, s.br_b])
                w, b = _net.grid_voltages(self._net, x)
                i_term = _net.terminal_currents(self._net, x, s.br_a, s.br_b, i_br)
            else:
                w, b, i_term, its = _net.solve_nonlinear(
                    self._net, self.g_S, self.law, v, zeros, **self.newton
                )
            i_out = i_term[:, R:]
        if self.params.all_resistive:
            bad = self._kcl_violation(v, w, b)
            if bad is not None:
                if self.method == "lines":
                    self._fall_back_to_sparse(ConvergenceError(bad))
                    return self.solve(v)
                raise SolverError(f"the nodal solution does not meet KCL: {bad}; the inputs are "
                                  "beyond what double precision resolves")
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
        fw, fb = _kcl_terms(self.params, self.law, self.g_S, v, w, b)
        if not (np.isfinite(fw).all() and np.isfinite(fb).all()):
            return "non-finite node voltages"
        i_cell = np.abs(self.law.current(self.g_S, w - b))
        gd = 1 / self.params.r_driver_ohm
        scale = np.maximum(i_cell.max(axis=(-2, -1)), gd * np.abs(w[..., 0] - v).max(axis=-1))
        resid = np.maximum(np.abs(fw).max(axis=(-2, -1)), np.abs(fb).max(axis=(-2, -1)))
        # evaluating KCL itself rounds: each term is a conductance times a voltage difference
        # of nearly equal voltages, good to about eps of the conductance times the voltage
        p = self.params
        g_node = (1 / p.r_wire_row_ohm + 1 / p.r_wire_col_ohm + gd + 1 / p.r_sense_ohm
                  + float(self.g_S.max(initial=0.0)))
        floor = 64 * np.finfo(float).eps * g_node * np.abs(v).max(axis=-1)
        allowed = self.KCL_RTOL * scale + floor + 1e-300
        worst = int(np.argmax(resid / allowed))
        if resid[worst] <= allowed[worst]:
            return None
        return (f"a node's net current is {resid[worst]:.3g} A against element currents of "
                f"{scale[worst]:.3g} A (read {worst}; tolerance {self.KCL_RTOL:g} of them)")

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
            R = self.params.rows
            if self.method == "ideal":
                t = self._g_eff.copy()
            elif self._lines is not None:
                try:
                    t = self._lines.transfer_matrix()
                except ConvergenceError as exc:
                    self._fall_back_to_sparse(exc)
                    return self.transfer_matrix()
            else:
                t = self.solve(np.eye(R)).currents_A
            self._transfer = t
        return self._transfer

    # -- Newton on the line solver --------------------------------------------

    def _newton_lines(self, v: np.ndarray):
        """Damped Newton per read; each Jacobian is the line system with the cells' dI/dV.

        The step is halved until the KCL residual's 2-norm does not grow (as in
        :func:`xbar.array.network.solve_nonlinear`).  A Jacobian the line solver
        cannot solve raises :class:`_LineJacobianError`, on which
        :class:`CrossbarSolver` falls back to sparse LU.
        """
        p = self._line_params()
        R, C = p.shape
        law, g = self.law, self.g_S
        tol = self.newton

        def line_solver(gd):
            try:
                return LineSolver(p, gd, rtol=self.rtol)
            except ConvergenceError as exc:  # pragma: no cover - factorisation is direct
                raise _LineJacobianError(exc) from None

        def line_solve(ls, bw, bb):
            try:
                return ls.solve(bw, bb)
            except ConvergenceError as exc:
                raise _LineJacobianError(exc) from None

        ls0 = line_solver(law.didv(g, np.zeros_like(g)))
        floor_w = 64 * np.finfo(float).eps * ls0._dw_wire
        floor_b = 64 * np.finfo(float).eps * ls0.db
        vmax = np.max(np.abs(v), axis=1)
        n = v.shape[0]
        W = np.empty((n, R, C))
        B = np.empty((n, R, C))
        worst = 0

        def excess(fw, fb, vm):
            """KCL residual beyond each node's rounding floor, 2-norm (the line search's
            objective: a node held by a huge conductance has residual noise far above
            the others' tolerance, which must not veto a step)."""
            ew = np.maximum(np.abs(fw) - floor_w * vm, 0.0)
            eb = np.maximum(np.abs(fb) - floor_b * vm, 0.0)
            return _net._norm(np.concatenate([ew.ravel(), eb.ravel()]))

        for k in range(n):
            vk = v[k : k + 1]
            bw = np.zeros((1, R, C))
            bw[0, :, 0] = ls0.g_d * v[k]
            w, b = line_solve(ls0, bw, np.zeros_like(bw))  # small-signal start
            fw, fb = _kcl_terms(p, law, g, vk, w, b)
            for it in range(1, tol["max_iter"] + 1):
                jac = line_solver(law.didv(g, (w - b)[0]))
                dw, db = line_solve(jac, -fw, -fb)
                f0 = excess(fw, fb, vmax[k])
                tol_f = tol["abstol_A"] + 1e-12 * float(
                    np.max(np.abs(law.current(g, w - b)), initial=0.0)
                )
                step = 1.0
                for _ in range(40):
                    wn, bn = w + step * dw, b + step * db
                    fwn, fbn = _kcl_terms(p, law, g, vk, wn, bn)
                    small = step * max(np.max(np.abs(dw)), np.max(np.abs(db))) <= tol["vtol_V"]
                    fn = excess(fwn, fbn, vmax[k])
                    if fn <= f0 or fn <= tol_f or small:
                        break
                    step *= 0.5
                w, b, fw, fb = wn, bn, fwn, fbn
                step_max = step * float(max(np.max(np.abs(dw)), np.max(np.abs(db))))
                scale = float(np.max(np.abs(law.current(g, w - b)), initial=0.0))
                # KCL residual beyond what rounding allows at each node (a node held by a
                # huge conductance, a zero driver or sense resistance, has a large floor)
                tol_a = tol["abstol_A"] + 1e-12 * scale
                res = float(
                    max(
                        np.max(np.abs(fw) - floor_w * vmax[k]),
                        np.max(np.abs(fb) - floor_b * vmax[k]),
                    )
                )
                if step_max <= tol["vtol_V"] and res <= tol_a:
                    worst = max(worst, it)
                    break
            else:
                raise ConvergenceError(
                    f"Newton iterations did not converge in {tol['max_iter']} steps for read "
                    f"{k}: last update {step_max:.3e} V (tolerance {tol['vtol_V']:.1e} V), "
                    f"KCL residual {res:.3e} A above its rounding floor; lower the read voltage or "
                    "raise max_newton",
                    iterations=tol["max_iter"],
                )
            W[k], B[k] = w[0], b[0]
        return W, B, ls0.g_s * B[:, R - 1, :], worst


class _LineJacobianError(Exception):
    """A Newton Jacobian the line solver could not solve (internal: triggers the fallback)."""

    def __init__(self, cause: ConvergenceError) -> None:
        super().__init__(str(cause))
        self.cause = cause


def _kcl_terms(params: CrossbarParams, law, g_S, v, w, b):
    """Net current leaving each word and bit node, each element in difference form."""
    gw, gb = 1 / params.r_wire_row_ohm, 1 / params.r_wire_col_ohm
    gd, gs = 1 / params.r_driver_ohm, 1 / params.r_sense_ohm
    i_cell = law.current(g_S, w - b)
    fw = i_cell.copy()
    seg = gw * (w[..., 1:] - w[..., :-1])  # current from j+1 to j
    fw[..., 1:] += seg
    fw[..., :-1] -= seg
    fw[..., 0] += gd * (w[..., 0] - v)
    fb = -i_cell
    segb = gb * (b[..., 1:, :] - b[..., :-1, :])
    fb[..., 1:, :] += segb
    fb[..., :-1, :] -= segb
    fb[..., -1, :] += gs * b[..., -1, :]
    return fw, fb


def check_rows_on(params: CrossbarParams, rows_on) -> np.ndarray:
    """The boolean mask of driven word lines (all when ``rows_on`` is ``None``), checked."""
    if rows_on is None:
        return np.ones(params.rows, bool)
    mask = np.asarray(rows_on)
    if mask.shape != (params.rows,) or mask.dtype != bool:
        raise DataError(
            f"must be a boolean array of shape ({params.rows},) (got {mask.dtype} {mask.shape})",
            field="rows_on",
        )
    if params.topology != "1T1R" and not mask.all():
        raise DataError(
            "switching rows off needs access transistors (topology 1T1R)", field="rows_on"
        )
    return mask


def cell_voltage(law, g_S: np.ndarray, v_elem: np.ndarray) -> np.ndarray:
    """The voltage across each cell from the voltage across its element (cell and access
    device in series for 1T1R)."""
    if isinstance(law, SeriesIV):
        return law.cell_voltage(g_S, v_elem)
    return v_elem


def kcl_residual(
    params: CrossbarParams, g_S: np.ndarray, v_V: np.ndarray, result: NodalResult, *, iv=None
) -> np.ndarray:
    """Net current leaving every node, computed element by element from a solution.

    An independent check of a solve: every wire segment, driver, sense resistor
    and cell current is recomputed from the node voltages and summed at each
    node.  Only for arrays with every wire, driver and sense resistance > 0.

    Returns
    -------
    ndarray, shape (reads, 2, rows, cols)
        ``[:, 0]`` at word nodes, ``[:, 1]`` at bit nodes, A.
    """
    if not params.all_resistive:
        raise ValueError("kcl_residual needs every wire, driver and sense resistance > 0")
    law = element_law(params, iv)
    v = check_voltages(params, v_V)
    fw, fb = _kcl_terms(params, law, np.asarray(g_S, float), v, result.w_V, result.b_V)
    return np.stack([fw, fb], axis=1)
