"""The benchmark script runs (tiny sizes) and prints its documented lines."""

from __future__ import annotations

import importlib.util
import os
import re
from pathlib import Path

import pytest

from xbar.spice import available

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "nodal_vs_ngspice.py"


def _load():
    spec = importlib.util.spec_from_file_location("nodal_vs_ngspice", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.ngspice
def test_benchmark_prints_the_documented_lines(capsys):
    if not available():
        if os.environ.get("XBAR_REQUIRE_NGSPICE") == "1":
            pytest.fail("XBAR_REQUIRE_NGSPICE=1 but ngspice is not available")
        pytest.skip("ngspice is not available")
    rc = _load().main(
        ["--sizes", "6,10", "--big", "24", "--transfer", "12", "--spsolve", "16", "--repeat", "1"]
    )
    out = capsys.readouterr().out
    assert rc == 0, out
    lines = re.findall(
        r"^size=(\d+) ngspice_s=\S+ nodal_s=\S+ speedup=\S+ max_rel_diff=(\S+)$", out, re.M
    )
    assert [n for n, _ in lines] == ["6", "10"]
    assert all(float(d) <= 1e-9 for _, d in lines)
    assert re.search(r"^nodal size=24 unknowns=1152 nodal_s=", out, re.M)
    assert re.search(r"^transfer size=12 transfer_s=\S+ max_rel_diff=", out, re.M)
    assert re.search(r"^spsolve size=16 spsolve_s=\S+ nodal_s=\S+ speedup=", out, re.M)
