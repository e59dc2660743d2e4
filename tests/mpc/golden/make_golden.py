"""Regenerate the golden closed-loop MPC trajectories in this folder.

Run from the repository root:  ``python -m tests.mpc.golden.make_golden``

Each scenario is a deterministic closed loop on a linear model (no noise), stored as
``<name>.npz`` with the states ``x`` (steps + 1, n_x) and commands ``u`` (steps, n_u) and the
versions of the solvers that produced them. ``test_golden.py`` re-runs every scenario and
compares with the per-solver tolerance named by the scenario (``tests/solver_tolerances.py``),
so an OSQP / DAQP upgrade that changes the answers fails the tests.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mpc import OnlineMPC, OSQPSettings
from tests.mpc.models import (
    cart_pendulum,
    double_integrator,
    mpt3_explicit,
    rate_limited_double_integrator,
)

HERE = Path(__file__).resolve().parent


@dataclass(frozen=True)
class Scenario:
    """A closed loop: a law factory, the model, x0, a reference schedule, the tolerance key."""

    name: str
    make_law: Callable[[], object]
    model: Callable[[], object]
    x0: tuple[float, ...]
    steps: int
    reference: Callable[[int], list[float] | None]
    solver: str
    tolerance_key: str


def _pendulum_online() -> OnlineMPC:
    return OnlineMPC(
        cart_pendulum(),
        20,
        np.diag([10.0, 1.0, 10.0, 1.0]),
        0.01,
        u_min=-15.0,
        u_max=15.0,
        du_min=-3.0,
        du_max=3.0,
        x_min=[-0.2, -np.inf, -0.3, -np.inf],
        x_max=[0.2, np.inf, 0.3, np.inf],
        tracked_outputs=[1],
        settings=OSQPSettings.tight(),
    )


def _rate_limited_online() -> OnlineMPC:
    return rate_limited_double_integrator(OSQPSettings.tight())


SCENARIOS = (
    Scenario(
        "pendulum_online_soft_rate",
        _pendulum_online,
        cart_pendulum,
        (0.05, 0.0, 0.0, 0.0),
        120,
        lambda k: [0.25 if k < 60 else -0.1],
        "OSQP",
        "u_abs_tight",
    ),
    Scenario(
        "double_integrator_rate_limit",
        _rate_limited_online,
        double_integrator,
        (10.0, 1.0),
        30,
        lambda k: None,
        "OSQP",
        "u_abs_tight",
    ),
    Scenario(
        "double_integrator_explicit",
        mpt3_explicit,
        double_integrator,
        (4.0, 0.0),
        15,
        lambda k: None,
        "DAQP",
        "u_abs",
    ),
)


def run_scenario(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Simulate the closed loop; returns (x, u)."""
    law = scenario.make_law()
    law.reset()  # type: ignore[attr-defined]
    sys = scenario.model()
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    x = np.asarray(scenario.x0, dtype=float)
    xs, us = [x.copy()], []
    for k in range(scenario.steps):
        u = law.step(x, scenario.reference(k))  # type: ignore[attr-defined]
        x = A @ x + B @ u
        xs.append(x.copy())
        us.append(np.array(u, dtype=float))
    return np.asarray(xs), np.asarray(us)


def main() -> None:
    """Write every scenario's golden file."""
    import daqp  # noqa: F401  (version recorded below when available)
    import osqp

    for scenario in SCENARIOS:
        x, u = run_scenario(scenario)
        np.savez(HERE / f"{scenario.name}.npz", x=x, u=u, osqp_version=np.array(osqp.__version__))
        print(f"wrote {scenario.name}.npz: {len(u)} steps")


if __name__ == "__main__":
    main()
