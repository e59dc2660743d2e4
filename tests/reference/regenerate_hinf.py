"""Regenerate ``hinf_golden.json``: LMI optima of the reference problems, per installed solver.

Run from the repository root::

    python -m tests.reference.regenerate_hinf

Commit the new file only after checking why an answer moved (solver upgrade, formulation
change); ``test_hinf_golden.py`` compares against it with the tolerances of
``tests/solver_tolerances.py``.
"""

from __future__ import annotations

import json
import sys
from importlib.metadata import version

from lmi_design.solvers import available_solvers
from tests.reference.hinf_golden_problems import (
    GOLDEN_PATH,
    SCS_PROBLEMS,
    optimal_h2_level,
    optimal_hinf_level,
    problems,
)

SOLVERS = ("CLARABEL", "SCS")


def main() -> int:
    """Compute every golden value and write the JSON file."""
    out: dict[str, object] = {
        "generated_with": {
            pkg: version(pkg) for pkg in ("cvxpy", "clarabel", "scs", "control", "numpy")
        },
        "hinf_gamma_lmi": {},
        "h2_lmi": {},
    }
    for solver in SOLVERS:
        if solver not in available_solvers():
            continue
        gammas = {}
        for name, build in problems().items():
            if solver == "SCS" and name not in SCS_PROBLEMS:
                continue
            value, status = optimal_hinf_level(*build(), solver)
            gammas[name] = {"value": value, "status": status}
            print(f"{solver:9s} {name:15s} gamma_lmi = {value:.10g} ({status})")
        out["hinf_gamma_lmi"][solver] = gammas  # type: ignore[index]
        value, status = optimal_h2_level(solver)
        out["h2_lmi"][solver] = {"SGC7_h2": {"value": value, "status": status}}  # type: ignore[index]
    GOLDEN_PATH.write_text(json.dumps(out, indent=2, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN_PATH}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
