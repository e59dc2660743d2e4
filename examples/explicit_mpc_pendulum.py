"""Design script: explicit MPC of the pendulum, saved as a region table and checked online.

Build the piecewise-affine law offline (mp-QP region exploration), save it to ``.npz``, load it
back, and compare it with the online OSQP MPC (tight tolerances) on random states; then run it
on the nonlinear rig. Run:  ``python examples/explicit_mpc_pendulum.py [--horizon 8] [--out t.npz]``
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import control
import numpy as np

import plants
from mpc import (
    DisturbanceKalmanFilter,
    ExplicitMPC,
    MPCController,
    OnlineMPC,
    OSQPSettings,
)

BOX_LO = np.array([-0.25, -1.5, -0.45, -1.0])
BOX_HI = np.array([0.25, 1.5, 0.45, 1.0])


def main(argv: list[str] | None = None) -> int:
    """Build, save, load, validate and simulate; prints a summary."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--horizon", type=int, default=8)
    parser.add_argument("--out", type=Path, default=None, help="where to save the table")
    args = parser.parse_args(argv)
    rig = plants.CartPendulum()
    sysd = control.c2d(rig.linearize(np.zeros(4), np.zeros(1)), 0.01)
    weights = dict(Q=np.diag([10.0, 0.1, 20.0, 0.1]), R=np.array([[0.05]]))
    bounds = dict(u_min=-10.0, u_max=10.0, tracked_outputs=[1], control_inputs=[0])
    law = ExplicitMPC.build(
        sysd,
        args.horizon,
        x_explore_min=BOX_LO,
        x_explore_max=BOX_HI,
        reference_min=[-0.3],
        reference_max=[0.3],
        **weights,
        **bounds,
    )
    print(f"{law.n_regions} regions ({law.exploration_status.value}) in {law.offline_s:.1f} s")
    out = args.out or Path(tempfile.mkdtemp()) / "pendulum_empc.npz"
    law = ExplicitMPC.load(law.save(out))
    print(f"saved and reloaded {out}")
    online = OnlineMPC(sysd, args.horizon, settings=OSQPSettings.tight(), **weights, **bounds)
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(100):
        x, r = rng.uniform(BOX_LO, BOX_HI), rng.uniform(-0.3, 0.3, size=1)
        worst = max(worst, float(np.abs(law.step(x, r) - online.step(x, r)).max()))
    print(f"max |u_explicit − u_online| on 100 random states: {worst:.2e} V")
    observer = DisturbanceKalmanFilter(
        sysd,
        [1e-7, 1e-5, 1e-9, 1e-5],
        [1e-6, 1e-8, 2.5e-5],
        estimate_disturbance=False,
        control_inputs=[0],
    )
    law.reset()
    ctrl = MPCController(law, observer=observer, reference=lambda t: [0.1 if t >= 1 else 0.0])
    traj = plants.simulate(rig, ctrl, 6.0, x0=[0.02, 0, 0, 0], friction=False)
    stats = law.statistics()
    print(
        f"frictionless rig, 6 s: final cart position {traj.x[-1, 2]:.4f} m (reference 0.1); "
        f"evaluation median {stats.step_median_s * 1e6:.1f} µs; sources {stats.source_counts}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
