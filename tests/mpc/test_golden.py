"""Golden closed-loop trajectories: solver regression tests (regenerate with make_golden.py)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.mpc.golden.make_golden import HERE, SCENARIOS, Scenario, run_scenario
from tests.solver_tolerances import tol


@pytest.mark.parametrize("scenario", SCENARIOS, ids=lambda s: s.name)
def test_closed_loop_matches_golden(scenario: Scenario) -> None:
    path = HERE / f"{scenario.name}.npz"
    if not path.exists():
        pytest.skip(f"golden file {path.name} missing; run python -m tests.mpc.golden.make_golden")
    golden = np.load(path)
    x, u = run_scenario(scenario)
    atol = tol(scenario.solver, scenario.tolerance_key)
    np.testing.assert_allclose(u, golden["u"], atol=atol, rtol=0)
    np.testing.assert_allclose(
        x, golden["x"], atol=10 * atol * max(1.0, np.abs(golden["x"]).max()), rtol=0
    )
