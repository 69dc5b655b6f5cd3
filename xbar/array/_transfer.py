"""The wide transfer-matrix sweep as one compiled kernel that runs without the GIL.

:meth:`xbar.array.linesolver.LineSolver._transfer_sweep_wide` eliminates a crossbar row by row:
per row a dense ``cols x cols`` Schur complement (:func:`xbar.array._lines.schur_block`), its
Cholesky factor and inverse (LAPACK ``dpotrf``, ``dpotri``) and the inverse applied to every
input's injection so far (BLAS ``dsymm``).  Called through SciPy's Python wrappers each of
those holds the GIL, so the tiles of a tiled store could only be solved one after another.
Here the whole sweep is one numba kernel compiled with ``nogil=True`` that calls the same
LAPACK and BLAS routines through SciPy's Cython exports (``scipy.linalg.cython_lapack``,
``cython_blas``), registered once as symbols for LLVM so that the kernel is cached on disk
like every other; threads then solve tiles side by side
(:func:`xbar.array.nodal.transfer_matrices`).

Every matrix is kept as a C-order array whose transpose is the Fortran matrix LAPACK sees;
the Schur complements are symmetric, so only which triangle is valid needs care: LAPACK's
lower triangle (``uplo = 'L'``) is the C array's upper one.
"""

from __future__ import annotations

import llvmlite.binding as llvm
import numpy as np
from numba import njit, types
from numba.extending import get_cython_function_address

from xbar.array._lines import schur_block

_ROUTINES = (
    ("scipy.linalg.cython_lapack", "dpotrf"),
    ("scipy.linalg.cython_lapack", "dpotri"),
    ("scipy.linalg.cython_blas", "dsymm"),
)
for _module, _name in _ROUTINES:
    llvm.add_symbol("xbar_" + _name, get_cython_function_address(_module, _name))

_vp = types.voidptr
_dpotrf = types.ExternalFunction("xbar_dpotrf", types.void(*(_vp,) * 5))
_dpotri = types.ExternalFunction("xbar_dpotri", types.void(*(_vp,) * 5))
_dsymm = types.ExternalFunction("xbar_dsymm", types.void(*(_vp,) * 12))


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
    # two Schur buffers in turn: dpotrf and dpotri overwrite Sigma_i with P_i in place, and
    # Sigma_{i+1} is built from P_i into the other
    sigma = np.empty((C, C))
    p_prev = np.empty((C, C))
    h = np.empty(C)
    # the injections carried so far, one C-vector per input (rows of these C arrays): the
    # product P_i H goes from one buffer into the other
    H = np.zeros((R, C))
    G = np.zeros((R, C))
    lower = np.array([ord("L")], dtype=np.uint8)
    left = np.array([ord("L")], dtype=np.uint8)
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
        _dpotri(lower.ctypes, n.ctypes, sigma.ctypes, n.ctypes, info.ctypes)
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
