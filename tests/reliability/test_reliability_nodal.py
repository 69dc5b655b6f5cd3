"""The nodal solver is right or says so, over extreme but valid inputs (hypothesis).

Every solve checks its own answer by KCL; here the line solver's answer (or its fallback)
is held to the sparse-LU reference, normwise, and must meet KCL itself."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from xbar.array import CrossbarSolver
from xbar.array.errors import SolverError
from xbar.array.params import CrossbarParams
from xbar.array.reads import kcl_residual


def _log_uniform(lo: float, hi: float):
    return st.floats(np.log10(lo), np.log10(hi)).map(lambda e: float(10.0**e))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    rows=st.integers(1, 10),
    cols=st.integers(1, 10),
    seed=st.integers(0, 2**31),
    g_lo=_log_uniform(1e-9, 1e-3),
    g_span=_log_uniform(1.0, 1e6),
    r_wire=_log_uniform(1e-6, 1e4),
    r_end=_log_uniform(1e-6, 1e4),
    v_scale=_log_uniform(1e-6, 1e3),
)
# two cases a random search once found: 1e-6 ohm wires against 1e4 ohm ends (both solvers
# off the exact answer by ~1e-6, the conditioning's share), and 1e-6 ohm ends (the KCL sum's
# round-off is that of its 1e6 S terms)
@example(rows=1, cols=2, seed=0, g_lo=1e-4, g_span=1.0, r_wire=1e-6, r_end=1e4, v_scale=10.0)
@example(rows=1, cols=1, seed=1, g_lo=1e-4, g_span=1.0, r_wire=1e4, r_end=1e-6, v_scale=1.0)
def test_solves_meet_kcl_and_the_sparse_reference(
    rows, cols, seed, g_lo, g_span, r_wire, r_end, v_scale
):
    rng = np.random.default_rng(seed)
    g = g_lo * g_span ** rng.random((rows, cols))
    v = v_scale * rng.uniform(-1.0, 1.0, (2, rows))
    p = CrossbarParams(
        rows=rows,
        cols=cols,
        r_wire_row_ohm=r_wire,
        r_wire_col_ohm=r_wire,
        r_driver_ohm=r_end,
        r_sense_ohm=r_end,
    )
    try:
        res = CrossbarSolver(p, g).solve(v)
    except SolverError:
        return  # refused: allowed, the solver says so
    ref = CrossbarSolver(p, g, method="sparse").solve(v)
    scale = np.abs(ref.currents_A).max() + 1e-300
    # what double precision can promise: a relative error of about kappa * eps, kappa the
    # spread of the branch conductances (cells, wires, ends) that bounds the system's condition
    g_branches = np.array([g.min(), g.max(), 1.0 / r_wire, 1.0 / r_end])
    kappa = g_branches.max() / g_branches.min()
    eps = np.finfo(float).eps
    assert np.abs(res.currents_A - ref.currents_A).max() <= max(1e-6, 10 * kappa * eps) * scale
    resid = np.abs(kcl_residual(p, g, v, res)).max()
    i_scale = max(scale, np.abs(v).max() / (r_end + r_wire))
    # the KCL sum's own round-off is that of its largest terms, g_max |v|
    assert resid <= 1e-6 * i_scale + 100 * eps * g_branches.max() * np.abs(v).max()
