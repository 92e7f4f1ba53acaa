"""Shared fixtures: the `../shared` folder beside the checkout, skipped cleanly when absent."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"


@pytest.fixture(scope="session")
def repo_dir() -> Path:
    return REPO


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """`../shared` beside the checkout (real third-party clips); skips the test when absent."""
    if not (SHARED / "mocap").is_dir():
        pytest.skip("../shared/mocap is not present (fresh clone): test needs the shared clips")
    return SHARED


try:
    from hypothesis import settings

    # Property tests draw the same examples on every run: a failure is reproducible, not luck.
    settings.register_profile("deterministic", derandomize=True)
    settings.load_profile("deterministic")
except ImportError:  # hypothesis comes with the test extra
    pass
