"""The wide transfer-matrix sweep as one compiled kernel that runs without the GIL.

:meth:`xbar.array.linesolver.LineSolver._transfer_sweep_wide` eliminates a crossbar row by row:
per row a dense ``cols x cols`` Schur complement (:func:`xbar.array._lines.schur_block`),
its Cholesky factor (LAPACK ``dpotrf``), its inverse (:func:`invert_lower`, then ``dlauum``)
and the inverse applied to every input's injection so far (BLAS ``dsymm``).  Called through
SciPy's Python wrappers each of those holds the GIL, so the tiles of a tiled store could only
be solved one after another.  Here the whole sweep is one numba kernel compiled with
``nogil=True`` that calls the same LAPACK and BLAS routines through SciPy's Cython exports
(``scipy.linalg.cython_lapack``, ``cython_blas``), registered once as symbols for LLVM so that
the kernel is cached on disk like every other; threads then solve tiles side by side
(:func:`xbar.array.nodal.transfer_matrices`).

Every matrix is kept as a C-order array whose transpose is the Fortran matrix LAPACK sees;
the Schur complements are symmetric, so only which triangle is valid needs care: LAPACK's
lower triangle (``uplo = 'L'``) is the C array's upper one.

The inverse of the Cholesky factor was the largest single cost of a row: OpenBLAS's
``dtrtri`` (inside ``dpotri``) took 84 us of a row's ~200 at ``cols = 102``, one thread.
:func:`invert_lower` halves the triangle recursively down to blocks of
:data:`TRTRI_BLOCK` and joins the halves with two triangular products (``dtrmm``), the
textbook blocked inverse: the same matrix to rounding, in about half the time.
"""

from __future__ import annotations

import llvmlite.binding as llvm
import numpy as np
from numba import njit, types
from numba.extending import get_cython_function_address

from xbar.array._lines import schur_block

_ROUTINES = (
    ("scipy.linalg.cython_lapack", "dpotrf"),
    ("scipy.linalg.cython_lapack", "dtrtri"),
    ("scipy.linalg.cython_lapack", "dlauum"),
    ("scipy.linalg.cython_blas", "dtrmm"),
    ("scipy.linalg.cython_blas", "dsymm"),
)
for _module, _name in _ROUTINES:
    llvm.add_symbol("xbar_" + _name, get_cython_function_address(_module, _name))

_vp = types.voidptr
_dpotrf = types.ExternalFunction("xbar_dpotrf", types.void(*(_vp,) * 5))
_dtrtri = types.ExternalFunction("xbar_dtrtri", types.void(*(_vp,) * 6))
_dlauum = types.ExternalFunction("xbar_dlauum", types.void(*(_vp,) * 5))
_dtrmm = types.ExternalFunction("xbar_dtrmm", types.void(*(_vp,) * 11))
_dsymm = types.ExternalFunction("xbar_dsymm", types.void(*(_vp,) * 12))

#: The order at and below which :func:`invert_lower` hands a triangle to ``dtrtri``.
TRTRI_BLOCK = 32

# the character arguments of the LAPACK and BLAS calls, one byte each
_L, _N, _R = ord("L"), ord("N"), ord("R")


@njit(cache=True, nogil=True)
def _join_halves(a, n, ld, chars, ints, alpha):  # pragma: no cover
    """The lower-left block of the inverse of the ``n x n`` lower-triangular Fortran matrix at
    ``a`` (leading dimension ``ld``) whose two diagonal halves (``k = n // 2``) are inverted
    already: ``L21 := L21 M11``, then ``L21 := -M22 L21`` (``dtrmm``)."""
    k = n // 2
    a22 = a[k:, k:]  # the C array's transpose: Fortran block (k:, k:)
    a21 = a[:k, k:]  # Fortran block (k:, :k)
    ints[1] = ld
    ints[3] = n - k
    ints[4] = k
    alpha[0] = 1.0
    alpha[1] = -1.0
    side_r, side_l, lower, notrans = chars[2:], chars[0:], chars[0:], chars[1:]
    _dtrmm(
        side_r.ctypes, lower.ctypes, notrans.ctypes, notrans.ctypes, ints[3:].ctypes,
        ints[4:].ctypes, alpha[0:].ctypes, a.ctypes, ints[1:].ctypes, a21.ctypes,
        ints[1:].ctypes,
    )  # fmt: skip
    _dtrmm(
        side_l.ctypes, lower.ctypes, notrans.ctypes, notrans.ctypes, ints[3:].ctypes,
        ints[4:].ctypes, alpha[1:].ctypes, a22.ctypes, ints[1:].ctypes, a21.ctypes,
        ints[1:].ctypes,
    )  # fmt: skip


