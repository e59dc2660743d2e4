"""Design script: OSQP MPC with offset-free estimation on the cart–pendulum with dry friction.

Linearise the rig, discretise at 100 Hz, build an :class:`mpc.OnlineMPC` (soft angle and track
bounds, ±10 V), a Kalman filter with an input-disturbance state, optionally a Coulomb
feedforward, wrap them in :class:`mpc.MPCController`, and simulate the nonlinear rig with
stick–slip friction and sensor noise. Prints the cart limit cycle (peak to peak,
the measure of the pendulum reproduction), the static error and the
solver statistics. Run:  ``python examples/pendulum_mpc.py [--feedforward] [--t-final 10]``
"""

from __future__ import annotations

import argparse

import control
import numpy as np

import plants
from mpc import DisturbanceKalmanFilter, FrictionFeedforward, MPCController, OnlineMPC
from plants.friction import CoulombFriction


def build_controller(rig: plants.CartPendulum, *, feedforward: bool) -> MPCController:
    """The MPC + Kalman filter (+ feedforward) on the rig's linearisation."""
    p = rig.params
    sysd = control.c2d(rig.linearize(np.zeros(4), np.zeros(1)), 0.01)
    mpc = OnlineMPC(
        sysd,
        30,
        np.diag([50.0, 1.0, 200.0, 1.0]),
        0.05,
        u_min=-p.amplifier_limit_v,
        u_max=p.amplifier_limit_v,
        x_min=[-p.angle_limit_rad, -np.inf, -0.45, -np.inf],
        x_max=[p.angle_limit_rad, np.inf, 0.45, np.inf],
        tracked_outputs=[1],  # the cart position
        control_inputs=[0],  # the amplifier voltage (input 1 is the disturbance force)
        infeasible_target="saturate",
    )
    observer = DisturbanceKalmanFilter(
        sysd,
        process_noise=[1e-7, 1e-5, 1e-9, 1e-5],
        measurement_noise=[1e-6, 1e-8, 2.5e-5],
        disturbance_noise=1e-3,
        control_inputs=[0],
    )
    ff = (
        FrictionFeedforward(
            CoulombFriction(p.coulomb_force_n),
            compensation=0.9,
            velocity_band=0.035,
            actuator_gain=p.force_gain_n_per_v,
        )
        if feedforward
        else None
    )
    return MPCController(
        mpc,
        observer=observer,
        feedforward=ff,
        velocity_state=3 if ff is not None else None,
        reference=lambda t: [0.1 if t >= 1.0 else 0.0],
    )


def main(argv: list[str] | None = None) -> int:
    """Simulate and print the result."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--feedforward", action="store_true", help="add Coulomb feedforward")
    parser.add_argument("--t-final", type=float, default=8.0, help="duration [s]")
    args = parser.parse_args(argv)
    rig = plants.CartPendulum()
    ctrl = build_controller(rig, feedforward=args.feedforward)
    traj = plants.simulate(
        rig, ctrl, args.t_final, x0=[0.02, 0, 0, 0], sensors=plants.default_sensors(rig), seed=1
    )
    tail = traj.t >= args.t_final - 3.0
    cart = traj.x[tail, 2]
    stats = ctrl.mpc.statistics()
    print(f"cart limit cycle: {1e3 * (cart.max() - cart.min()):.2f} mm peak to peak (last 3 s)")
    print(f"static error:     {1e3 * abs(cart.mean() - 0.1):.2f} mm")
    print(f"peak angle:       {np.degrees(np.abs(traj.x[:, 0]).max()):.2f} deg")
    print(
        f"MPC step: median {stats.step_median_s * 1e6:.0f} µs, p99 {stats.step_p99_s * 1e6:.0f} "
        f"µs, {stats.iterations_median:.0f} iterations, statuses {stats.status_counts}, "
        f"fallbacks {stats.n_fallbacks}"
    )
    print(f"estimated input disturbance at the end: {ctrl.last_disturbance} V")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
