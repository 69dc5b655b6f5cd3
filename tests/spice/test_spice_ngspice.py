"""Nodal solver against ngspice on random arrays (max relative column-current difference <= 1e-9).

Without ngspice these tests skip with the reason; with ``XBAR_REQUIRE_NGSPICE=1``
(CI) a missing ngspice is a failure instead.
"""

from __future__ import annotations

import os
import subprocess

import numpy as np
import pytest

from xbar.array import CrossbarParams, CrossbarSolver, SinhIV
from xbar.spice import (
    INSTALL_HINT,
    available,
    crossbar_netlist,
    find_program,
    read_raw,
    solve_ngspice,
)

pytestmark = pytest.mark.ngspice


@pytest.fixture(scope="module", autouse=True)
def _ngspice():
    if not available():
        if os.environ.get("XBAR_REQUIRE_NGSPICE") == "1":
            pytest.fail(f"XBAR_REQUIRE_NGSPICE=1 but ngspice is not available: {INSTALL_HINT}")
        pytest.skip(f"ngspice is not available: {INSTALL_HINT}")


def _require_program():
    """The ``ngspice`` program: a failure under XBAR_REQUIRE_NGSPICE=1, else a skip."""
    if find_program() is None:
        msg = f"the ngspice program is not on PATH (only the shared library is): {INSTALL_HINT}"
        if os.environ.get("XBAR_REQUIRE_NGSPICE") == "1":
            pytest.fail(f"XBAR_REQUIRE_NGSPICE=1 but {msg}")
        pytest.skip(msg)


def _rel(a, b):
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-30)))


@pytest.mark.slow
@pytest.mark.parametrize("topology", ["1R", "1T1R"])
@pytest.mark.parametrize("n", [3, 17, 64])
def test_nodal_agrees_with_ngspice(topology, n):
    rng = np.random.default_rng(1000 + n)
    p = CrossbarParams(n, n, topology, 2.5, 2.5, 1.0, 1.0, 1000.0)
    g = rng.uniform(1e-6, 1e-4, (n, n))
    v = rng.uniform(0.0, 0.3, n)
    nodal = CrossbarSolver(p, g).solve(v)
    spice = solve_ngspice(p, g, v)
    assert _rel(nodal.currents_A, spice.currents_A) <= 1e-9
    np.testing.assert_allclose(nodal.w_V, spice.w_V, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(nodal.b_V, spice.b_V, rtol=1e-8, atol=1e-15)


def test_rectangular_array_subprocess_backend():
    _require_program()
    rng = np.random.default_rng(5)
    p = CrossbarParams(9, 23, "1R", 1.0, 4.0, 2.0, 0.5)
    g = rng.uniform(1e-6, 1e-4, (9, 23))
    v = rng.uniform(-0.2, 0.2, (2, 9))
    spice = solve_ngspice(p, g, v, backend="subprocess")
    assert _rel(CrossbarSolver(p, g).read(v), spice.currents_A) <= 1e-9


@pytest.mark.parametrize("r", [(2.0, 0.0, 0.0, 1.0), (2.0, 3.0, 0.0, 0.0)])
def test_zero_resistances_agree(r):
    rng = np.random.default_rng(6)
    p = CrossbarParams(6, 5, "1R", *r)
    g = rng.uniform(1e-6, 1e-4, (6, 5))
    v = rng.uniform(0.0, 0.3, 6)
    assert _rel(CrossbarSolver(p, g).read(v), solve_ngspice(p, g, v).currents_A[0]) <= 1e-9


@pytest.mark.parametrize("topology", ["1R", "1T1R"])
def test_nonlinear_cells_agree(topology):
    rng = np.random.default_rng(7)
    p = CrossbarParams(8, 6, topology, 2.5, 2.5, 1.0, 1.0, 1000.0)
    g = rng.uniform(1e-6, 1e-4, (8, 6))
    v = rng.uniform(0.2, 0.6, 8)
    iv = SinhIV(0.25)
    nodal = CrossbarSolver(p, g, iv=iv).read(v)
    spice = solve_ngspice(p, g, v, iv=iv).currents_A[0]
    assert _rel(nodal, spice) <= 1e-9


def test_exported_file_runs_unmodified_in_batch_mode(tmp_path):
    _require_program()
    rng = np.random.default_rng(8)
    p = CrossbarParams(5, 4, "1T1R", 2.5, 2.5, 1.0, 1.0, 500.0)
    g = rng.uniform(1e-6, 1e-4, (5, 4))
    v = rng.uniform(0.0, 0.3, 5)
    cir = tmp_path / "FILE.cir"
    cir.write_text(crossbar_netlist(p, g, v).render())
    subprocess.run(
        ["ngspice", "-b", "-r", "out.raw", "FILE.cir"],
        cwd=tmp_path,
        check=True,
        capture_output=True,
    )
    plot = read_raw(tmp_path / "out.raw")[0]
    got = np.array([plot.vector(f"i(vsense_{j})")[0] for j in range(4)])
    assert _rel(CrossbarSolver(p, g).read(v), got) <= 1e-9


def test_1t1r_rows_off_agree():
    rng = np.random.default_rng(9)
    p = CrossbarParams(7, 5, "1T1R", 2.5, 2.5, 1.0, 1.0, 800.0)
    g = rng.uniform(1e-6, 1e-4, (7, 5))
    v = rng.uniform(0.0, 0.3, 7)
    on = np.array([True, False, True, True, False, True, True])
    nodal = CrossbarSolver(p, g, rows_on=on).read(v)
    assert _rel(nodal, solve_ngspice(p, g, v, rows_on=on).currents_A[0]) <= 1e-9


def test_auto_backend_falls_back_to_the_subprocess_without_the_library(monkeypatch):
    _require_program()
    from xbar.spice import ngspice

    calls = []
    run = ngspice._run_subprocess
    monkeypatch.setattr(ngspice, "_shared", lambda: None)  # the library search finds nothing
    monkeypatch.setattr(
        ngspice, "_run_subprocess", lambda *a, **kw: calls.append(1) or run(*a, **kw)
    )
    rng = np.random.default_rng(10)
    p = CrossbarParams(4, 3, "1T1R", 2.5, 2.5, 1.0, 1.0, 700.0)
    g = rng.uniform(1e-6, 1e-4, (4, 3))
    v = rng.uniform(0.0, 0.3, 4)
    spice = solve_ngspice(p, g, v)
    assert calls, "the subprocess backend was not used"
    assert _rel(CrossbarSolver(p, g).read(v), spice.currents_A[0]) <= 1e-9


@pytest.mark.parametrize("backend", ["auto", "subprocess"])
@pytest.mark.parametrize("n", [5, 32])
def test_1t1r_with_ideal_switches_agrees(n, backend):
    """r_access_on = 0 is an ideal switch in both backends (no xa_ element in the netlist)."""
    if backend == "subprocess":
        _require_program()
    rng = np.random.default_rng(11 + n)
    p = CrossbarParams(n, n, "1T1R", 2.5, 2.5, 1.0, 1.0, 0.0)
    g = rng.uniform(1e-6, 1e-4, (n, n))
    v = rng.uniform(0.0, 0.3, n)
    assert "xa_" not in crossbar_netlist(p, g, v).render()
    nodal = CrossbarSolver(p, g).read(v)
    assert _rel(nodal, solve_ngspice(p, g, v, backend=backend).currents_A[0]) <= 1e-9
