"""examples/pendulum_riccati_vs_lmi.py: the table shows where the certified controller is built.

The LMI search certifies its controller at θ*·(1 − b), b = 2e-3 doubled after each failed
rebuild (``lmi_design.largest_weight_parameter`` defaults). On the singular LMI tracking design
the rebuilds 0.2 % and 0.4 % below θ* gave unstable closed loops (2026-12), which the example
used to hide behind θ* and a wall of warnings.
"""

from __future__ import annotations

import importlib.util
import itertools
import logging
import sys

import pytest

from lmi_design.search import SINGULAR_BACKOFF_FACTOR
from tests.conftest import REPO_ROOT

#: ``largest_weight_parameter``'s first certification back-off, doubled per failed rebuild.
FIRST_BACKOFF = 2e-3


def _example():
    path = REPO_ROOT / "examples" / "pendulum_riccati_vs_lmi.py"
    spec = importlib.util.spec_from_file_location("pendulum_riccati_vs_lmi", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def test_failed_rebuilds_are_collected_from_the_search_warnings() -> None:
    ex = _example()
    failed = ex.FailedRebuilds()
    logger = logging.getLogger("test.failed_rebuilds")
    logger.addHandler(failed)
    try:
        logger.warning("design at θ = %.6g failed (%s); backing off", 0.0306328, "norm inf")
        logger.warning("something else %s", "entirely")
    finally:
        logger.removeHandler(failed)
    assert failed.records == [(0.0306328, "norm inf")]
    row = ex.Row("tracking", "lmi", 0.03, 0.03 * 0.992, 0.9999, True, 5, 15, 1.0, "parametric",
                 ((0.03 * 0.998, "x"), (0.03 * 0.996, "norm inf")))  # fmt: skip
    line = ex.format_row(row)
    assert row.below_theta_star == pytest.approx(0.008)
    assert "0.80 %" in line and "2 rebuilds nearer θ* failed" in line and "norm inf" in line


def test_tracking_lmi_row_reports_the_certified_theta_and_the_failed_rebuilds() -> None:
    ex = _example()
    row = ex.compare("tracking", "lmi", 1e-3)
    assert row.certified and row.closed_loop_norm <= 1.0
    k = len(row.failed_rebuilds)
    assert k <= 4
    # The certified θ and every failed one sit on the search's back-off ladder: the tracking
    # plant is singular, so the first back-off is SINGULAR_BACKOFF_FACTOR × 2e-3; each failure
    # doubles it (a controller that misses the certificate) or quadruples it (no controller).
    backoffs = [1 - theta / row.theta for theta, _ in row.failed_rebuilds]
    backoffs.append(1 - row.theta_design / row.theta)
    assert backoffs[0] == pytest.approx(SINGULAR_BACKOFF_FACTOR * FIRST_BACKOFF, rel=1e-6)
    for a, b in itertools.pairwise(backoffs):
        assert b / a == pytest.approx(2.0, rel=1e-6) or b / a == pytest.approx(4.0, rel=1e-6)
    assert all(reason for _, reason in row.failed_rebuilds)
    line = ex.format_row(row)
    assert f"{100 * backoffs[-1]:.2f} %" in line
    assert (f"{k} rebuild" in line) is (k > 0)
