"""Damped Newton on the line solver: reads of nonlinear cells on an array with all wires > 0.

Each Newton step solves the line-structured system (:class:`~xbar.array.linesolver.LineSolver`)
whose cell conductances are the cells' small-signal ``dI/dV`` at the current iterate,
with the node KCL residual (:func:`~xbar.array.reads.kcl_terms`) on the right.  The step
is halved until the residual's 2-norm, less each node's rounding floor, does not grow
(as in :func:`xbar.array.network.solve_nonlinear`, the sparse path's Newton).
"""

from __future__ import annotations

import numpy as np

from xbar.array import network as _net
from xbar.array.errors import ConvergenceError
from xbar.array.linesolver import LineSolver, LineSolverFailure, line_params
from xbar.array.params import CrossbarParams
from xbar.array.reads import kcl_terms


def newton_lines(
    params: CrossbarParams,
    law,
    g_S: np.ndarray,
    v: np.ndarray,
    *,
    rtol: float,
    vtol_V: float,
    abstol_A: float,
    max_iter: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Damped Newton per read; each Jacobian is the line system with the cells' dI/dV.

    Parameters
    ----------
    params
        The array; word- and bit-line segment resistances > 0 (a zero driver or sense
        resistance is handled as :func:`~xbar.array.linesolver.line_params` says).
    law
        The cell-element law (:func:`~xbar.array.reads.element_law`), with ``current``
        and ``didv``.
    g_S
        ``(rows, cols)`` cell conductances, S.
    v
        ``(reads, rows)`` driver voltages, V (checked).
    rtol
        Tolerance of each line solve (:class:`~xbar.array.linesolver.LineSolver`).
    vtol_V
        Newton stops when every update is below this voltage (and KCL holds to 1e-12 of
        the largest element current plus ``abstol_A`` above each node's rounding floor).
    abstol_A
        Absolute KCL tolerance, A.
    max_iter
        Newton iteration limit per read.

    Returns
    -------
    W, B : ndarray, shape (reads, rows, cols)
        Word and bit node voltages, V.
    I : ndarray, shape (reads, cols)
        Column currents into the sense amplifiers, A.
    iterations : int
        The most Newton iterations any read needed.

    Raises
    ------
    LineSolverFailure
        When the line solver cannot solve a Jacobian (the caller falls back to sparse LU).
    ConvergenceError
        When a read does not converge in ``max_iter`` steps.
    """
    p = line_params(params)
    R, C = p.shape
    g = g_S

    def line_solver(gd):
        try:
            return LineSolver(p, gd, rtol=rtol)
        except ConvergenceError as exc:  # pragma: no cover - factorisation is direct
            raise LineSolverFailure(exc) from None

    def line_solve(ls, bw, bb):
        try:
            return ls.solve(bw, bb)
        except ConvergenceError as exc:
            raise LineSolverFailure(exc) from None

    ls0 = line_solver(law.didv(g, np.zeros_like(g)))
    floor_w = 64 * np.finfo(float).eps * ls0.dw_wire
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
        fw, fb = kcl_terms(p, law, g, vk, w, b)
        for it in range(1, max_iter + 1):
            jac = line_solver(law.didv(g, (w - b)[0]))
            dw, db = line_solve(jac, -fw, -fb)
            f0 = excess(fw, fb, vmax[k])
            tol_f = abstol_A + 1e-12 * float(np.max(np.abs(law.current(g, w - b)), initial=0.0))
            step = 1.0
            for _ in range(40):
                wn, bn = w + step * dw, b + step * db
                fwn, fbn = kcl_terms(p, law, g, vk, wn, bn)
                small = step * max(np.max(np.abs(dw)), np.max(np.abs(db))) <= vtol_V
                fn = excess(fwn, fbn, vmax[k])
                if fn <= f0 or fn <= tol_f or small:
                    break
                step *= 0.5
            w, b, fw, fb = wn, bn, fwn, fbn
            step_max = step * float(max(np.max(np.abs(dw)), np.max(np.abs(db))))
            scale = float(np.max(np.abs(law.current(g, w - b)), initial=0.0))
            # KCL residual beyond what rounding allows at each node (a node held by a
            # huge conductance, a zero driver or sense resistance, has a large floor)
            tol_a = abstol_A + 1e-12 * scale
            res = float(
                max(
                    np.max(np.abs(fw) - floor_w * vmax[k]),
                    np.max(np.abs(fb) - floor_b * vmax[k]),
                )
            )
            if step_max <= vtol_V and res <= tol_a:
                worst = max(worst, it)
                break
        else:
            raise ConvergenceError(
                f"Newton iterations did not converge in {max_iter} steps for read "
                f"{k}: last update {step_max:.3e} V (tolerance {vtol_V:.1e} V), "
                f"KCL residual {res:.3e} A above its rounding floor; lower the read voltage or "
                "raise max_newton",
                iterations=max_iter,
            )
        W[k], B[k] = w[0], b[0]
    return W, B, ls0.g_s * B[:, R - 1, :], worst
