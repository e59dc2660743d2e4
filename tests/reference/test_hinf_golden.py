"""Solver regression: LMI optima of the reference problems against ``hinf_golden.json``.

A cvxpy / Clarabel / SCS upgrade that moves an answer by more than the solver's ``gamma_rel`` /
``h2_rel`` tolerance (``tests/solver_tolerances.py``) fails here. Regenerate with
``python -m tests.reference.regenerate_hinf`` after understanding why it moved.
"""

from __future__ import annotations

import json

import pytest

from lmi_design.solvers import is_available
from tests.reference.hinf_golden_problems import (
    GOLDEN_PATH,
    optimal_h2_level,
    optimal_hinf_level,
    problems,
)
from tests.solver_tolerances import tol

GOLDEN = json.loads(GOLDEN_PATH.read_text())
CASES = [
    (solver, name)
    for solver, entries in GOLDEN["hinf_gamma_lmi"].items()
    for name, entry in entries.items()
    if entry["status"] in ("optimal", "optimal_inaccurate")
]

KNOWN_INACCURATE = {
    ("CLARABEL", "SP_2_11"): (
        "optimal with cvxpy 1.9.3, optimal_inaccurate with 1.9.4 (value moved 2.5e-5 relative, "
        "deterministic across Clarabel thread counts); the synthesis refines such solves"
    ),
}
"""Golden entries whose solve does not converge, with why: compared (status and value) but
never silently promoted to a reference optimum."""


@pytest.mark.parametrize(("solver", "name"), CASES)
def test_hinf_level_matches_golden(solver: str, name: str) -> None:
    if not is_available(solver):
        pytest.skip(f"{solver} not installed")
    builders = problems()
    if name not in builders:
        pytest.skip(f"{name}: shared reference data not found")
    value, status = optimal_hinf_level(*builders[name](), solver)
    assert status == GOLDEN["hinf_gamma_lmi"][solver][name]["status"]
    golden = GOLDEN["hinf_gamma_lmi"][solver][name]["value"]
    assert value == pytest.approx(golden, rel=tol(solver, "gamma_rel"))


def test_golden_statuses_are_recorded_honestly() -> None:
    """Inaccurate golden entries are kept (and reported) but never used as references."""
    statuses = {e["status"] for s in GOLDEN["hinf_gamma_lmi"].values() for e in s.values()}
    assert statuses <= {"optimal", "optimal_inaccurate", "solver_error", "infeasible"}
    for name, entry in GOLDEN["hinf_gamma_lmi"]["CLARABEL"].items():
        assert entry["status"] == "optimal" or ("CLARABEL", name) in KNOWN_INACCURATE


@pytest.mark.parametrize("solver", ["CLARABEL"])
def test_h2_level_matches_golden(solver: str) -> None:
    value, status = optimal_h2_level(solver)
    entry = GOLDEN["h2_lmi"][solver]["SGC7_h2"]
    assert status == entry["status"]
    assert value == pytest.approx(entry["value"], rel=tol(solver, "h2_rel"))
    # And the published value (Scherer, Gahinet & Chilali 1997, Example 7).
    assert value == pytest.approx(7.74835, rel=tol(solver, "h2_rel"))
