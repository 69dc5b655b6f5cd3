"""A cheap version of benchmarks/asp_vs_stdp.py (the ASP-vs-STDP check on 5 seeds).

It runs the same script on one seed, a few images per task, and checks the
table and verdict it prints; the full check (5 seeds, digits and MNIST) is
``python benchmarks/asp_vs_stdp.py``.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _script():
    spec = importlib.util.spec_from_file_location("asp_vs_stdp",
                                                  REPO / "benchmarks" / "asp_vs_stdp.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_asp_vs_stdp_script_small(tmp_path, capsys):
    import tomllib

    from xbar.tomlwrite import dumps

    doc = tomllib.loads((REPO / "examples" / "sequential_digits.toml").read_text())
    for t in doc["tasks"]:
        t["count"] = 30
    cfg = tmp_path / "small.toml"
    cfg.write_text(dumps(doc))
    rc = _script().main(["--config", str(cfg), "--data", "digits", "--seeds", "0"])
    out = capsys.readouterr().out
    assert "seed   stdp    asp   asp-stdp" in out
    line = [ln for ln in out.splitlines() if "ASP beats STDP on" in ln][0]
    assert line.startswith("PASS" if rc == 0 else "FAIL")
