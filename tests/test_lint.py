"""The tree stays ruff-clean (lint and format) and the core packages mypy-clean."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.conftest import REPO_ROOT

CORE = ["lmi_design", "mpc", "plants", "controllers", "hw_io", "viz"]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", *args], cwd=REPO_ROOT, capture_output=True, text=True, timeout=600
    )


def test_ruff_lint_and_format() -> None:
    pytest.importorskip("ruff", reason="ruff (test extra) not installed")
    lint = _run("ruff", "check", ".")
    assert lint.returncode == 0, lint.stdout[-3000:]
    fmt = _run("ruff", "format", "--check", ".")
    assert fmt.returncode == 0, fmt.stdout[-3000:]


def test_mypy_on_the_core_packages() -> None:
    pytest.importorskip("mypy", reason="mypy (test extra) not installed")
    result = _run("mypy", *CORE)
    assert result.returncode == 0, result.stdout[-3000:]
