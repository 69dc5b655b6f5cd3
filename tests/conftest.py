"""Shared test fixtures.

``../shared`` (beside the repository root) holds real data for tests; tests
that need it use the ``shared_dir`` fixture and skip with a clear reason when
it is absent.

Property tests (hypothesis) draw the same examples on every run, so the suite gives the
same result every time; ``HYPOTHESIS_PROFILE=explore python -m pytest`` searches anew.
"""

from __future__ import annotations

import os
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
