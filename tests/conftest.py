"""Shared test fixtures.

``../shared`` (beside the repository root) holds real data for tests; tests
that need it use the ``shared_dir`` fixture and skip with a clear reason when
it is absent.

``small_run`` is one finished two-task run, made once per session; tests that read its
files use it as it is, and ``done_run`` gives a test its own copy to resume, damage or
overwrite.

Property tests (hypothesis) draw the same examples on every run, so the suite gives the
same result every time; ``HYPOTHESIS_PROFILE=explore python -m pytest`` searches anew.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from hypothesis import settings

settings.register_profile("repeatable", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_DIR = REPO_ROOT.parent / "shared"


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The repository root."""
    return REPO_ROOT


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """``../shared`` beside the repository; skips the test when it is absent."""
    if not SHARED_DIR.is_dir():
        pytest.skip(
            f"shared data folder not found at {SHARED_DIR} (expected ../shared beside the repo)"
        )
    return SHARED_DIR


SMALL_RUN = (Path(__file__).parent / "small_run.toml").read_text()


@pytest.fixture(scope="session")
def small_run_toml() -> str:
    """The text of a small two-task config (digits, 3 neurons, STDP, seed 0)."""
    return SMALL_RUN


@pytest.fixture(scope="session")
def small_run(tmp_path_factory) -> tuple[Path, Path]:
    """``(config, out)``: ``small_run_toml`` run once by ``xbar run``; read it, never change it."""
    from xbar.cli import main

    root = tmp_path_factory.mktemp("small_run")
    cfg = root / "c.toml"
    cfg.write_text(SMALL_RUN)
    out = root / "out"
    assert main(["run", str(cfg), "--out", str(out), "--no-progress"]) == 0
    return cfg, out


@pytest.fixture
def done_run(small_run, tmp_path) -> tuple[Path, Path]:
    """``(config, out)``: this test's own copy of ``small_run``, in its ``tmp_path``."""
    cfg, out = small_run
    shutil.copy2(cfg, tmp_path / cfg.name)
    shutil.copytree(out, tmp_path / out.name)
    return tmp_path / cfg.name, tmp_path / out.name
