"""The pendulum paper's trade-off: tracking bandwidth against friction insensitivity.

The combined design weighs the cart force (friction) ``d_i`` with ``W_f`` beside the reference
weight ``W_r(s, θ)``; the paper picked ``W_f = 1`` as "an acceptable trade-off" (θ barely drops,
0.0334 → 0.0329, while the cart excursion under a force step falls 30×). This script sweeps
``W_f`` and prints, for each, the largest θ (LMI, one compiled problem per sweep point), the
guaranteed bandwidth 50·θ and the cart excursion under a unit force step on the linear loop::

    python examples/pendulum_force_weight_tradeoff.py [--weights 0 0.3 1 3 10] [--rtol 1e-3]

``W_f = 0`` is the tracking design (no force input at all). What the table shows on our model
(rtol 1e-3): θ* stays at the tracking design's value to within the search precision up to
``W_f`` ≈ 1 while the force-step excursion falls about 60×, and only then drops (≈ −0.3 % at
3, ≈ −4.5 % at 10). The precision matters: θ* is bracketed by bisection to ``rtol``, and with
1e-2 the θ differences (< 0.5 % up to ``W_f = 3``) are below the grid, so every row up to 3
showed the same bracket end (0.03049).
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
    parser.add_argument(
        "--rtol",
        type=float,
        default=1e-3,
        help="relative precision of θ (default 1e-3: the θ differences up to W_f = 3 are "
        "below 0.5 %%, so a coarser search cannot show them)",
    )
    args = parser.parse_args(argv)
    if not 0 < args.rtol < 1:
        raise SystemExit(f"--rtol must be in (0, 1); got {args.rtol}")
    rig = CartPendulum()
    print(f"θ* to a relative precision of {args.rtol:g} (differences below it are not resolved)")
    header = (
        f"{'W_f [N]':>8} {'theta*':>9} {'θ*/θ*[0]':>9} {'50θ [rad/s]':>12} "
        f"{'x_peak/F [mm/N]':>16} {'|T|inf':>8} {'time [s]':>9}"
    )
    print(header)
    print("-" * len(header))
    first: tuple[float, float] | None = None  # θ* and excursion of the first row
    last: tuple[float, float, float] | None = None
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
        first = first or (res.theta, m.force_excursion_m)
        last = (wf, res.theta, m.force_excursion_m)
        print(
            f"{wf:>8.3g} {res.theta:>9.5g} {res.theta / first[0]:>9.4f} {50 * res.theta:>12.3f} "
            f"{1e3 * m.force_excursion_m:>16.2f} {res.closed_loop_norm:>8.4f} "
            f"{time.perf_counter() - t0:>9.2f}"
        )
    if first is not None and last is not None and last[2] > 0:
        print(
            f"trade-off: from W_f = {args.weights[0]:g} to {last[0]:g}, θ* changes by "
            f"{100 * (last[1] / first[0] - 1):+.2f} % while x_peak/F falls "
            f"{first[1] / last[2]:.3g}×"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
