"""The nodal solver: closed-form cases, the ideal limit, KCL, reciprocity, direct agreement."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from xbar.array import (
    ConvergenceError,
    CrossbarParams,
    CrossbarSolver,
    SinhIV,
    ideal_read,
    kcl_residual,
)
from xbar.errors import DataError


def _params(r, c, topo="1R", rw=2.5, rc=2.5, rd=1.0, rs=1.0, ron=1000.0):
    return CrossbarParams(r, c, topo, rw, rc, rd, rs, ron)


def _rand(rng, r, c, n=3):
    return rng.uniform(1e-6, 1e-4, (r, c)), rng.uniform(-0.3, 0.3, (n, r))


# --------------------------------------------------------------------- ideal limit


@pytest.mark.parametrize("shape", [(1, 1), (3, 5), (16, 8)])
def test_zero_wire_resistance_gives_gt_v(shape):
    rng = np.random.default_rng(0)
    g, v = _rand(rng, *shape)
    p = CrossbarParams(*shape, "1R")
    # an independent reference: each column current summed cell by cell, exactly rounded
    exact = np.array(
        [
            [math.fsum(v[k, i] * g[i, j] for i in range(shape[0])) for j in range(shape[1])]
            for k in range(v.shape[0])
        ]
    )
    assert CrossbarSolver(p, g).method == "ideal"
    for method in ("auto", "sparse"):
        i = CrossbarSolver(p, g, method=method).read(v)
        np.testing.assert_allclose(i, exact, rtol=1e-12, atol=0)
    np.testing.assert_allclose(ideal_read(g, v), exact, rtol=1e-14)


def test_small_wire_resistance_tends_to_ideal():
    rng = np.random.default_rng(1)
    g, v = _rand(rng, 32, 32, n=1)
    v = np.abs(v)
    i = CrossbarSolver(_params(32, 32, rw=1e-6, rc=1e-6, rd=1e-6, rs=1e-6), g).read(v)
    np.testing.assert_allclose(i, v @ g, rtol=1e-6)


# --------------------------------------------------------------------- closed forms


@pytest.mark.parametrize("topo", ["1R", "1T1R"])
def test_one_by_one_by_hand(topo):
    g, vin, rd, rs, ron = 4e-5, 0.25, 3.0, 7.0, 1500.0
    p = _params(1, 1, topo, rd=rd, rs=rs, ron=ron)
    r_cell = 1 / g + (ron if topo == "1T1R" else 0.0)
    expected = vin / (rd + r_cell + rs)
    for method in ("lines", "sparse"):
        i = CrossbarSolver(p, np.array([[g]]), method=method).read(np.array([vin]))
        assert i[0] == pytest.approx(expected, rel=1e-14)


def test_one_by_two_ladder_by_hand():
    g0, g1, rd, rw, rs, vin = 2e-4, 5e-5, 2.0, 10.0, 4.0, 0.3
    r0 = 1 / g0 + rs
    r1 = rw + 1 / g1 + rs
    par = r0 * r1 / (r0 + r1)
    i_tot = vin / (rd + par)
    v_w0 = vin - i_tot * rd
    expected = [v_w0 / r0, v_w0 / r1]
    for method in ("lines", "sparse"):
        i = CrossbarSolver(_params(1, 2, rw=rw, rd=rd, rs=rs), np.array([[g0, g1]]), method=method)
        np.testing.assert_allclose(i.read(np.array([vin])), expected, rtol=1e-13)


def test_two_by_two_bit_ladder_by_cramer():
    # ideal word lines (V0, V1 at every word node); each bit line is a two-node ladder
    g = np.array([[3e-5, 8e-5], [6e-5, 1e-5]])
    rb, rs = 5.0, 2.0
    v0, v1 = 0.2, -0.1
    p = CrossbarParams(2, 2, "1R", 0.0, rb, 0.0, rs)
    gb, gs = 1 / rb, 1 / rs
    expected = []
    for j in range(2):
        a11, a12, a22 = gb + g[0, j], -gb, gb + gs + g[1, j]
        f1, f2 = g[0, j] * v0, g[1, j] * v1
        det = a11 * a22 - a12 * a12
        b1 = (a22 * f1 - a12 * f2) / det  # noqa: F841 - the top node, for completeness
        b2 = (a11 * f2 - a12 * f1) / det
        expected.append(gs * b2)
    i = CrossbarSolver(p, g).read(np.array([v0, v1]))
    np.testing.assert_allclose(i, expected, rtol=1e-12, atol=1e-13 * max(map(abs, expected)))


def test_two_by_two_full_parasitics_hand_assembled():
    g = np.array([[3e-5, 8e-5], [6e-5, 1e-5]])
    rw, rb, rd, rs = 2.0, 3.0, 1.5, 0.5
    v = np.array([0.3, 0.1])
    # unknowns: w00 w01 w10 w11 b00 b01 b10 b11, written out by hand
    gw, gb, gd, gs = 1 / rw, 1 / rb, 1 / rd, 1 / rs
    a, b_, c, d = g[0, 0], g[0, 1], g[1, 0], g[1, 1]
    K = np.array(
        [
            [gd + gw + a, -gw, 0, 0, -a, 0, 0, 0],
            [-gw, gw + b_, 0, 0, 0, -b_, 0, 0],
            [0, 0, gd + gw + c, -gw, 0, 0, -c, 0],
            [0, 0, -gw, gw + d, 0, 0, 0, -d],
            [-a, 0, 0, 0, a + gb, 0, -gb, 0],
            [0, -b_, 0, 0, 0, b_ + gb, 0, -gb],
            [0, 0, -c, 0, -gb, 0, c + gb + gs, 0],
            [0, 0, 0, -d, 0, -gb, 0, d + gb + gs],
        ]
    )
    f = np.array([gd * v[0], 0, gd * v[1], 0, 0, 0, 0, 0])
    x = np.linalg.solve(K, f)
    expected = gs * x[[6, 7]]
    for method in ("lines", "sparse"):
        res = CrossbarSolver(_params(2, 2, rw=rw, rc=rb, rd=rd, rs=rs), g, method=method).solve(v)
        np.testing.assert_allclose(res.currents_A[0], expected, rtol=1e-13)
        np.testing.assert_allclose(res.w_V[0].ravel(), x[:4], rtol=1e-13)
        np.testing.assert_allclose(res.b_V[0].ravel(), x[4:], rtol=1e-12)


# --------------------------------------------------------------------- exactness


@pytest.mark.parametrize("topo", ["1R", "1T1R"])
@pytest.mark.parametrize("shape", [(1, 7), (9, 1), (24, 17), (64, 64)])
def test_fast_solver_matches_sparse_lu(topo, shape):
    rng = np.random.default_rng(hash(shape) % 2**32)
    g, v = _rand(rng, *shape)
    p = _params(*shape, topo)
    fast = CrossbarSolver(p, g)
    assert fast.method == "lines"
    ref = CrossbarSolver(p, g, method="sparse").read(v)
    np.testing.assert_allclose(fast.read(v), ref, rtol=1e-11, atol=1e-22)


def test_kcl_holds_at_every_node():
    rng = np.random.default_rng(2)
    g, v = _rand(rng, 40, 30)
    p = _params(40, 30)
    res = CrossbarSolver(p, g).solve(v)
    k = kcl_residual(p, g, v, res)
    assert k.shape == (3, 2, 40, 30)
    scale = np.abs(res.currents_A).max()
    assert np.abs(k).max() <= 1e-11 * scale


def test_reciprocity_under_mirror_transposition():
    # drive bit line C-1-a and sense word line R-1-b of the mirrored array: T' = T[::-1, ::-1].T
    rng = np.random.default_rng(3)
    g, _ = _rand(rng, 12, 20)
    p = _params(12, 20, rw=2.0, rc=3.0, rd=1.0, rs=4.0)
    pm = _params(20, 12, rw=3.0, rc=2.0, rd=4.0, rs=1.0)
    t = CrossbarSolver(p, g).transfer_matrix()
    tm = CrossbarSolver(pm, g[::-1, ::-1].T).transfer_matrix()
    np.testing.assert_allclose(tm, t[::-1, ::-1].T, rtol=1e-11)


def test_uniform_array_symmetric_scaling():
    # conductances x k and resistances / k scale every current by k
    rng = np.random.default_rng(4)
    g, v = _rand(rng, 10, 10)
    i1 = CrossbarSolver(_params(10, 10), g).read(v)
    i2 = CrossbarSolver(_params(10, 10, rw=0.25, rc=0.25, rd=0.1, rs=0.1), 10 * g).read(v)
    np.testing.assert_allclose(i2, 10 * i1, rtol=1e-12)


def test_transfer_matrix_gives_the_reads():
    rng = np.random.default_rng(5)
    g, v = _rand(rng, 30, 20, n=5)
    s = CrossbarSolver(_params(30, 20), g)
    direct = s.read(v)
    t = s.transfer_matrix()
    np.testing.assert_allclose(v @ t, direct, rtol=1e-11, atol=1e-22)
    np.testing.assert_allclose(s.read(v), direct, rtol=1e-11, atol=1e-22)  # now via T
    # the batched CG route of the transfer matrix agrees with the direct block elimination
    np.testing.assert_allclose(s._lines.read(np.eye(30)), t, rtol=1e-10, atol=1e-22)


@pytest.mark.parametrize("n", [1, 5, 32, 33, 64, 102, 203])
def test_blocked_triangular_inverse_is_the_inverse(n):
    # the halving reaches one, two and three levels below TRTRI_BLOCK = 32
    from xbar.array._transfer import invert_lower

    rng = np.random.default_rng(n)
    lower = np.tril(rng.uniform(-1, 1, (n, n))) + n * np.eye(n)
    a = np.array(lower.T, order="C")  # the C array whose transpose LAPACK sees
    other = np.tril(np.ones((n, n), dtype=bool), -1)  # LAPACK's upper triangle: untouched
    before = a.copy()
    chars = np.array([ord("L"), ord("N"), ord("R")], dtype=np.uint8)
    info = invert_lower(a, n, chars, np.zeros(5, dtype=np.int32), np.zeros(2))
    assert info == 0
    np.testing.assert_allclose(np.triu(a).T @ lower, np.eye(n), atol=1e-13)
    np.testing.assert_array_equal(a[other], before[other])


def test_wide_transfer_matrix_with_many_columns_gives_the_reads():
    # cols > 2 * 32: the Schur inverses go through the blocked triangular inverse
    rng = np.random.default_rng(12)
    g, v = _rand(rng, 45, 70, n=3)
    s = CrossbarSolver(_params(45, 70), g)
    direct = s._lines.read(np.eye(45))
    np.testing.assert_allclose(s.transfer_matrix(), direct, rtol=1e-10, atol=1e-22)
    ref = CrossbarSolver(_params(45, 70), g, method="sparse").read(v)
    np.testing.assert_allclose(v @ s.transfer_matrix(), ref, rtol=1e-10)


def test_update_columns_equals_rebuild():
    rng = np.random.default_rng(6)
    g, v = _rand(rng, 20, 24)
    s = CrossbarSolver(_params(20, 24, "1T1R"), g)
    s.transfer_matrix()
    g2 = g.copy()
    g2[:, [3, 17]] = rng.uniform(1e-6, 1e-4, (20, 2))
    s.update_columns([3, 17], g2[:, [3, 17]])
    ref = CrossbarSolver(_params(20, 24, "1T1R"), g2).read(v)
    np.testing.assert_allclose(s.read(v), ref, rtol=1e-11)


def test_single_read_shape_and_zero_cells():
    g = np.zeros((4, 3))
    g[1, 2] = 1e-5
    s = CrossbarSolver(_params(4, 3), g)
    i = s.read(np.ones(4))
    assert i.shape == (3,)
    assert i[0] == 0 and i[1] == 0 and 0 < i[2] < 1e-5


def test_bad_inputs_are_refused_with_field_names():
    p = _params(2, 3)
    with pytest.raises(DataError, match=r"g_S must have shape \(rows, cols\) = \(2, 3\)"):
        CrossbarSolver(p, np.ones((3, 2)))
    with pytest.raises(DataError, match="g_S must be finite"):
        CrossbarSolver(p, np.full((2, 3), np.nan))
    with pytest.raises(DataError, match="g_S must be >= 0"):
        CrossbarSolver(p, -np.ones((2, 3)))
    s = CrossbarSolver(p, np.full((2, 3), 1e-5))
    with pytest.raises(DataError, match="v_V must have shape"):
        s.read(np.ones(3))


# --------------------------------------------------------------------- nonlinear cells


@pytest.mark.parametrize("topo", ["1R", "1T1R"])
def test_newton_sinh_matches_sparse_newton_and_kcl(topo):
    rng = np.random.default_rng(7)
    g, v = _rand(rng, 12, 9, n=2)
    v = 3 * np.abs(v)
    p = _params(12, 9, topo)
    iv = SinhIV(0.25)
    fast = CrossbarSolver(p, g, iv=iv).solve(v)
    ref = CrossbarSolver(p, g, iv=iv, method="sparse").solve(v)
    assert fast.iterations >= 2
    np.testing.assert_allclose(fast.currents_A, ref.currents_A, rtol=1e-10)
    k = kcl_residual(p, g, v, fast, iv=iv)
    assert np.abs(k).max() <= 1e-11 * np.abs(fast.currents_A).max()
    # a sinh cell conducts more than its ohmic small-signal twin
    lin = CrossbarSolver(p, g).read(v)
    assert np.all(np.abs(fast.currents_A) >= np.abs(lin) * (1 - 1e-12))


def test_newton_failure_is_reported():
    rng = np.random.default_rng(8)
    g, v = _rand(rng, 6, 6, n=1)
    s = CrossbarSolver(_params(6, 6), g, iv=SinhIV(0.05), max_newton=1)
    with pytest.raises(ConvergenceError, match="did not converge in 1 steps"):
        s.read(3 * v)


def test_nonlinear_has_no_transfer_matrix():
    s = CrossbarSolver(_params(2, 2), np.full((2, 2), 1e-5), iv=SinhIV(0.2))
    with pytest.raises(ValueError, match="no transfer matrix"):
        s.transfer_matrix()


# --------------------------------------------------------------------- properties


@settings(max_examples=25, deadline=None)
@given(
    rows=st.integers(1, 12),
    cols=st.integers(1, 12),
    seed=st.integers(0, 2**31 - 1),
    r_wire=st.floats(0.01, 50.0),
    r_end=st.floats(0.01, 50.0),
)
def test_property_bounds_and_kcl(rows, cols, seed, r_wire, r_end):
    rng = np.random.default_rng(seed)
    g = rng.uniform(0, 1e-3, (rows, cols))
    v = rng.uniform(0, 0.5, (2, rows))
    p = _params(rows, cols, rw=r_wire, rc=r_wire * 0.7, rd=r_end, rs=r_end * 1.3)
    res = CrossbarSolver(p, g).solve(v)
    ideal = v @ g
    # positivity (K^-1 >= 0) and the maximum principle: every node within [0, max V]
    vmax = v.max(axis=1)[:, None, None] * (1 + 1e-12) + 1e-15
    assert np.all(res.currents_A >= -1e-18)
    assert np.all((res.w_V >= -1e-15) & (res.w_V <= vmax))
    assert np.all((res.b_V >= -1e-15) & (res.b_V <= vmax))
    k = kcl_residual(p, g, v, res)
    assert np.abs(k).max() <= 1e-10 * max(np.abs(ideal).max(), 1e-12)


@settings(max_examples=20, deadline=None)
@given(rows=st.integers(1, 10), cols=st.integers(1, 10), seed=st.integers(0, 2**31 - 1))
def test_property_linearity_and_determinism(rows, cols, seed):
    rng = np.random.default_rng(seed)
    g = rng.uniform(1e-6, 1e-4, (rows, cols))
    v1, v2 = rng.uniform(-1, 1, (2, rows))
    s = CrossbarSolver(_params(rows, cols, "1T1R"), g)
    a, b = 0.7, -1.9
    np.testing.assert_allclose(
        s.read(a * v1 + b * v2), a * s.read(v1) + b * s.read(v2), rtol=1e-9, atol=1e-20
    )
    again = CrossbarSolver(_params(rows, cols, "1T1R"), g).read(v1)
    np.testing.assert_array_equal(again, s.read(v1))


@pytest.mark.slow
def test_parallel_kernels_agree(tmp_path):
    # XBAR_PARALLEL=1 is read at import: run the parallel build in a fresh interpreter
    import os
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "from xbar.array import CrossbarParams, CrossbarSolver\n"
        "rng = np.random.default_rng(0)\n"
        "p = CrossbarParams(70, 73, '1R', 2.5, 2.5, 1.0, 1.0)\n"
        "g = rng.uniform(1e-6, 1e-4, (70, 73)); v = rng.uniform(0, .2, (3, 70))\n"
        "s = CrossbarSolver(p, g)\n"
        "ref = CrossbarSolver(p, g, method='sparse').read(v)\n"
        "e1 = np.max(np.abs(s.read(v) - ref) / np.abs(ref))\n"
        "e2 = np.max(np.abs(v @ s.transfer_matrix() - ref) / np.abs(ref))\n"
        "print(e1, e2)\n"
        "assert e1 < 1e-11 and e2 < 1e-11\n"
    )
    env = dict(os.environ, XBAR_PARALLEL="1")
    proc = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_1t1r_rows_off_are_isolated():
    rng = np.random.default_rng(9)
    g, v = _rand(rng, 8, 6)
    p = _params(8, 6, "1T1R")
    on = np.ones(8, bool)
    on[[1, 4]] = False
    gated = CrossbarSolver(p, g, rows_on=on)
    masked = g.copy()
    masked[~on] = 0.0
    np.testing.assert_allclose(gated.read(v), CrossbarSolver(p, masked).read(v), rtol=1e-13)
    # an off row's input no longer reaches any column
    v2 = v.copy()
    v2[:, 1] += 0.5
    np.testing.assert_allclose(gated.read(v2), gated.read(v), rtol=1e-12)
    with pytest.raises(DataError, match="topology 1T1R"):
        CrossbarSolver(_params(8, 6), g, rows_on=on)


@pytest.mark.parametrize(("rd", "rs"), [(0.0, 1.0), (1.0, 0.0), (0.0, 0.0)])
@pytest.mark.parametrize("topo", ["1R", "1T1R"])
def test_zero_driver_or_sense_on_the_fast_solver(rd, rs, topo):
    rng = np.random.default_rng(10)
    g, v = _rand(rng, 20, 13)
    p = _params(20, 13, topo, rd=rd, rs=rs)
    fast = CrossbarSolver(p, g)
    assert fast.method == "lines"
    ref = CrossbarSolver(p, g, method="sparse")
    np.testing.assert_allclose(fast.read(v), ref.read(v), rtol=1e-11)
    np.testing.assert_allclose(v @ fast.transfer_matrix(), ref.read(v), rtol=1e-11)
    iv = SinhIV(0.25)
    nl = CrossbarSolver(p, g, iv=iv).read(3 * np.abs(v))
    np.testing.assert_allclose(
        nl, CrossbarSolver(p, g, iv=iv, method="sparse").read(3 * np.abs(v)), rtol=1e-10
    )


# --------------------------------------------------------------------- stiff wires, CG fallback


def _extended_precision_currents(p, g, v):
    """Column currents from sparse LU refined with branch-by-branch residuals in long double."""
    from xbar.array import network as net_mod

    net = net_mod.build_network(p)
    s = net_mod.SparseSystem(net, g)
    vt = net.terminal_voltages(v, np.zeros((v.shape[0], p.cols)))
    a, b, gb = s.br_a, s.br_b, s.br_g.astype(np.longdouble)
    nf, free = net.n_free, np.flatnonzero(np.isin(np.arange(net.n_free), s.keep))
    out = []
    for k in range(vt.shape[0]):
        x = np.zeros(nf + p.rows + p.cols, np.longdouble)
        x[nf:] = vt[k]
        for _ in range(8):
            i = gb * (x[a] - x[b])
            f = np.zeros_like(x)
            np.add.at(f, a, i)
            np.subtract.at(f, b, i)
            x[free] += s.lu.solve(-f[free].astype(float)).astype(np.longdouble)
        i = (gb * (x[a] - x[b]))[None].astype(float)
        out.append(net_mod.terminal_currents(net, x[None].astype(float), a, b, i)[0, p.rows :])
    return np.array(out)


@pytest.mark.parametrize("r_wire", [1e-5, 1e-4])
def test_stiff_wires_converge_on_the_line_solver(r_wire):
    """Wires 1e9-1e10 times the cells: the CG test is a normwise backward error, so rounding
    in S·x (above any relative residual there) does not fail the solve."""
    rng = np.random.default_rng(0)
    g = rng.uniform(1e-6, 1e-4, (64, 64))
    v = rng.uniform(0.0, 0.3, (3, 64))
    p = _params(64, 64, rw=r_wire, rc=r_wire, rd=1.0, rs=1.0)
    s = CrossbarSolver(p, g, method="lines")
    fast = s.read(v)
    assert s.fallback is None and s._lines.last_backward_error <= 1e-13
    ref = CrossbarSolver(p, g, method="sparse").read(v)
    truth = _extended_precision_currents(p, g, v)
    rel = lambda a, b: float(np.max(np.abs(a - b) / np.abs(b)))  # noqa: E731
    assert rel(fast, truth) <= 1e-9
    assert rel(ref, truth) <= 1e-9
    # both direct and iterative paths sit ~5e-10 off the long-double answer at 1e-5 ohm
    # (node voltages of a line agree to 1e-10 of themselves), so they agree to 2e-9 there
    assert rel(fast, ref) <= (1e-9 if r_wire >= 1e-4 else 2e-9)


def test_cg_failure_falls_back_to_sparse_lu_and_says_so(monkeypatch, caplog):
    from xbar.array import nodal

    rng = np.random.default_rng(3)
    g, v = _rand(rng, 12, 9)
    p = _params(12, 9)
    ref = CrossbarSolver(p, g, method="sparse").read(v)

    def fail(self, b_w, b_b, *, max_iter=None):
        raise ConvergenceError("forced for the test", iterations=7)

    monkeypatch.setattr(nodal.LineSolver, "solve", fail)
    s = CrossbarSolver(p, g)
    with caplog.at_level("WARNING", logger="xbar.array.nodal"):
        np.testing.assert_allclose(s.read(v), ref, rtol=1e-12)
    assert s.method == "sparse" and "forced for the test" in s.fallback
    assert "fell back to the sparse LU path" in caplog.text
    res = s.solve(v)
    assert res.method.startswith("sparse (fallback:")


def test_cli_reports_the_fallback(monkeypatch, tmp_path, capsys):
    from xbar.array import nodal
    from xbar.cli import main

    def fail(self, b_w, b_b, *, max_iter=None):
        raise ConvergenceError("forced for the test")

    monkeypatch.setattr(nodal.LineSolver, "solve", fail)
    rng = np.random.default_rng(4)
    np.save(tmp_path / "g.npy", rng.uniform(1e-6, 1e-4, (4, 3)))
    np.save(tmp_path / "v.npy", rng.uniform(0, 0.2, (2, 4)))
    cfg = tmp_path / "a.toml"
    cfg.write_text(
        "[array]\nrows = 4\ncols = 3\nr_wire_row = 2.5\nr_wire_col = 2.5\nr_driver = 1.0\n"
        'r_sense = 1.0\n[cells]\nconductance_file = "g.npy"\n[read]\nvoltages_file = "v.npy"\n'
    )
    assert main(["array", "solve", str(cfg), "--out", str(tmp_path / "o")]) == 0
    assert "xbar: warning: the line solver failed (forced for the test)" in capsys.readouterr().err


# --------------------------------------------------------------------- damped Newton


def test_newton_on_lines_is_damped_and_agrees_with_sparse():
    rng = np.random.default_rng(0)
    g = rng.uniform(1e-6, 1e-4, (32, 32))
    v = rng.uniform(0.0, 1.0, (2, 32))
    p = _params(32, 32)
    iv = SinhIV(0.05)
    lines = CrossbarSolver(p, g, iv=iv, method="lines").solve(v)
    sparse = CrossbarSolver(p, g, iv=iv, method="sparse").solve(v)
    assert lines.method == "lines"
    np.testing.assert_allclose(lines.currents_A, sparse.currents_A, rtol=1e-10)


@pytest.mark.slow
def test_strongly_nonlinear_read_converges_without_overflow(recwarn):
    """v_nl = 0.02 V with reads to 2 V: sinh(V/v_nl) of the small-signal start overflowed and
    SuperLU's bare RuntimeError escaped; now both paths converge (the line path may hand a
    Jacobian it cannot solve to sparse LU, and says so)."""
    rng = np.random.default_rng(0)
    g = rng.uniform(1e-6, 1e-4, (32, 32))
    rng.uniform(0.0, 1.0, (2, 32))  # the milder test's draw, so v is the read measured
    v = rng.uniform(0.0, 2.0, (1, 32))
    p = _params(32, 32)
    iv = SinhIV(0.02)
    sparse = CrossbarSolver(p, g, iv=iv, method="sparse").solve(v)
    lines = CrossbarSolver(p, g, iv=iv, method="lines").solve(v)
    np.testing.assert_allclose(lines.currents_A, sparse.currents_A, rtol=1e-10)
    assert np.all(np.isfinite(sparse.currents_A))
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]


def test_sinh_law_does_not_overflow():
    from xbar.array.iv import SINH_ARG_MAX

    iv = SinhIV(0.01)
    v = np.array([0.1, 100.0, -1e6])
    with np.errstate(over="raise"):
        i = iv.current(1e-4, v)
        d = iv.didv(1e-4, v)
    assert np.all(np.isfinite(i)) and np.all(np.isfinite(d))
    assert i[0] == pytest.approx(1e-4 * 0.01 * np.sinh(10.0), rel=1e-15)  # exact below the clamp
    assert d[1] == pytest.approx(1e-4 * np.cosh(SINH_ARG_MAX), rel=1e-15)
    assert i[2] < 0 < i[1]


def test_singular_sparse_factor_is_a_solver_error(monkeypatch):
    import scipy.sparse.linalg as spl

    from xbar.array import SolverError
    from xbar.array import network as net_mod

    def singular(*a, **kw):
        raise RuntimeError("Factor is exactly singular")

    monkeypatch.setattr(spl, "splu", singular)
    p = _params(3, 2, rw=0.0)
    with pytest.raises(SolverError, match="sparse LU factorisation failed"):
        net_mod.SparseSystem(net_mod.build_network(p), np.full((3, 2), 1e-5))


def test_parallel_twins_are_cached_under_their_own_name(monkeypatch):
    # numba names a cache index by qualified name and first line: a parallel build of the
    # serial function itself would share the serial build's index and load its code
    from xbar.array import _lines

    monkeypatch.setattr(_lines, "_PARALLEL_ON", True)
    monkeypatch.setattr(_lines, "_PARALLEL", {})
    par = _lines.get("solve_rows")
    ser = _lines.solve_rows
    assert par is not ser
    assert par.py_func.__qualname__ == ser.py_func.__qualname__ + "_parallel"
    assert par.py_func.__code__ is ser.py_func.__code__
    assert par.targetoptions.get("parallel") and par._cache._enabled
    # numba internals: the index file each build is saved under
    index = par._cache._cache_file._index_name, ser._cache._cache_file._index_name
    assert index[0] != index[1] and index[0].startswith("_lines.solve_rows_parallel-")


def test_tiles_solved_in_threads_equal_one_after_another(monkeypatch):
    from xbar.array.nodal import transfer_matrices

    rng = np.random.default_rng(11)
    shapes = [(40, 21), (40, 21), (17, 21), (12, 30), (50, 10)]  # wide sweeps, one tall
    solvers = [CrossbarSolver(_params(r, c), _rand(rng, r, c)[0]) for r, c in shapes]
    serial = [CrossbarSolver(s.params, s.g_S).transfer_matrix() for s in solvers]
    monkeypatch.setenv("XBAR_TILE_THREADS", "3")
    threaded = transfer_matrices(solvers)
    for a, b in zip(serial, threaded, strict=True):
        np.testing.assert_array_equal(a, b)
    # and each is the transfer matrix: T's rows are the reads of unit inputs
    r, c = shapes[2]
    np.testing.assert_allclose(
        threaded[2], solvers[2]._lines.read(np.eye(r)), rtol=1e-10, atol=1e-22
    )


@pytest.mark.parametrize("value", ["0", "-2", "two"])
def test_bad_tile_threads_names_the_variable(monkeypatch, value):
    from xbar.array.nodal import worker_threads

    monkeypatch.setenv("XBAR_TILE_THREADS", value)
    from xbar.errors import ConfigError

    with pytest.raises(ConfigError, match="XBAR_TILE_THREADS.*positive integer"):
        worker_threads()
