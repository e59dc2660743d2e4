"""Benchmark: the pendulum paper's largest-weight search, one compiled parametric LMI vs rebuilds.

For each of the paper's three designs (tracking, disturbance, combined) the bisection over the
weight parameter θ runs three ways in the same process, without the final controller design:

1. ``parametric`` — one cvxpy problem compiled once, each step only sets ``θ`` and re-solves
   (:func:`lmi_design.search.largest_weight_parameter` with ``parametric=True``);
2. ``rebuild`` — the peer: the LMI problem rebuilt and recompiled at every step, the way a
   design script is written first;
3. ``riccati`` — a Glover–Doyle design per step (our γ-iteration), where its assumptions hold.

A fourth row, ``design``, is the parametric search as the reproduction runs it: with the final
certified controller, its total time, its certificate and the WARNING records the library
logged on the way (failed or inaccurate conic solves the search did not absorb).

Reported per design and path: θ*, steps, median step time, total time, and the ratios
rebuild/parametric and the θ* relative difference between paths.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from typing import Any

import numpy as np

#: Bisection brackets of θ per design (as the reproduction uses).
BRACKETS = {"tracking": (5e-3, 0.5), "disturbance": (0.1, 1e3), "combined": (5e-3, 0.5)}


class _WarningCount(logging.Handler):
    """Counts the WARNING (and worse) records of the ``lmi_design`` loggers."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.count = 0

    def emit(self, record: logging.LogRecord) -> None:
        self.count += 1


def _run(
    design: str, method: str, parametric: bool | None, *, with_design: bool = False
) -> dict[str, Any]:
    from frictionlab.reproductions.pendulum import PendulumDesignChoices, design_plant
    from lmi_design.search import largest_weight_parameter
    from plants import CartPendulum

    rig, choices = CartPendulum(), PendulumDesignChoices()
    lo, hi = BRACKETS[design]
    counter = _WarningCount()
    library = logging.getLogger("lmi_design")
    library.addHandler(counter)
    start = time.perf_counter()
    try:
        result = largest_weight_parameter(
            lambda th: design_plant(
                design, th, rig=rig, choices=choices, for_riccati=method == "riccati"
            ),
            lo,
            hi,
            rtol=1e-3,
            method=method,  # type: ignore[arg-type]
            parametric=parametric,
            design=with_design,
        )
    except Exception as exc:  # a path that cannot solve this design is a table entry
        return {"error": f"{type(exc).__name__}: {exc}"}
    finally:
        library.removeHandler(counter)
    total = time.perf_counter() - start
    steps = [s.solve_time_s for s in result.steps]
    row: dict[str, Any] = {
        "theta": float(result.theta),
        "steps": len(steps),
        "median_step_s": float(np.median(steps)) if steps else float("nan"),
        "setup_s": float(result.setup_time_s),
        "total_s": total,
        "warnings": counter.count,
    }
    if with_design:
        row["certified"] = bool(result.certified)
        row["theta_design"] = result.theta_design
        row["closed_loop_norm"] = result.closed_loop_norm
    return row


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print a table, or JSON with ``--json``."""
    parser = argparse.ArgumentParser(
        prog="bench weight_search", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--designs", nargs="+", default=["tracking", "disturbance", "combined"])
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    out: dict[str, Any] = {}
    for design in args.designs:
        row = {
            "parametric": _run(design, "lmi", True),
            "rebuild": _run(design, "lmi", False),
            "riccati": _run(design, "riccati", None),
            "design": _run(design, "lmi", None, with_design=True),
        }
        p, r = row["parametric"], row["rebuild"]
        if "error" not in p and "error" not in r:
            row["rebuild_over_parametric_total"] = r["total_s"] / p["total_s"]
            row["rebuild_over_parametric_median_step"] = r["median_step_s"] / p["median_step_s"]
            row["theta_rel_diff_parametric_vs_rebuild"] = abs(p["theta"] - r["theta"]) / r["theta"]
        if "error" not in p and "error" not in row["riccati"]:
            row["theta_rel_diff_lmi_vs_riccati"] = (
                abs(p["theta"] - row["riccati"]["theta"]) / row["riccati"]["theta"]
            )
        out[design] = row
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(
        f"{'design':<12} {'path':<11} {'theta*':>10} {'steps':>6} {'median step s':>14} "
        f"{'total s':>8} {'warnings':>8}"
    )
    for design, row in out.items():
        for path in ("parametric", "rebuild", "riccati", "design"):
            e = row[path]
            if "error" in e:
                print(f"{design:<12} {path:<11} {'—':>10}  {e['error'][:60]}")
                continue
            certified = "" if "certified" not in e else f"  certified {e['certified']}"
            print(
                f"{design:<12} {path:<11} {e['theta']:>10.5g} {e['steps']:>6} "
                f"{e['median_step_s']:>14.4f} {e['total_s']:>8.2f} {e['warnings']:>8}{certified}"
            )
        if "rebuild_over_parametric_total" in row:
            print(
                f"{'':<12} rebuild/parametric: total {row['rebuild_over_parametric_total']:.2f}x, "
                f"median step {row['rebuild_over_parametric_median_step']:.2f}x, "
                f"theta* differs by {row['theta_rel_diff_parametric_vs_rebuild']:.1e}"
            )
    return 0
