"""Regenerate ``pendulum_golden.json``: our recorded numbers of the pendulum reproduction.

Runs :func:`frictionlab.reproductions.pendulum.run` in quick mode (what the tests run) and keeps
the numbers the tests compare against: the largest θ of each design by LMI and by Riccati, the
force-excursion ratio and the limit-cycle amplitudes, with the library versions that produced
them. Run from the repository root::

    python tests/reference/regenerate_pendulum.py

and commit the JSON when a change of the numbers is intended (say why in the commit).
"""

from __future__ import annotations

import json
import platform
from importlib import metadata
from pathlib import Path

GOLDEN = Path(__file__).with_name("pendulum_golden.json")


def main() -> int:
    """Run the quick reproduction and write the golden file; returns the exit code."""
    from frictionlab.output import to_jsonable
    from frictionlab.reproductions.pendulum import run

    result = run(quick=True)
    golden = {
        "source": "tests/reference/regenerate_pendulum.py (frictionlab.reproductions.pendulum, quick)",
        "versions": {
            "python": platform.python_version(),
            **{p: metadata.version(p) for p in ("numpy", "scipy", "control", "cvxpy", "clarabel")},
        },
        "gamma_tracking": result["gamma_tracking"],
        "gamma_disturbance": result["gamma_disturbance"],
        "gamma_combined": result["gamma_combined"],
        "riccati": result["riccati"],
        "force_excursion_m": result["force_excursion_m"],
        "force_excursion_ratio": result["force_excursion_ratio"],
        "limit_cycle_mm": result["limit_cycle_mm"],
        "rise_time_s": result["rise_time_s"],
    }
    GOLDEN.write_text(json.dumps(to_jsonable(golden), indent=2) + "\n")
    print(f"wrote {GOLDEN}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
