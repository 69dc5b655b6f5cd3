"""Batched tridiagonal line solves (numba kernels) for the crossbar solver.

Every word line and every bit line of a crossbar is a chain of equal wire
segments, so the matrix of one line is tridiagonal with a *constant*
off-diagonal ``-g_seg``.  A line is factored once (Thomas / LDLᵀ) into two
arrays of the same shape as the line's nodes:

``inv[k] = 1 / d'_k`` and ``e[k] = g_seg * inv[k]``, with ``d'_0 = d_0`` and
``d'_k = d_k - g_seg**2 / d'_{k-1}``,

after which a solve is a forward and a backward recursion,

``y_k = r_k * inv_k + e_k * y_{k-1}`` and ``x_k = y_k + e_k * x_{k+1}``.

Word lines run along axis 1 of an ``(rows, cols)`` array and bit lines along
axis 0.  The kernels recurse along the line and vectorise across the lines
(the inner loop runs over contiguous memory for bit lines), and take a
leading batch axis for many right-hand sides at once.
"""

from __future__ import annotations

import os

import numpy as np
from numba import njit, prange

_PARALLEL: dict[str, object] = {}


def _kernel(fn):
    """A serial, cached numba build of ``fn`` (a parallel one is made on demand by :func:`get`)."""
    return njit(cache=True)(fn)


def parallel_enabled() -> bool:
    """Whether the line kernels run multi-threaded: ``XBAR_PARALLEL=1`` in the environment.

    Off by default: each CG iteration opens several short parallel regions, and
    on a loaded machine (other processes on the cores) OpenMP threads waiting
    at a barrier make a parallel kernel many times slower than a serial one.
    """
    return _PARALLEL_ON


_PARALLEL_ON = os.environ.get("XBAR_PARALLEL", "0") == "1"


