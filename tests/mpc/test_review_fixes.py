"""Regression tests for silent-wrong-answer paths found in review: in-place bound updates that
move constraints, a failed target that was silently reused, feedforward past the input bounds."""

from __future__ import annotations

import numpy as np
import pytest

from mpc import InfeasibleTarget, InvalidParameter, OnlineMPC
from mpc.controller import MPCController
from mpc.friction_ff import FrictionFeedforward
from plants.friction import CoulombFriction
from tests.mpc.models import double_integrator
from tests.mpc.test_controller import _mpc


@pytest.mark.parametrize("formulation", ["sparse", "condensed"])
def test_update_refuses_bounds_moved_to_another_state_or_side(formulation: str) -> None:
    mpc = OnlineMPC(
        double_integrator(), 5, np.eye(2), 1.0, u_min=-1, u_max=1,
        x_min=[-5.0, -np.inf], x_max=[5.0, np.inf], formulation=formulation,
        state_constraints="hard",
    )  # fmt: skip
    with pytest.raises(InvalidParameter, match="update"):
        mpc.update(x_min=[-np.inf, -0.2], x_max=[np.inf, 0.2])  # same count, other state
    with pytest.raises(InvalidParameter, match="update"):
        mpc.update(x_min=[-5.0, -np.inf], x_max=[np.inf, np.inf])  # one side dropped
    mpc.update(x_min=[-4.0, -np.inf], x_max=[4.0, np.inf])  # same rows: allowed
    assert mpc.spec.x_max[0] == 4.0


def test_a_failed_target_is_not_silently_reused_on_the_next_call() -> None:
    mpc = OnlineMPC(double_integrator(), 5, np.eye(2), 1.0, u_min=-1, u_max=1, tracked_outputs=[0])
    x = np.zeros(2)
    with pytest.raises(InfeasibleTarget):
        mpc.step(x, [0.1], disturbance=[25.0])  # needs u_s = -25, outside |u| <= 1
    with pytest.raises(InfeasibleTarget):
        mpc.step(x, [0.1], disturbance=[25.0])  # the same call must fail the same way
    u = mpc.step(x, [0.1])  # and the controller still works without the disturbance
    assert np.isfinite(u).all() and abs(float(u[0])) <= 1.0


def test_feedforward_never_pushes_the_command_past_the_input_bounds() -> None:
    ctrl = MPCController(
        _mpc(),
        output_matrix=np.eye(2),
        reference=5.0,  # far: the MPC saturates at +40
        feedforward=FrictionFeedforward(CoulombFriction(2.0)),
        velocity_state=1,
    )
    u = ctrl.step(0.0, np.array([0.0, 0.5]))  # moving: the feedforward adds +2 N
    assert float(u[0]) == pytest.approx(40.0)


def test_explicit_mpc_falls_back_when_the_reference_is_outside_the_table() -> None:
    from mpc import CommandSource, ExplicitMPC, SolveStatus

    law = ExplicitMPC.build(
        double_integrator(), 3, np.eye(2), 1.0, u_min=-1, u_max=1, x_min=-5, x_max=5,
        tracked_outputs=[0], x_explore_min=[-5, -5], x_explore_max=[5, 5],
        reference_min=[-4], reference_max=[4],
    )  # fmt: skip
    sol = law.solve(np.array([1.0, 0.0]), [6.0])  # r = 6 is outside |x| <= 5: no target
    assert sol.status is SolveStatus.OUTSIDE_REGIONS and sol.source is CommandSource.LQR
    assert np.isfinite(sol.u).all() and abs(float(sol.u[0])) <= 1.0
