"""The pendulum paper's trade-off: tracking bandwidth against friction insensitivity.

The combined design weighs the cart force (friction) ``d_i`` with ``W_f`` beside the reference
weight ``W_r(s, θ)``; the paper picked ``W_f = 1`` as "an acceptable trade-off" (θ barely drops,
0.0334 → 0.0329, while the cart excursion under a force step falls 30×). This script sweeps
``W_f`` and prints, for each, the largest θ (LMI, one compiled problem per sweep point), the
guaranteed bandwidth 50·θ and the cart excursion under a unit force step on the linear loop::

    python examples/pendulum_force_weight_tradeoff.py [--weights 0 0.3 1 3 10] [--rtol 1e-2]

``W_f = 0`` is the tracking design (no force input at all).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from frictionlab.reproductions.pendulum import PendulumDesignChoices, find_design, linear_metrics
from plants import CartPendulum


def main(argv: list[str] | None = None) -> int:
    """Print one row per force weight: θ*, 50·θ*, force-step excursion, certified ‖T‖∞, time."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--weights", type=float, nargs="+", default=[0.0, 0.3, 1.0, 3.0, 10.0],
        help="force weights W_f [N per unit d_i] to try",
    )  # fmt: skip
    parser.add_argument("--rtol", type=float, default=1e-2, help="relative precision of θ")
    args = parser.parse_args(argv)
    rig = CartPendulum()
    header = (
        f"{'W_f [N]':>8} {'theta*':>9} {'50θ [rad/s]':>12} {'x_peak/F [mm/N]':>16} "
        f"{'|T|inf':>8} {'time [s]':>9}"
    )
    print(header)
    print("-" * len(header))
    for wf in args.weights:
        if wf < 0:
            raise SystemExit(f"--weights must be ≥ 0; got {wf}")
        t0 = time.perf_counter()
        if wf == 0.0:
            res = find_design("tracking", rig=rig, rtol=args.rtol)
        else:
            choices = dataclasses.replace(PendulumDesignChoices(), combined_force_weight_n=wf)
            res = find_design("combined", rig=rig, choices=choices, rtol=args.rtol)
        if res.controller is None or not res.certified:
            print(f"{wf:>8.3g} {res.theta:>9.4g}   (no certified controller)")
            continue
        m = linear_metrics(res.controller, rig, horizon_s=15.0)
        print(
            f"{wf:>8.3g} {res.theta:>9.4g} {50 * res.theta:>12.3f} "
            f"{1e3 * m.force_excursion_m:>16.2f} {res.closed_loop_norm:>8.4f} "
            f"{time.perf_counter() - t0:>9.2f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