def column_chunks(c: int) -> int:
    """How many column blocks a bit-line sweep is split into.

    One (whole rows, fully contiguous memory streams: fastest on one core) unless
    the kernels run in parallel, then one block per thread for wide arrays.
    """
    if not parallel_enabled():
        return 1
    import numba

    return max(1, min(numba.get_num_threads(), c // 64))


def get(name: str):
    """The kernel ``name``, parallel or serial as :func:`parallel_enabled` says."""
    serial = globals()[name]
    if not parallel_enabled():
        return serial
    if name not in _PARALLEL:
        _PARALLEL[name] = njit(cache=True, parallel=True)(_twin(serial.py_func, "_parallel"))
    return _PARALLEL[name]


def _twin(fn, suffix: str):
    """A copy of ``fn`` under the name ``fn.__name__ + suffix``.

    numba's on-disk cache names a kernel's index by the function's qualified name
    and first line; compiled twice from one function (serial and parallel) the
    two builds would share one index and load each other's code.  The twin has
    its own name, so each build is cached on its own.
    """
    import types

    twin = types.FunctionType(
        fn.__code__, fn.__globals__, fn.__name__ + suffix, fn.__defaults__, fn.__closure__
    )
    twin.__qualname__ = fn.__qualname__ + suffix
    twin.__module__ = fn.__module__
    twin.__doc__ = fn.__doc__
    return twin


# ---------------------------------------------------------------------------
# Solves, batched over a leading axis: rhs and out have shape (n, rows, cols)
# ---------------------------------------------------------------------------


@_kernel
def solve_rows(
    inv: np.ndarray, e: np.ndarray, rhs: np.ndarray, out: np.ndarray
) -> None:  # pragma: no cover
    """Solve every row's tridiagonal system for every batch member (in place into ``out``)."""
    nb, r, c = rhs.shape
    for t in prange(nb * r):
        b = t // r
        i = t % r
        y = rhs[b, i, 0] * inv[i, 0]
        out[b, i, 0] = y
        for j in range(1, c):
            y = rhs[b, i, j] * inv[i, j] + e[i, j] * y
            out[b, i, j] = y
        x = out[b, i, c - 1]
        for j in range(c - 2, -1, -1):
            x = out[b, i, j] + e[i, j] * x
            out[b, i, j] = x


# ---------------------------------------------------------------------------
# Fused kernels of the Schur-complement PCG (see xbar.array.linesolver)
# ---------------------------------------------------------------------------


@_kernel
def schur_matvec(winv, we, g, db, gb, p, q, pq):  # pragma: no cover
    """``q = S p`` with ``S = A_b + D - D (T_w + D)^-1 D``, and ``pq[b, i] = p[b, i]·q[b, i]``.

    ``db`` is the diagonal of the bit-line wire matrix ``A_b`` (without the cells;
    constant along a row, so only ``db[i, 0]`` is read), ``gb`` its segment
    conductance; ``winv, we`` the factors of ``T_w + D``.  The word-line solve of
    a row stays in a row-sized buffer.
    """
    nb, r, c = p.shape
    for t in prange(nb * r):
        b = t // r
        i = t % r
        dbi = db[i, 0]
        tmp = np.empty(c)
        # word-line solve of (g * p) along row i into tmp
        y = g[i, 0] * p[b, i, 0] * winv[i, 0]
        tmp[0] = y
        for j in range(1, c):
            y = g[i, j] * p[b, i, j] * winv[i, j] + we[i, j] * y
            tmp[j] = y
        xw = tmp[c - 1]
        for j in range(c - 2, -1, -1):
            xw = tmp[j] + we[i, j] * xw
            tmp[j] = xw
        acc = 0.0
        if r == 1:
            for j in range(c):
                v = (dbi + g[i, j]) * p[b, i, j] - g[i, j] * tmp[j]
                q[b, i, j] = v
                acc += v * p[b, i, j]
        elif i == 0:
            for j in range(c):
                v = (dbi + g[i, j]) * p[b, i, j] - g[i, j] * tmp[j] - gb * p[b, i + 1, j]
                q[b, i, j] = v
                acc += v * p[b, i, j]
        elif i == r - 1:
            for j in range(c):
                v = (dbi + g[i, j]) * p[b, i, j] - g[i, j] * tmp[j] - gb * p[b, i - 1, j]
                q[b, i, j] = v
                acc += v * p[b, i, j]
        else:
            for j in range(c):
                v = (
                    (dbi + g[i, j]) * p[b, i, j]
                    - g[i, j] * tmp[j]
                    - gb * (p[b, i - 1, j] + p[b, i + 1, j])
                )
                q[b, i, j] = v
                acc += v * p[b, i, j]
        pq[b, i] = acc


@_kernel
def update_precondition(x, rr, p, q, alpha, pinv, pe, z, rz, rn):  # pragma: no cover
    """``x += α p``, ``r -= α q``, ``z = M^-1 r`` (bit-line solves); partial ``r·z``, ``r·r``.

    ``rz`` and ``rn`` have shape ``(nb, nchunk)`` and receive per-chunk sums.
    """
    nb, r, c = x.shape
    nchunk = rz.shape[1]
    step = (c + nchunk - 1) // nchunk
    for t in prange(nb * nchunk):
        b = t // nchunk
        k = t % nchunk
        j0 = k * step
        j1 = min(c, j0 + step)
        a = alpha[b]
        for j in range(j0, j1):
            x[b, 0, j] += a * p[b, 0, j]
            v = rr[b, 0, j] - a * q[b, 0, j]
            rr[b, 0, j] = v
            z[b, 0, j] = v * pinv[0, j]
        for i in range(1, r):
            for j in range(j0, j1):
                x[b, i, j] += a * p[b, i, j]
                v = rr[b, i, j] - a * q[b, i, j]
                rr[b, i, j] = v
                z[b, i, j] = v * pinv[i, j] + pe[i, j] * z[b, i - 1, j]
        s_rz = 0.0
        s_rn = 0.0
        for j in range(j0, j1):
            v = z[b, r - 1, j]
            s_rz += v * rr[b, r - 1, j]
            s_rn += rr[b, r - 1, j] * rr[b, r - 1, j]
        for i in range(r - 2, -1, -1):
            for j in range(j0, j1):
                v = z[b, i, j] + pe[i, j] * z[b, i + 1, j]
                z[b, i, j] = v
                s_rz += v * rr[b, i, j]
                s_rn += rr[b, i, j] * rr[b, i, j]
        rz[b, k] = s_rz
        rn[b, k] = s_rn


@_kernel
def update_direction(p, z, beta):  # pragma: no cover
    """``p = z + β p`` for every batch member."""
    nb, r, c = p.shape
    for t in prange(nb * r):
        b = t // r
        i = t % r
        bb = beta[b]
        for j in range(c):
            p[b, i, j] = z[b, i, j] + bb * p[b, i, j]


@_kernel
def factor_rows_par(diag, g_seg, inv, e, j_start):  # pragma: no cover
    """Refactor every row from column ``j_start`` on, in place (parallel over rows)."""
    r, c = diag.shape
    g2 = g_seg * g_seg
    for i in prange(r):
        for j in range(j_start, c):
            if j == 0:
                d = diag[i, 0]
            else:
                d = diag[i, j] - g2 * inv[i, j - 1]
            inv[i, j] = 1.0 / d
            e[i, j] = g_seg * inv[i, j]


@_kernel
def factor_cols_par(diag, g_seg, inv, e, cols, nchunk):  # pragma: no cover
    """Refactor the columns listed in ``cols``, in place (parallel over ``nchunk`` blocks)."""
    r = diag.shape[0]
    n = cols.shape[0]
    g2 = g_seg * g_seg
    step = (n + nchunk - 1) // nchunk
    for k in prange(nchunk):
        k0 = k * step
        k1 = min(n, k0 + step)
        for kk in range(k0, k1):
            j = cols[kk]
            d = diag[0, j]
            inv[0, j] = 1.0 / d
            e[0, j] = g_seg / d
        for i in range(1, r):
            for kk in range(k0, k1):
                j = cols[kk]
                d = diag[i, j] - g2 * inv[i - 1, j]
                inv[i, j] = 1.0 / d
                e[i, j] = g_seg * inv[i, j]


@_kernel
def schur_block(inv, e, g, db, gb2, p_prev, first, sigma, h, g_d):  # pragma: no cover
    """One bit-line block of the transfer-matrix sweep (see ``LineSolver._transfer_sweep``).

    With ``Z = (T_i + D_i)^-1`` from the word line's factors ``inv, e`` (row ``i``),
    ``sigma = diag(db + g) - D Z D - gb2 * p_prev`` (the last term unless ``first``) and
    ``h = g_d * g * Z[:, 0]``.  Only ``sigma``'s upper triangle (``sigma[k, j]``, ``j >= k``:
    the lower triangle LAPACK sees in the Fortran transpose) is written, and only
    ``p_prev``'s upper triangle is read.

    ``Z`` is the inverse of a symmetric tridiagonal matrix, so its entries factor: the solve
    with ``e_k`` is ``y_j = inv_k e_{k+1}...e_j`` forwards, then ``x_j = y_j + e_j x_{j+1}``
    backwards, so ``Z[j, k] = inv_k s_j e_{k+1}...e_j`` for ``j >= k`` with ``s_{c-1} = 1``,
    ``s_j = 1 + e_j e_{j+1} s_{j+1}`` (each ``s_j >= 1``).  Down a column of the upper
    triangle ``Z[k, j] = Z[k, j-1] phi_j`` with ``phi_j = e_j s_j / s_{j-1}`` for every
    ``k < j``: one vector product per column, no recursion per entry.
    """
    c = g.size
    s = np.empty(c)
    s[c - 1] = 1.0
    for j in range(c - 2, -1, -1):
        s[j] = 1.0 + e[j] * e[j + 1] * s[j + 1]
    z = np.empty(c)  # z[k] = Z[k, j] for k <= j, as j advances
    gz = np.empty(c)
    for j in range(c):
        if j > 0:
            phi = e[j] * s[j] / s[j - 1]
            for k in range(j):
                z[k] *= phi
        z[j] = inv[j] * s[j]
        gj = g[j]
        for k in range(j + 1):
            gz[k] = -g[k] * z[k] * gj
        for k in range(j + 1):
            sigma[k, j] = gz[k]
        sigma[j, j] += gj + db[j]
        h[j] = g_d * gj * z[0]
    if not first:
        for k in range(c):
            for j in range(k, c):
                sigma[k, j] -= gb2 * p_prev[k, j]


@_kernel
def symmetrise_lower(a):  # pragma: no cover
    """Copy the lower triangle of the square ``a`` onto its upper triangle, in place."""
    n = a.shape[0]
    for i in range(n):
        for j in range(i + 1, n):
            a[i, j] = a[j, i]