@njit(cache=True, nogil=True)
def invert_lower(a, n, chars, ints, alpha):  # pragma: no cover
    """Invert in place the ``n x n`` lower-triangular Fortran matrix held by the C array ``a``
    (its transpose; leading dimension ``n``); returns LAPACK's ``info`` (0, or the 1-based
    index of a zero diagonal element).

    ``L = [[L11, 0], [L21, L22]]`` has the inverse ``[[M11, 0], [-M22 L21 M11, M22]]``
    (``Mkk = Lkk^-1``): both halves inverted the same way down to blocks of
    :data:`TRTRI_BLOCK` (``dtrtri``), then joined (:func:`_join_halves`).  The halving is
    walked with an explicit stack in post-order: numba cannot load a cached recursive
    function.  ``chars`` (``uint8``: ``L, N, R``), ``ints`` (int32, 5) and ``alpha`` (2) are
    scratch for the routines' by-reference arguments.
    """
    # (first index, order, halves done) of the blocks still to invert
    start = np.empty(64, dtype=np.int64)
    order = np.empty(64, dtype=np.int64)
    halves_done = np.empty(64, dtype=np.int64)
    top = 0
    start[0], order[0], halves_done[0] = 0, n, 0
    while top >= 0:
        s, m, done = start[top], order[top], halves_done[top]
        top -= 1
        block = a[s:, s:]
        if m <= TRTRI_BLOCK:
            ints[0] = m
            ints[1] = n
            _dtrtri(
                chars[0:].ctypes, chars[1:].ctypes, ints[0:].ctypes, block.ctypes,
                ints[1:].ctypes, ints[2:].ctypes,
            )  # fmt: skip
            if ints[2] != 0:
                return ints[2] + s
        elif done:
            _join_halves(block, m, n, chars, ints, alpha)
        else:
            k = m // 2
            start[top + 1], order[top + 1], halves_done[top + 1] = s, m, 1
            start[top + 2], order[top + 2], halves_done[top + 2] = s + k, m - k, 0
            start[top + 3], order[top + 3], halves_done[top + 3] = s, k, 0
            top += 3
    return 0


@njit(cache=True, nogil=True)
def sweep_wide(winv, we, g, db, g_b, g_s, g_d):  # pragma: no cover
    """Exact ``(rows, cols)`` transfer matrix of the factored word lines ``winv, we``
    ``(rows, cols)``, cell conductances ``g``, bit-line diagonals ``db`` and the bit-wire,
    sense and driver conductances; ``(T, row)``: ``row`` is -1, or the first row whose Schur
    complement lost definiteness (``T`` is then meaningless).

    Row ``i``: ``Sigma_i = diag(db_i + g_i) - D_i Z_i D_i - g_b^2 P_{i-1}``, ``P_i`` its
    inverse; ``H`` holds, per input so far, its injection carried to row ``i``'s bit nodes
    (input ``i``'s own is ``h_i = g_d D_i Z_i e_0``) and becomes ``g_b P_i H`` for the next
    row.  After the last row ``T = g_s P_{R-1} H``.
    """
    R, C = g.shape
    # two Schur buffers in turn: dpotrf, the inverse and dlauum overwrite Sigma_i with P_i
    # in place, and Sigma_{i+1} is built from P_i into the other
    sigma = np.empty((C, C))
    p_prev = np.empty((C, C))
    h = np.empty(C)
    # the injections carried so far, one C-vector per input (rows of these C arrays): the
    # product P_i H goes from one buffer into the other
    H = np.zeros((R, C))
    G = np.zeros((R, C))
    lower = np.array([ord("L")], dtype=np.uint8)
    left = np.array([ord("L")], dtype=np.uint8)
    chars = np.array([_L, _N, _R], dtype=np.uint8)
    ints = np.zeros(5, dtype=np.int32)
    alpha2 = np.zeros(2)
    n = np.array([C], dtype=np.int32)
    m = np.zeros(1, dtype=np.int32)
    info = np.zeros(1, dtype=np.int32)
    alpha = np.zeros(1)
    beta = np.zeros(1)
    for i in range(R):
        # sigma is symmetric except where P (LAPACK's lower = the C array's upper triangle)
        # holds nothing: its C upper triangle is what dpotrf reads
        schur_block(winv[i], we[i], g[i], db[i], g_b * g_b, p_prev, i == 0, sigma, h, g_d)
        for k in range(C):
            H[i, k] = h[k]
        _dpotrf(lower.ctypes, n.ctypes, sigma.ctypes, n.ctypes, info.ctypes)
        if info[0] != 0:
            return G, i
        if invert_lower(sigma, C, chars, ints, alpha2) != 0:
            return G, i
        _dlauum(lower.ctypes, n.ctypes, sigma.ctypes, n.ctypes, info.ctypes)
        if info[0] != 0:
            return G, i
        m[0] = i + 1
        alpha[0] = g_b if i < R - 1 else g_s
        # G[:i+1] = alpha * P_i H[:i+1] (Fortran: the C x (i+1) matrices H^T, G^T)
        _dsymm(
            left.ctypes,
            lower.ctypes,
            n.ctypes,
            m.ctypes,
            alpha.ctypes,
            sigma.ctypes,
            n.ctypes,
            H.ctypes,
            n.ctypes,
            beta.ctypes,
            G.ctypes,
            n.ctypes,
        )
        H, G = G, H
        sigma, p_prev = p_prev, sigma
    return H, -1
