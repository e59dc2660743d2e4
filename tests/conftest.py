"""Shared fixtures: where the shared reference data lives."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_REFERENCE = REPO_ROOT.parent / "shared" / "reference"


@pytest.fixture(scope="session")
def compleib() -> dict:
    """The COMPleib small problems from ``../shared/reference/compleib_small.json``."""
    path = SHARED_REFERENCE / "compleib_small.json"
    if not path.exists():
        pytest.skip(f"shared reference data not found at {path}")
    return json.loads(path.read_text())["problems"]
