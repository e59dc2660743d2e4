"""Riccati vs LMI on the pendulum paper's three designs: largest θ, time, certificate.

For each design (tracking, disturbance, combined) the largest weight parameter θ with
‖T_zw‖∞ ≤ 1 is searched twice: with the projected H∞ LMIs (one compiled cvxpy problem, re-solved
per bisection step) and with a Glover–Doyle Riccati design per step. Both controllers are
certified by recomputing the closed loop. Run::

    python examples/pendulum_riccati_vs_lmi.py [--rtol 1e-3]
"""

from __future__ import annotations

import argparse
import math
import time

from frictionlab.reproductions.pendulum import DESIGNS, find_design
from lmi_design.errors import LmiDesignError


def _fmt(value: float | None, spec: str = ".5g") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    return format(value, spec)


def main(argv: list[str] | None = None) -> int:
    """Print one row per (design, method): θ*, certified ‖T‖∞, order, steps and wall time."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rtol", type=float, default=1e-3, help="relative precision of θ")
    args = parser.parse_args(argv)
    header = f"{'design':<12} {'method':<8} {'theta*':>10} {'|T|inf':>8} {'cert':>5} "
    header += f"{'order':>5} {'steps':>5} {'time [s]':>9}  note"
    print(header)
    print("-" * len(header))
    for design in DESIGNS:
        for method in ("lmi", "riccati"):
            t0 = time.perf_counter()
            try:
                res = find_design(design, method=method, rtol=args.rtol)
            except LmiDesignError as exc:
                print(
                    f"{design:<12} {method:<8} {'—':>10} {'—':>8} {'—':>5} {'—':>5} "
                    f"{'—':>5} {time.perf_counter() - t0:>9.2f}  {type(exc).__name__}"
                )
                continue
            order = res.controller.nstates if res.controller is not None else None
            print(
                f"{design:<12} {method:<8} {_fmt(res.theta):>10} "
                f"{_fmt(res.closed_loop_norm, '.4f'):>8} {'yes' if res.certified else 'no':>5} "
                f"{order if order is not None else '—':>5} {res.iterations:>5} "
                f"{time.perf_counter() - t0:>9.2f}  {res.path.value}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
