"""TORA output regulation: feedback only, then the regulator switched on (the paper's Figs. 10-11).

Runs the regulator on the ideal model with exact parameter estimates (exact regulation up to the
sample-and-hold) and on the H-bridge model with friction, cogging and backlash (the cart settles
near, not at, zero), for one disturbance amplitude. Run::

    python examples/tora_output_regulation.py [--amplitude 15] [--t-final 20] [--switch-on 6]
"""

from __future__ import annotations

import argparse

import numpy as np

import plants
from controllers import ArmFrictionCompensation, ToraOutputRegulator
from frictionlab.reproductions.tora import tora_rig


def main(argv: list[str] | None = None) -> int:
    """Print |e| before and after switch-on for the ideal and the H-bridge TORA."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--amplitude", type=float, default=15.0, help="disturbance A [N]")
    parser.add_argument("--t-final", type=float, default=20.0, help="run length [s]")
    parser.add_argument("--switch-on", type=float, default=6.0, help="regulator on at [s]")
    args = parser.parse_args(argv)
    hbridge = tora_rig()
    ideal = plants.Tora(hbridge.params, variant="ideal")
    p = hbridge.params
    header = (
        f"{'plant':<10} {'peak |e| before [mm]':>21} {'rms e last 2 s [mm]':>20} {'mean [mm]':>10}"
    )
    print(f"TORA, F_d = {args.amplitude:g}·sin(2π t) N, regulator on at {args.switch_on:g} s")
    print(header)
    print("-" * len(header))
    for name, rig in (("ideal", ideal), ("hbridge", hbridge)):
        reg = ToraOutputRegulator(
            w0=[0.0, args.amplitude],
            sample_time=1e-3,
            switch_on_time_s=args.switch_on,
            ml_kg_m=p.ml_kgm,
            J_kg_m2=p.J_kgm2,
        )
        controller = (
            ArmFrictionCompensation(
                reg, p.gear_coulomb_nm, p.gear_viscous_nms_per_rad + p.arm_viscous_nms_per_rad
            )
            if name == "hbridge"
            else reg
        )
        traj = plants.simulate(
            rig,
            controller,
            args.t_final,
            dt=1e-3,
            disturbance=plants.Tora.exosystem_disturbance(args.amplitude),
        )
        e, t = traj.x[:, 0] * 1e3, traj.t
        before = e[(t >= args.switch_on - 2.0) & (t < args.switch_on)]
        last = e[t >= args.t_final - 2.0]
        print(
            f"{name:<10} {np.max(np.abs(before)):21.2f} {np.sqrt(np.mean(last**2)):20.3f} "
            f"{np.mean(last):10.3f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
