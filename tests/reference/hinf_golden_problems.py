"""The reference problems of the H∞/H2 golden data, and how each golden value is computed.

Shared by ``regenerate_hinf.py`` (writes ``hinf_golden.json``) and ``test_hinf_golden.py``
(recomputes and compares), so both compute exactly the same quantity.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import control

from lmi_design.h2 import h2_lmi_optimum
from lmi_design.hinf_lmi import build_hinf_feasibility
from lmi_design.partition import partition
from lmi_design.scaling import balancing_scaling, scale_states
from lmi_design.solvers import solve
from tests.conftest import SHARED_REFERENCE
from tests.lmi_design.problems import compleib_plant, sgc_example7, sp_example_2_11

GOLDEN_PATH = Path(__file__).with_name("hinf_golden.json")
COMPLEIB_NAMES = ("AC2", "AC4", "HE2", "REA1", "NN2")
SCS_PROBLEMS = ("SGC7_hinf", "COMPleib_AC2", "COMPleib_REA1")
"""SCS (first order) is slow and often inaccurate on the others; see the golden statuses."""


def problems() -> dict[str, Callable[[], tuple[control.StateSpace, int, int]]]:
    """Name → builder of ``(P, nmeas, ncon)``; COMPleib ones need ``../shared/reference``."""
    out: dict[str, Callable[[], tuple[control.StateSpace, int, int]]] = {
        "SGC7_hinf": lambda: (sgc_example7("hinf"), 1, 1),
        "SP_2_11": lambda: (sp_example_2_11(), 1, 1),
    }
    path = SHARED_REFERENCE / "compleib_small.json"
    if path.exists():
        data = json.loads(path.read_text())["problems"]
        for name in COMPLEIB_NAMES:
            out[f"COMPleib_{name}"] = lambda d=data[name]: compleib_plant(d)
    return out


def optimal_hinf_level(
    P: control.StateSpace, nmeas: int, ncon: int, solver: str
) -> tuple[float, str]:
    """The projected-LMI optimum (one solve, balanced plant, no bound) and its mapped status."""
    b = scale_states(partition(P, nmeas, ncon), balancing_scaling(partition(P, nmeas, ncon)))
    lmi = build_hinf_feasibility(
        b.A, b.B1, b.B2, b.C1, b.C2, b.D11, b.D12, b.D21, gamma=None, discrete=b.is_discrete
    )
    report = solve(lmi.problem, solver)
    if not report.status.has_solution:
        return float("nan"), report.status.value
    return lmi.gamma_value, report.status.value


def optimal_h2_level(solver: str) -> tuple[float, str]:
    """The H2 LMI optimum of SGC Example 7 (H2 channel) for ``solver`` and its status."""
    value, status = h2_lmi_optimum(sgc_example7("h2"), 1, 1, solver=solver)
    return value, status.value
