"""State-to-pose maps of the rigs: pure numpy, no meshcat.

Each map takes a state vector ``x`` of shape ``(4,)`` (or a history of shape ``(N, 4)``) in the
rig's state order and SI units, and returns one homogeneous transform per body, named
``<body>_to_world``: a 4×4 matrix ``T`` (or an ``(N, 4, 4)`` stack) such that a point ``p_body``
[m] fixed in the body is at ``T @ [p_body, 1]`` in the world frame (x right, y away from the
viewer, z up; see :mod:`viz.geometry`).

Rigid bodies have ``T[:3, :3]`` a rotation. The few bodies that stretch (springs, the MACHA drive
rod) are listed in :data:`STRETCHED_BODIES`; their linear part is ``R · diag(s)`` with a scale
``s`` along one body axis, and a unit-length drawing.

State orders (from ``docs/architecture.md``):

- pendulum: ``(alpha, alpha_dot, x, x_dot)`` [rad, rad/s, m, m/s]; ``alpha = 0`` upright, a
  positive ``alpha`` tips the rod towards +x.
- MACHA: ``(x, theta, x_dot, theta_dot)`` [m, rad, m/s, rad/s]; ``x`` along the beam from pivot
  A; a positive ``theta`` raises the far end (gravity then rolls the cart back, ``ẍ ≈ −g sin θ``).
- TORA: ``(e, e_dot, theta, theta_dot)`` [m, m/s, rad, rad/s]; the arm's centre of mass is at
  ``(e + l·sin θ, l·cos θ)`` in the horizontal plane.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from viz.errors import StateShapeError, UnknownRig
from viz.geometry import (
    MachaGeometry,
    PendulumGeometry,
    RigGeometry,
    ToraGeometry,
    default_geometry,
    rig_names,
)

FloatArray = NDArray[np.float64]
Poses = dict[str, FloatArray]

#: Number of states of every drawable rig.
N_STATES = 4
#: State vector lengths each pose map accepts (the TORA H-bridge model adds the motor angle).
STATE_SIZES: dict[str, tuple[int, ...]] = {"macha": (4,), "pendulum": (4,), "tora": (4, 6)}

#: Bodies whose transform has a scale: name -> (body axis index that stretches).
STRETCHED_BODIES: dict[str, dict[str, int]] = {
    "macha": {"drive_rod_to_world": 2},
    "pendulum": {},
    "tora": {"spring_to_world": 0},
}


def _as_states(x: ArrayLike, sizes: tuple[int, ...] = (N_STATES,)) -> tuple[FloatArray, bool]:
    """Return ``x`` as an ``(N, n)`` array and whether the input was a single state."""
    arr = np.asarray(x, dtype=float)
    single = arr.ndim == 1
    states = arr.reshape(1, -1) if single else arr
    if states.ndim != 2 or states.shape[1] not in sizes:
        n = " or ".join(str(k) for k in sizes)
        raise StateShapeError("x", f"shape (n,) or (N, n) with n = {n}", str(arr.shape))
    if not np.all(np.isfinite(states)):
        bad = int(np.argmax(~np.all(np.isfinite(states), axis=1)))
        raise StateShapeError("x", "finite entries", f"non-finite values in sample {bad}")
    return states, single


def translation(p: ArrayLike) -> FloatArray:
    """Homogeneous translations by ``p`` of shape ``(N, 3)`` [m] -> ``(N, 4, 4)``."""
    pts = np.atleast_2d(np.asarray(p, dtype=float))
    T = np.tile(np.eye(4), (pts.shape[0], 1, 1))
    T[:, :3, 3] = pts
    return T


def rotation_y(angle_rad: ArrayLike) -> FloatArray:
    """Rotations about the world y axis by ``angle_rad`` of shape ``(N,)`` -> ``(N, 4, 4)``.

    ``R_y(φ)`` maps the z axis to ``(sin φ, 0, cos φ)`` and the x axis to ``(cos φ, 0, −sin φ)``.
    """
    a = np.atleast_1d(np.asarray(angle_rad, dtype=float))
    c, s = np.cos(a), np.sin(a)
    T = np.tile(np.eye(4), (a.shape[0], 1, 1))
    T[:, 0, 0], T[:, 0, 2], T[:, 2, 0], T[:, 2, 2] = c, s, -s, c
    return T


def rotation_z(angle_rad: ArrayLike) -> FloatArray:
    """Rotations about the world z axis by ``angle_rad`` of shape ``(N,)`` -> ``(N, 4, 4)``.

    ``R_z(φ)`` maps the x axis to ``(cos φ, sin φ, 0)``.
    """
    a = np.atleast_1d(np.asarray(angle_rad, dtype=float))
    c, s = np.cos(a), np.sin(a)
    T = np.tile(np.eye(4), (a.shape[0], 1, 1))
    T[:, 0, 0], T[:, 0, 1], T[:, 1, 0], T[:, 1, 1] = c, -s, s, c
    return T


def scaling(scale: ArrayLike, axis: int) -> FloatArray:
    """Homogeneous scalings by ``scale`` of shape ``(N,)`` along body ``axis`` -> ``(N, 4, 4)``."""
    s = np.atleast_1d(np.asarray(scale, dtype=float))
    T = np.tile(np.eye(4), (s.shape[0], 1, 1))
    T[:, axis, axis] = s
    return T


def _constant(T: FloatArray, n: int) -> FloatArray:
    return np.broadcast_to(T, (n, 4, 4)).copy()


def pendulum_poses(x: ArrayLike, geometry: PendulumGeometry | None = None) -> Poses:
    """Body poses of the cart-pendulum at state(s) ``x``.

    Parameters
    ----------
    x : array_like, shape (4,) or (N, 4)
        ``(alpha, alpha_dot, x, x_dot)`` [rad, rad/s, m, m/s].
    geometry : PendulumGeometry, optional
        Drawing dimensions; the defaults when omitted.

    Returns
    -------
    dict of str to ndarray, shape (4, 4) or (N, 4, 4)
        ``rail_to_world`` (rail centre, fixed at ``(0, 0, h_rail)``), ``cart_to_world`` (cart
        centre at ``(x, 0, h_rail)``), ``rod_to_world`` (origin at the pivot on the cart's top
        face, body z along the rod towards the tip: ``R_y(alpha)``).

    Examples
    --------
    >>> T = pendulum_poses([0.0, 0.0, 0.2, 0.0])["rod_to_world"]
    >>> [round(float(v), 3) for v in T[:3, 3]]
    [0.2, 0.0, 0.14]
    """
    g = geometry or PendulumGeometry()
    states, single = _as_states(x)
    n = states.shape[0]
    alpha, cart_x = states[:, 0], states[:, 2]
    zeros = np.zeros(n)
    poses = {
        "rail_to_world": _constant(translation([0.0, 0.0, g.rail_height_m])[0], n),
        "cart_to_world": translation(np.column_stack([cart_x, zeros, zeros + g.rail_height_m])),
        "rod_to_world": translation(np.column_stack([cart_x, zeros, zeros + g.pivot_height_m]))
        @ rotation_y(alpha),
    }
    return _finish(poses, single)


def macha_poses(x: ArrayLike, geometry: MachaGeometry | None = None) -> Poses:
    """Body poses of MACHA at state(s) ``x``.

    Parameters
    ----------
    x : array_like, shape (4,) or (N, 4)
        ``(x, theta, x_dot, theta_dot)`` [m, rad, m/s, rad/s].
    geometry : MachaGeometry, optional
        Drawing dimensions; the paper's L, L1, d, h when omitted.

    Returns
    -------
    dict of str to ndarray, shape (4, 4) or (N, 4, 4)
        ``pivot_to_world`` (A, fixed at ``(0, 0, h_A)``), ``beam_to_world``
        (``T(A) · R_y(−θ)``: body x along the beam from A, body z normal to it),
        ``drive_point_to_world`` (B: ``beam_to_world · T(d, 0, 0)``), ``cart_to_world`` (cart
        centre of mass: ``beam_to_world · T(x, 0, h)``) and the stretched ``drive_rod_to_world``
        (a vertical rod from the floor under B up to B: translation to the floor point times a
        scale ``z_B`` along body z).

    Examples
    --------
    >>> T = macha_poses([0.5, 0.0, 0.0, 0.0])["cart_to_world"]
    >>> [round(float(v), 3) for v in T[:3, 3]]
    [0.5, 0.0, 1.3]
    """
    g = geometry or MachaGeometry()
    states, single = _as_states(x)
    n = states.shape[0]
    cart_s, theta = states[:, 0], states[:, 1]
    zeros = np.zeros(n)
    pivot = translation([0.0, 0.0, g.pivot_height_m])[0]
    beam = pivot @ rotation_y(-theta)
    drive_point = beam @ translation([g.pivot_to_drive_m, 0.0, 0.0])[0]
    cart = beam @ translation(np.column_stack([cart_s, zeros, zeros + g.cart_com_height_m]))
    b_world = drive_point[:, :3, 3]
    floor_under_b = np.column_stack([b_world[:, 0], b_world[:, 1], zeros])
    # Clamped: B below the floor (|theta| far past the rig's 0.5 rad) draws a stub, not a flip.
    drive_rod = translation(floor_under_b) @ scaling(np.maximum(b_world[:, 2], 1e-3), axis=2)
    poses = {
        "pivot_to_world": _constant(pivot, n),
        "beam_to_world": beam,
        "drive_point_to_world": drive_point,
        "cart_to_world": cart,
        "drive_rod_to_world": drive_rod,
    }
    return _finish(poses, single)


def tora_poses(x: ArrayLike, geometry: ToraGeometry | None = None) -> Poses:
    """Body poses of the TORA at state(s) ``x``.

    Parameters
    ----------
    x : array_like, shape (n,) or (N, n), n = 4 or 6
        ``(e, e_dot, theta, theta_dot)`` [m, m/s, rad, rad/s]; the H-bridge model's extra
        motor-side states ``(phi, phi_dot)`` are ignored (the arm is at ``theta``).
    geometry : ToraGeometry, optional
        Drawing dimensions; the defaults when omitted.

    Returns
    -------
    dict of str to ndarray, shape (4, 4) or (N, 4, 4)
        ``wall_to_world`` (the spring's anchor, fixed at ``(−w, 0, h)``), ``cart_to_world`` (cart
        centre at ``(e, 0, h)``), ``arm_to_world`` (origin on the shaft at the cart centre, body x
        along the arm towards its centre of mass at ``(e + l sin θ, l cos θ, h)``:
        ``T(e, 0, h) · R_z(π/2 − θ)``) and the stretched ``spring_to_world`` (from the wall to the
        cart's near face: translation to the wall times a scale ``w + e − c_x/2`` along body x).

    Examples
    --------
    >>> T = tora_poses([0.0, 0.0, 0.0, 0.0])["arm_to_world"]
    >>> [round(float(v), 3) for v in T[:3, 0]]
    [0.0, 1.0, 0.0]
    """
    g = geometry or ToraGeometry()
    states, single = _as_states(x, STATE_SIZES["tora"])
    n = states.shape[0]
    e, theta = states[:, 0], states[:, 2]
    zeros = np.zeros(n)
    height = zeros + g.cart_height_m
    wall = translation([-g.wall_to_cart_m, 0.0, g.cart_height_m])[0]
    cart = translation(np.column_stack([e, zeros, height]))
    spring_length = g.wall_to_cart_m + e - 0.5 * g.cart_size_m[0]
    poses = {
        "wall_to_world": _constant(wall, n),
        "cart_to_world": cart,
        "arm_to_world": cart @ rotation_z(0.5 * np.pi - theta),
        "spring_to_world": _constant(wall, n) @ scaling(np.maximum(spring_length, 1e-3), axis=0),
    }
    return _finish(poses, single)


def _finish(poses: Poses, single: bool) -> Poses:
    return {k: (v[0] if single else v) for k, v in poses.items()}


_POSE_MAPS: dict[str, Callable[..., Poses]] = {
    "macha": macha_poses,
    "pendulum": pendulum_poses,
    "tora": tora_poses,
}


def body_poses(rig: str, x: ArrayLike, geometry: RigGeometry | None = None) -> Poses:
    """Body poses of the rig called ``rig`` at state(s) ``x`` (dispatches to the maps above).

    Raises
    ------
    UnknownRig
        If ``rig`` is not ``"pendulum"``, ``"macha"`` or ``"tora"``.
    StateShapeError
        If ``x`` is not ``(4,)`` or ``(N, 4)`` and finite.
    """
    try:
        pose_map = _POSE_MAPS[rig]
    except KeyError:
        raise UnknownRig(rig, rig_names()) from None
    return pose_map(x, geometry if geometry is not None else default_geometry(rig))


def split_scale(T: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Split transforms into position [m], rotation and per-axis scale.

    Parameters
    ----------
    T : array_like, shape (4, 4) or (N, 4, 4)
        Homogeneous transforms whose linear part is ``R · diag(s)`` with ``s > 0``.

    Returns
    -------
    position : ndarray, shape (..., 3)
    rotation : ndarray, shape (..., 3, 3)
    scale : ndarray, shape (..., 3)
        The column norms of the linear part.
    """
    M = np.asarray(T, dtype=float)
    linear = M[..., :3, :3]
    scale = np.linalg.norm(linear, axis=-2)
    return M[..., :3, 3], linear / scale[..., None, :], scale
