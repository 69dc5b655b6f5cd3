"""Shared test fixtures.

``../shared`` (beside the repository root) holds real data for tests; tests
that need it use the ``shared_dir`` fixture and skip with a clear reason when
it is absent.
"""

from __future__ import annotations

from pathlib import Path

import pytest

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
