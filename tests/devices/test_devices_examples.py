"""Every device example runs (small size) and says what it should."""

from __future__ import annotations

import importlib.util

import pandas as pd


def test_habituation_variability_example(repo_root, tmp_path, capsys):
    path = repo_root / "examples" / "devices" / "habituation_variability.py"
    spec = importlib.util.spec_from_file_location("habituation_variability", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--cells", "40", "--seed", "2", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "ratio_15_to_1" in out and "recovery_12h" in out
    study = pd.read_csv(tmp_path / "study.csv")
    assert len(study) == 40
    assert study.ratio_15_to_1.std() > 0, "spread cells habituate differently"
    assert (study.ratio_15_to_1 < 1).all() and (study.recovery_12h < 1).all()
    assert (study.recovery_12h > study.ratio_15_to_1).all(), "a 12 h rest restores the response"
