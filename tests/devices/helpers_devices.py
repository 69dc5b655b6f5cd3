"""Small helpers shared by the device tests."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from xbar.cli import main
from xbar.resources import device_models_dir


def run_cli(*args: str) -> int:
    """Run ``xbar ARGS`` in-process and return the exit status."""
    return main([str(a) for a in args])


def write_card(tmp_path: Path, name: str, text: str) -> Path:
    """Write a card file and return its path."""
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def shipped_text(name: str) -> str:
    """The text of a shipped card."""
    return (device_models_dir() / f"{name}.toml").read_text(encoding="utf-8")


def h2_deltas(cycles_csv: Path) -> list[float]:
    """The per-phase response deltas from a cycles.csv (single cell)."""
    return pd.read_csv(cycles_csv)["delta"].tolist()
