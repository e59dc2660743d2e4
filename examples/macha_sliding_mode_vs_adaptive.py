"""Sliding mode (fixed and variable ρ) vs adaptive friction compensation on MACHA.

The paper's 0.8 m filtered step from mid-beam, run on the MACHA model with a cart break-away
force of your choice: the sliding-mode static error follows the stiction dead band
(printed beside it), the adaptive law keeps creeping toward the target. Run::

    python examples/macha_sliding_mode_vs_adaptive.py [--breakaway 0.3] [--t-final 60]
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

import plants
from controllers import FilteredStep, MachaAdaptive, MachaSlidingMode, VariableRho


def main(argv: list[str] | None = None) -> int:
    """Print one row per controller: static error, dead band, beam and force peaks."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--breakaway", type=float, default=0.3, help="cart break-away force [N]")
    parser.add_argument("--t-final", type=float, default=60.0, help="run length [s]")
    args = parser.parse_args(argv)
    params = dataclasses.replace(
        plants.MachaParams(), cart_fs_n=args.breakaway, cart_fc_n=2.0 / 3.0 * args.breakaway
    )
    rig = plants.Macha(params)
    ref = FilteredStep(1.1, 1.9, 1.5)
    laws = {
        "sliding mode, rho = 0.52": MachaSlidingMode(ref, params=params),
        "sliding mode, variable rho": MachaSlidingMode(
            ref, params=params, variable_rho=VariableRho()
        ),
        "adaptive (paper gains)": MachaAdaptive(ref, params=params),
    }
    header = f"{'controller':<28} {'error [mm]':>10} {'band [mm]':>9} {'theta pk':>8} {'F2 pk':>7}"
    print(f"MACHA, 0.8 m step, cart break-away {args.breakaway:g} N, {args.t_final:g} s")
    print(header)
    print("-" * len(header))
    for name, law in laws.items():
        traj = plants.simulate(rig, law, args.t_final, x0=[1.1, 0.0, 0.0, 0.0], dt=2e-3)
        error_mm = abs(ref.target - traj.x[-1, 0]) * 1e3
        band = (
            law.dead_band_m(args.breakaway, beam_breakaway_nm=params.beam_fs_nm, x_m=ref.target)
            * 1e3
            if isinstance(law, MachaSlidingMode)
            else None
        )
        band_txt = f"{band:9.1f}" if band is not None else f"{'—':>9}"
        print(
            f"{name:<28} {error_mm:10.2f} {band_txt} {np.max(np.abs(traj.x[:, 1])):8.3f} "
            f"{np.max(np.abs(traj.u[:, 0])):7.1f}"
        )
    adaptive = laws["adaptive (paper gains)"]
    assert isinstance(adaptive, MachaAdaptive)
    print(
        f"adaptive: final cart stiction estimate {adaptive.fs_estimate_final:.4f} N "
        f"(true {args.breakaway:g} N)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
