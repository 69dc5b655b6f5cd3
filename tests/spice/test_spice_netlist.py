"""Netlist export: golden file, sanitised names, round-trip numbers, refused values."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from xbar import __version__
from xbar.array import CrossbarParams, SinhIV
from xbar.errors import DataError
from xbar.spice import Netlist, crossbar_netlist, format_value, sanitize_name

GOLDEN = Path(__file__).parent / "golden"


def _golden_case() -> str:
    p = CrossbarParams(2, 3, "1T1R", 2.5, 1.25, 1.0, 0.5, 1000.0)
    g = np.array([[1e-5, 2.5e-5, 0.0], [3.3e-5, 1e-4, 7e-6]])
    v = np.array([0.2, 0.1])
    return crossbar_netlist(p, g, v).render()


def test_netlist_matches_golden_file():
    text = _golden_case().replace(f"written by xbar {__version__}", "written by xbar VERSION")
    golden = (GOLDEN / "crossbar_2x3_1t1r.cir").read_text(encoding="utf-8")
    assert text == golden


def test_netlist_structure():
    text = _golden_case()
    assert "\r" not in text and text.endswith(".end\n")
    lines = text.split("\n")
    for j in range(3):
        assert any(ln.startswith(f"vsense_{j} sa_{j} tin_{j} dc 0") for ln in lines)
    # the zero-conductance cell (0, 2) is left open
    assert not any(ln.startswith("xc_0_2 ") for ln in lines)
    # every element name is unique
    body = lines[next(k for k, ln in enumerate(lines) if ln.startswith(".options")) + 1 :]
    names = [ln.split()[0] for ln in body if ln and ln[0] in "rvxbh"]
    assert len(names) == 2 * 2 + 2 * 2 + 3 + 5 * 2 + 3 * 3  # drivers, wires, cells, sense
    assert len(names) == len(set(names))
    # the libraries are inside, so the file runs on its own
    assert ".subckt xbar_cell " in text and ".subckt xbar_tia " in text


def test_zero_resistances_merge_nodes():
    p = CrossbarParams(2, 2, "1R", 0.0, 0.0, 0.0, 0.0)
    text = crossbar_netlist(p, np.full((2, 2), 1e-5), np.array([0.1, 0.2])).render()
    assert "xc_0_1 drv_0 sa_1 xbar_cell" in text
    assert "rw_" not in text and "rdrv_" not in text and "rsense_" not in text


def test_nonlinear_cells_use_the_sinh_subcircuit():
    p = CrossbarParams(1, 2, "1R", 1.0, 1.0, 1.0, 1.0)
    text = crossbar_netlist(p, np.array([[1e-5, 2e-5]]), np.array([0.3]), iv=SinhIV(0.25)).render()
    assert "xc_0_1 wl_0_1 bl_0_1 xbar_cell_sinh g=2e-05 vnl=0.25" in text


def test_non_finite_values_are_refused():
    p = CrossbarParams(1, 1, "1R", 1.0, 1.0, 1.0, 1.0)
    with pytest.raises(DataError, match="must be finite"):
        crossbar_netlist(p, np.array([[np.inf]]), np.array([0.1]))
    with pytest.raises(DataError, match="must be finite"):
        crossbar_netlist(p, np.array([[1e-5]]), np.array([np.nan]))
    with pytest.raises(DataError, match="finite"):
        format_value(float("nan"))


def test_names_are_sanitised_and_unique():
    assert sanitize_name("Col 3/A+") == "col_3_a_"
    n = Netlist("t")
    n.add("R1", ("A b", "0"), 1.0)
    assert n.elements[0].render() == "r1 a_b 0 1"
    with pytest.raises(ValueError, match="duplicate element name 'r1'"):
        n.add("r1", ("x", "0"), 2.0)


def test_names_that_sanitise_alike_are_refused():
    n = Netlist("t")
    n.add("r1", ("n-1", "0"), 1.0)
    n.add("r2", ("n-1", "m"), 1.0)  # the same node again is fine
    with pytest.raises(DataError, match="'n-1' and 'n_1' both sanitise to 'n_1'"):
        n.add("r3", ("n_1", "0"), 2.0)
    with pytest.raises(DataError, match=r"duplicate element name 'r_a' \('r-a' and 'r\.a'"):
        n.add("r-a", ("m", "0"), 1.0)
        n.add("r.a", ("m", "0"), 1.0)
    assert [e.name for e in n.elements] == ["r1", "r2", "r_a"]


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_number_format_round_trips(x):
    s = format_value(x)
    assert float(s) == x
    assert format_value(float(s)) == s


def test_missing_ngspice_names_the_package(monkeypatch):
    from xbar.spice import NgspiceNotFoundError, ngspice, run_netlist

    monkeypatch.setattr(ngspice, "find_program", lambda: None)
    monkeypatch.setattr(ngspice, "_shared", lambda: None)
    with pytest.raises(NgspiceNotFoundError, match="apt-get install ngspice"):
        run_netlist("t\n.end\n")
    with pytest.raises(NgspiceNotFoundError, match="libngspice0"):
        run_netlist("t\n.end\n", backend="shared")


def test_library_is_found_without_an_unversioned_name():
    from xbar.spice import find_library

    lib = find_library()
    if lib is None:
        if os.environ.get("XBAR_REQUIRE_NGSPICE") == "1":
            pytest.fail("XBAR_REQUIRE_NGSPICE=1 but libngspice.so.0 was not found")
        pytest.skip("the ngspice shared library is not installed")
    assert lib.is_file() and "ngspice" in lib.name
