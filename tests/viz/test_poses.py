"""State-to-pose maps: known poses at known states and rigid-body invariants.

Known values are worked by hand from the frame definitions in ``viz/poses.py`` and the
dimensions in ``viz/geometry.py`` (the papers' numbers where they exist: rod 0.57 m, MACHA
d = 1.44 m, h = 0.10 m).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from viz.errors import StateShapeError, UnknownRig
from viz.geometry import MachaGeometry, PendulumGeometry, ToraGeometry
from viz.poses import STRETCHED_BODIES, body_poses, split_scale

ANGLE = st.floats(-3.0, 3.0)
POS = st.floats(-1.0, 1.0)
RIGS = ("pendulum", "macha", "tora")


def _state(rig: str, position: float, angle: float) -> np.ndarray:
    if rig == "pendulum":
        return np.array([angle, 0.3, position, -0.2])
    if rig == "macha":
        return np.array([position, angle, 0.1, 0.0])
    return np.array([position, 0.0, angle, 1.0])


def test_pendulum_rod_tip_at_known_state() -> None:
    g = PendulumGeometry()
    alpha, cart_x = np.deg2rad(10.0), 0.25
    T = body_poses("pendulum", [alpha, 0.0, cart_x, 0.0], g)["rod_to_world"]
    tip = T @ np.array([0.0, 0.0, g.rod_length_m, 1.0])
    # Tip = pivot + 0.57 m (sin 10°, 0, cos 10°), pivot on top of the cart at x = 0.25 m.
    expected = [cart_x + 0.57 * np.sin(alpha), 0.0, g.pivot_height_m + 0.57 * np.cos(alpha)]
    np.testing.assert_allclose(tip[:3], expected, atol=1e-12)
    np.testing.assert_allclose(
        body_poses("pendulum", [alpha, 0, cart_x, 0], g)["cart_to_world"][:3, 3],
        [cart_x, 0.0, g.rail_height_m],
        atol=1e-15,
    )


def test_macha_cart_and_drive_point_at_known_state() -> None:
    g = MachaGeometry()
    theta, s = 0.3, 0.8
    poses = body_poses("macha", [s, theta, 0.0, 0.0], g)
    A = np.array([0.0, 0.0, g.pivot_height_m])
    along = np.array([np.cos(theta), 0.0, np.sin(theta)])  # positive theta raises the far end
    normal = np.array([-np.sin(theta), 0.0, np.cos(theta)])
    np.testing.assert_allclose(poses["drive_point_to_world"][:3, 3], A + 1.44 * along, atol=1e-12)
    np.testing.assert_allclose(
        poses["cart_to_world"][:3, 3], A + s * along + 0.10 * normal, atol=1e-12
    )
    # The drive rod runs from the floor straight up to B.
    rod = poses["drive_rod_to_world"]
    bottom, top = rod @ [0, 0, 0, 1.0], rod @ [0, 0, 1.0, 1.0]
    np.testing.assert_allclose(top[:3], poses["drive_point_to_world"][:3, 3], atol=1e-12)
    assert bottom[2] == pytest.approx(0.0, abs=1e-15)


def test_tora_arm_centre_of_mass_matches_the_paper_kinematics() -> None:
    g = ToraGeometry()
    e, theta = 0.05, 0.7
    poses = body_poses("tora", [e, 0.0, theta, 0.0], g)
    com = poses["arm_to_world"] @ np.array([g.arm_length_m, 0.0, 0.0, 1.0])
    # Paper 002: the arm mass is at e + l sin(theta) along the cart's axis, l cos(theta) across.
    expected = [e + g.arm_length_m * np.sin(theta), g.arm_length_m * np.cos(theta)]
    np.testing.assert_allclose(com[:2], expected, atol=1e-12)
    spring = poses["spring_to_world"]
    far_end = spring @ [1.0, 0, 0, 1.0]
    assert far_end[0] == pytest.approx(e - 0.5 * g.cart_size_m[0], abs=1e-12)


def test_tora_accepts_the_six_state_hbridge_model() -> None:
    x4 = [0.01, 0.0, 0.2, 0.0]
    x6 = [*x4, 0.19, 0.0]
    for name, T in body_poses("tora", x6).items():
        np.testing.assert_array_equal(T, body_poses("tora", x4)[name])


@pytest.mark.parametrize("rig", RIGS)
@settings(max_examples=40, deadline=None)
@given(position=POS, angle=ANGLE)
def test_rigid_bodies_are_proper_rigid_transforms(rig: str, position: float, angle: float) -> None:
    poses = body_poses(rig, _state(rig, position, angle))
    for name, T in poses.items():
        assert T.shape == (4, 4)
        np.testing.assert_array_equal(T[3], [0, 0, 0, 1])
        _, R, scale = split_scale(T)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)
        if name in STRETCHED_BODIES[rig]:
            axis = STRETCHED_BODIES[rig][name]
            assert scale[axis] > 0
            np.testing.assert_allclose(np.delete(scale, axis), 1.0, atol=1e-12)
        else:
            np.testing.assert_allclose(scale, 1.0, atol=1e-12)


@pytest.mark.parametrize("rig", RIGS)
@settings(max_examples=30, deadline=None)
@given(position=POS, a=ANGLE, b=ANGLE)
def test_distances_within_a_body_do_not_depend_on_the_state(
    rig: str, position: float, a: float, b: float
) -> None:
    points = np.array([[0.1, -0.2, 0.3, 1.0], [-0.4, 0.05, 0.2, 1.0]]).T
    pa = body_poses(rig, _state(rig, position, a))
    pb = body_poses(rig, _state(rig, -position, b))
    for name in pa:
        if name in STRETCHED_BODIES[rig]:
            continue
        da = np.linalg.norm(np.diff((pa[name] @ points)[:3], axis=1))
        db = np.linalg.norm(np.diff((pb[name] @ points)[:3], axis=1))
        assert da == pytest.approx(db, rel=1e-12)


@pytest.mark.parametrize("rig", RIGS)
def test_batched_poses_equal_one_by_one(rig: str) -> None:
    rng = np.random.default_rng(7)
    X = rng.uniform(-0.4, 0.4, size=(5, 4))
    batch = body_poses(rig, X)
    for k in range(5):
        for name, T in body_poses(rig, X[k]).items():
            np.testing.assert_allclose(batch[name][k], T, atol=1e-15)


def test_bad_states_and_rigs_are_named_in_the_error() -> None:
    with pytest.raises(StateShapeError, match=r"x: expected shape .*got \(3,\)"):
        body_poses("pendulum", [0.0, 0.0, 0.0])
    with pytest.raises(StateShapeError, match="non-finite values in sample 1"):
        body_poses("macha", [[0, 0, 0, 0], [0, np.nan, 0, 0]])
    with pytest.raises(UnknownRig, match="pendulum"):
        body_poses("segway", [0.0] * 4)
