"""Small models shared by the MPC tests (each with its source)."""

from __future__ import annotations

import functools

import control
import numpy as np

from mpc import ExplicitMPC, OnlineMPC, OSQPSettings


def double_integrator() -> control.StateSpace:
    """MPT3's double integrator: A = [[1, 1], [0, 1]], B = [[1], [0.5]], Ts = 1 s.

    Source: ``/work/shared/reference/README.md`` (MPT3 double integrator MPC).
    """
    A = np.array([[1.0, 1.0], [0.0, 1.0]])
    B = np.array([[1.0], [0.5]])
    return control.ss(A, B, np.eye(2), np.zeros((2, 1)), 1.0)


def cart_pendulum(dt: float = 0.01) -> control.StateSpace:
    """Linearised cart–pendulum (force input) about upright, discretised with ZOH.

    States (α, α̇, x, ẋ) [rad, rad/s, m, m/s], input the cart force [N]; point mass m = 0.6 kg
    at l = 0.285 m (centre of the 0.57 m pendulum), cart M = 2 kg (RIGS.md §1 masses; the
    point-mass simplification is ours). Outputs (α, x, ẋ).
    """
    M, m, l, g = 2.0, 0.6, 0.285, 9.81
    A = np.array(
        [
            [0, 1, 0, 0],
            [(M + m) * g / (M * l), 0, 0, 0],
            [0, 0, 0, 1],
            [-m * g / M, 0, 0, 0],
        ]
    )
    B = np.array([[0.0], [-1.0 / (M * l)], [0.0], [1.0 / M]])
    C = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])
    return control.c2d(control.ss(A, B, C, np.zeros((3, 1))), dt)


@functools.cache
def mpt3_explicit() -> ExplicitMPC:
    """Explicit MPC of the MPT3 double-integrator problem over |x_i| ≤ 5 (built once per run).

    Shared by several tests because the exploration takes seconds; callers ``reset()`` it.
    """
    return ExplicitMPC.build(
        double_integrator(),
        5,
        np.eye(2),
        1.0,
        terminal="none",
        u_min=-1,
        u_max=1,
        x_min=-5,
        x_max=5,
        x_explore_min=[-5, -5],
        x_explore_max=[5, 5],
    )


def explicit_cart_pendulum(
    horizon: int, x_box: tuple[np.ndarray, np.ndarray], r_box: tuple[list, list]
) -> ExplicitMPC:
    """Explicit MPC of :func:`cart_pendulum`, |F| ≤ 20 N, cart-position tracking, explored over
    ``x_box`` (states) and ``r_box`` (reference): θ = (x, r) in R⁵."""
    return ExplicitMPC.build(
        cart_pendulum(),
        horizon,
        np.diag([10.0, 1.0, 10.0, 1.0]),
        0.01,
        u_min=-20,
        u_max=20,
        tracked_outputs=[1],
        x_explore_min=x_box[0],
        x_explore_max=x_box[1],
        reference_min=r_box[0],
        reference_max=r_box[1],
    )


def rate_limited_double_integrator(settings: OSQPSettings) -> OnlineMPC:
    """The MPT3 rate-limit variant: N = 20, Q = I, R = 1, |u| ≤ 5, |Δu| ≤ 0.5, no terminal cost.

    One definition for the reference test and the golden-data script that regenerates it.
    """
    return OnlineMPC(
        double_integrator(),
        20,
        np.eye(2),
        1.0,
        terminal="none",
        u_min=-5,
        u_max=5,
        du_min=-0.5,
        du_max=0.5,
        settings=settings,
    )
