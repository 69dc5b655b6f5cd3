"""The line-structured solver: exact nodal analysis with every wire, driver and sense > 0.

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
exceeds any relative residual).  Should CG still miss it, :meth:`LineSolver.solve`
raises :class:`~xbar.array.errors.ConvergenceError`, on which
:class:`~xbar.array.nodal.CrossbarSolver` falls back to sparse LU and says so.

The transfer matrix ``T`` (``I = V @ T``) is exact by superposition; it is
computed directly (no iteration) by a block elimination along the bit lines
with dense ``cols×cols`` Schur complements (O(rows·cols³) in BLAS-3), or for
very wide arrays by batched CG with unit inputs.

A zero driver or sense resistance is given to the line solver as
``ZERO_END_FRACTION`` (1e-12) of a wire segment, which moves the currents by
~1e-13 relative (:func:`line_params`).  Arrays with a zero wire resistance are
the sparse path's (:mod:`xbar.array.network`); choosing between the paths is
:class:`xbar.array.nodal.CrossbarSolver`'s job.
"""

from __future__ import annotations

import contextlib
from dataclasses import replace

import numpy as np
from scipy.linalg import lapack as _lapack

from xbar.array import _lines
from xbar.array.errors import ConvergenceError
from xbar.array.params import CrossbarParams

#: A zero driver or sense resistance is given to the line solver as this fraction of the
#: smaller wire segment: the currents then differ from the exact zero-resistance network
#: (sparse LU) by ~1e-13 relative, below the solver's own tolerance (tested).
ZERO_END_FRACTION = 1e-12

#: Doubles of rows×cols batch arrays held at once by the batched solves (24 M: 192 MB each).
_BATCH_DOUBLES = 24_000_000


def line_params(params: CrossbarParams) -> CrossbarParams:
    """The array as the line solver sees it: a zero driver or sense resistance becomes
    :data:`ZERO_END_FRACTION` of the smaller wire segment (see the module notes).

    Needs word- and bit-line segment resistances > 0; a resistance already > 0 is kept,
    so applying it twice changes nothing.
    """
    eps = ZERO_END_FRACTION * min(params.r_wire_row_ohm, params.r_wire_col_ohm)
    return replace(
        params, r_driver_ohm=params.r_driver_ohm or eps, r_sense_ohm=params.r_sense_ohm or eps
    )


class LineSolverFailure(Exception):
    """The line solver could not solve a system; ``cause`` is its :class:`ConvergenceError`.

    Raised by the code that drives a :class:`LineSolver` for
    :class:`~xbar.array.nodal.CrossbarSolver` (never to its callers), which answers it by
    falling back to sparse LU.  It is not a ``ConvergenceError`` on purpose: Newton's own
    non-convergence is one, and must reach the caller.
    """

    def __init__(self, cause: ConvergenceError) -> None:
        super().__init__(str(cause))
        self.cause = cause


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

    Attributes
    ----------
    dw_wire, db
        ``(rows, cols)`` wire part of the diagonal of the word-line (wires and driver)
        and bit-line (wires and sense) matrices, S.
    last_iterations, last_backward_error
        CG iterations and normwise backward error of the last :meth:`solve`.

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
        self.dw_wire = dw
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
        _lines.get("factor_rows_par")(self.dw_wire + self.g, self.g_w, self.winv, self.we, j0)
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
        ``rows^2 cols^2`` flops: the faster sweep when rows <= 2 cols), compiled without the
        GIL (:func:`xbar.array._transfer.sweep_wide`)."""
        from xbar.array._transfer import sweep_wide

        T, row = sweep_wide(self.winv, self.we, self.g, self.db, self.g_b, self.g_s, self.g_d)
        if row >= 0:
            raise ConvergenceError(f"transfer-matrix elimination lost definiteness at row {row}")
        return T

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
            # the upper triangle of sigma.T (C order) is the lower one dpotrf reads
            schur_block(
                self.winv[i],
                self.we[i],
                self.g[i],
                self.db[i],
                g_b * g_b,
                P,
                i == 0,
                sigma.T,
                h[i],
                g_d,
            )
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
    if _lines.parallel_enabled():
        return contextlib.nullcontext()
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # optional: without it BLAS keeps its own setting
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")
