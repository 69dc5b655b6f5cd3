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
        [
            "--sizes",
            "6,10",
            "--big",
            "24",
            "--transfer",
            "12,12x5",
            "--spsolve",
            "16",
            "--repeat",
            "1",
        ]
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
    rect = re.search(r"^transfer size=12x5 transfer_s=\S+ max_rel_diff=(\S+)", out, re.M)
    assert rect and float(rect.group(1)) < 1e-10  # a tall array's matrix reads like a solve
    assert re.search(r"^spsolve size=16 spsolve_s=\S+ nodal_s=\S+ speedup=", out, re.M)


@pytest.mark.ngspice
def test_baselines_are_timed_fairly(capsys, monkeypatch):
    """spsolve is timed like the nodal solve (warm-up + best of --repeat), and the ngspice
    library is loaded by a warm-up netlist before the first timed ngspice run."""
    if not available():
        if os.environ.get("XBAR_REQUIRE_NGSPICE") == "1":
            pytest.fail("XBAR_REQUIRE_NGSPICE=1 but ngspice is not available")
        pytest.skip("ngspice is not available")
    import scipy.sparse.linalg as spl

    import xbar.spice as spice

    calls = {"spsolve": 0, "ngspice": []}
    spsolve, run = spl.spsolve, spice.run_netlist

    def count_spsolve(*a, **kw):
        calls["spsolve"] += 1
        return spsolve(*a, **kw)

    def count_run(text, **kw):
        calls["ngspice"].append(text.splitlines()[0])
        return run(text, **kw)

    monkeypatch.setattr(spl, "spsolve", count_spsolve)
    monkeypatch.setattr(spice, "run_netlist", count_run)
    args = ["--sizes", "5", "--big", "", "--transfer", "", "--spsolve", "8", "--repeat", "2"]
    assert _load().main(args) == 0
    assert calls["spsolve"] == 3  # one warm-up, then best of 2
    assert calls["ngspice"] == ["xbar crossbar 2x2 1R read", "xbar crossbar 5x5 1R read"]
    capsys.readouterr()
