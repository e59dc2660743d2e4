"""ExplicitMPC.build rejects an empty or inverted exploration box, naming the entry."""

from __future__ import annotations

import numpy as np
import pytest

from mpc import ExplicitMPC, InvalidParameter, OnlineMPC
from tests.mpc.models import double_integrator


def _build(**kw):
    args = dict(u_min=-1, u_max=1, x_explore_min=[-1, -1], x_explore_max=[1, 1])
    args.update(kw)
    return ExplicitMPC.build(double_integrator(), 3, np.eye(2), 1.0, **args)


def test_inverted_state_box_names_the_entry_and_both_values() -> None:
    with pytest.raises(InvalidParameter) as e:
        _build(x_explore_min=[-1, 2], x_explore_max=[1, -2])
    assert e.value.argument == "x_explore_max" and e.value.received == -2.0
    assert "x_explore_max must be > x_explore_min entry by entry" in str(e.value)
    assert "entry 1: x_explore_min[1] = 2; got -2.0" in str(e.value)


def test_zero_width_state_box_is_rejected() -> None:
    with pytest.raises(InvalidParameter, match=r"entry 0: x_explore_min\[0\] = 1; got 1.0"):
        _build(x_explore_min=[1, -1], x_explore_max=[1, 1])


def test_inverted_reference_box_is_rejected() -> None:
    with pytest.raises(InvalidParameter) as e:
        _build(
            x_min=-5, x_max=5, tracked_outputs=[0], x_explore_min=[-5, -5], x_explore_max=[5, 5],
            reference_min=[4], reference_max=[-4],
        )  # fmt: skip
    assert e.value.argument == "reference_max" and e.value.received == -4.0
    assert "entry 0: reference_min[0] = 4" in str(e.value)


def test_indefinite_weight_message_shows_the_matrix_and_its_smallest_eigenvalue() -> None:
    # diag(1, -2): the smallest eigenvalue is -2 (review: the message ended in "got ''").
    with pytest.raises(InvalidParameter) as e:
        OnlineMPC(double_integrator(), 3, np.diag([1.0, -2.0]), 1.0, u_min=-1, u_max=1)
    msg = str(e.value)
    assert e.value.argument == "Q" and "positive semidefinite" in msg
    assert "smallest is -2" in msg and msg.endswith("got [[1.0, 0.0], [0.0, -2.0]]")
