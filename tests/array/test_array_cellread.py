"""Single-cell reads: sneak paths with floating lines, V/2 and V/3 biasing, 1T1R isolation."""

from __future__ import annotations

import numpy as np
import pytest

from xbar.array import CrossbarParams
from xbar.array.cellread import read_cell
from xbar.array.iv import SinhIV
from xbar.errors import InputError

IDEAL_1R = CrossbarParams(4, 5, "1R")


def _g(seed=0, shape=(4, 5)):
    return np.random.default_rng(seed).uniform(1e-6, 1e-4, shape)


def test_floating_2x2_sneak_path_by_hand():
    g = np.array([[2e-5, 5e-5], [3e-5, 7e-5]])
    v = 0.3
    r = read_cell(CrossbarParams(2, 2, "1R"), g, 0, 0, v, scheme="floating")
    sneak = v / (1 / g[0, 1] + 1 / g[1, 1] + 1 / g[1, 0])
    assert r.current_A == pytest.approx(g[0, 0] * v + sneak, rel=1e-13)
    assert r.cell_current_A == pytest.approx(g[0, 0] * v, rel=1e-13)
    assert r.sneak_A == pytest.approx(sneak, rel=1e-10)


@pytest.mark.parametrize(("scheme", "frac"), [("v/2", 1 / 2), ("v/3", 1 / 3)])
def test_biased_reads_with_ideal_wires(scheme, frac):
    g = _g()
    v = 0.4
    r = read_cell(IDEAL_1R, g, 2, 3, v, scheme=scheme)
    expected = g[2, 3] * v + frac * v * (g[:, 3].sum() - g[2, 3])
    assert r.current_A == pytest.approx(expected, rel=1e-13)
    assert r.ideal_A == pytest.approx(g[2, 3] * v)


@pytest.mark.parametrize("scheme", ["floating", "v/2", "v/3"])
def test_1t1r_has_no_sneak_current(scheme):
    g = _g(1)
    p = CrossbarParams(4, 5, "1T1R", r_access_on_ohm=2000.0)
    r = read_cell(p, g, 1, 4, 0.2, scheme=scheme)
    g_eff = g[1, 4] / (1 + g[1, 4] * 2000.0)
    assert r.current_A == pytest.approx(g_eff * 0.2, rel=1e-12)
    assert abs(r.sneak_A) <= 1e-12 * r.current_A
    if scheme == "floating":
        assert np.isnan(r.w_V[0]).all()  # an isolated, floating unselected word line


def test_sneak_currents_with_parasitics_rank_the_schemes():
    g = _g(2, (16, 16))
    p = CrossbarParams(16, 16, "1R", 2.5, 2.5, 1.0, 1.0)
    err = {
        s: abs(read_cell(p, g, 0, 15, 0.2, scheme=s).sneak_A) for s in ("floating", "v/2", "v/3")
    }
    assert err["v/3"] < err["v/2"] and err["v/3"] < err["floating"]


def test_nonlinear_cells_suppress_half_select_sneak():
    g = _g(3)
    lin = read_cell(IDEAL_1R, g, 0, 0, 1.0, scheme="v/2")
    nl = read_cell(IDEAL_1R, g, 0, 0, 1.0, scheme="v/2", iv=SinhIV(0.1))
    assert nl.sneak_A / nl.current_A < lin.sneak_A / lin.current_A


def test_bad_requests():
    with pytest.raises(InputError, match="scheme must be one of"):
        read_cell(IDEAL_1R, _g(), 0, 0, 0.1, scheme="v/4")
    with pytest.raises(InputError, match="outside the 4x5 array"):
        read_cell(IDEAL_1R, _g(), 4, 0, 0.1)
