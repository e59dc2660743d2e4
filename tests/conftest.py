"""Shared fixtures: where the shared reference data lives."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_REFERENCE = REPO_ROOT.parent / "shared" / "reference"
#: Set (to anything non-empty) to turn a skip for missing shared reference data into a failure:
#: CI sets it, so the COMPleib solver-regression tests can never be skipped there unnoticed. The
#: data may not be copied into the repository (its README says so); a clone without ``shared/``
#: beside it runs the in-repo reference problems and reports the COMPleib ones as skipped.
REQUIRE_SHARED_ENV = "FRICTIONLAB_REQUIRE_SHARED"
SHARED_SKIP_MARK = "shared reference data not found"


@pytest.fixture(scope="session")
def compleib() -> dict:
    """The COMPleib small problems from ``../shared/reference/compleib_small.json``."""
    path = SHARED_REFERENCE / "compleib_small.json"
    if not path.exists():
        pytest.skip(f"shared reference data not found at {path}")
    return json.loads(path.read_text())["problems"]


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo) -> Iterator[None]:
    """Fail, not skip, a test whose shared reference data is missing when CI requires it."""
    outcome = yield
    report = outcome.get_result()
    if not (report.skipped and os.environ.get(REQUIRE_SHARED_ENV)):
        return
    reason = str(report.longrepr[2]) if isinstance(report.longrepr, tuple) else str(report.longrepr)
    if SHARED_SKIP_MARK in reason:
        report.outcome = "failed"
        report.longrepr = (
            f"{REQUIRE_SHARED_ENV} is set but the test was skipped: {reason} "
            f"(expected {SHARED_REFERENCE / 'compleib_small.json'})"
        )
