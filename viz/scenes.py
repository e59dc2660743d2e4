"""meshcat scenes of the rigs: the parts, their colours, and drawing a state.

A scene is a meshcat group per body at ``frictionlab/<rig>/<body>`` (``cart``, ``rod``, ...)
whose transform is the body's pose from :mod:`viz.poses`; each body holds one or more visual
parts with a fixed offset in the body frame. :func:`scene_parts` describes the parts as plain
data (no meshcat), :func:`build_scene` sends them to a ``meshcat.Visualizer`` and
:func:`draw_state` moves the bodies.

Colours (``0xRRGGBB``, Lambert shading; the browser test looks for these hues):

=========  ==================================================================================
rig        parts
=========  ==================================================================================
pendulum   rails grey ``0x8c8c8c``, cart blue ``0x1f5fd6``, rod orange ``0xf08c1e``
macha      pedestal grey ``0x8c8c8c``, pivot A black ``0x202020``, beam green ``0x2ca02c``,
           drive point B red ``0xd62728``, drive rod purple ``0x9467bd``, cart blue ``0x1f5fd6``
tora       wall grey ``0x8c8c8c``, spring yellow ``0xe6c619``, cart blue ``0x1f5fd6``,
           arm orange ``0xf08c1e``
=========  ==================================================================================

The same calls work on a live server (:class:`viz.server.MeshcatServer`), in Jupyter (end a cell
with ``vis.jupyter_cell()``) and on the serverless :class:`viz.offline.OfflineWindow` that writes
static HTML.

Examples
--------
>>> from viz.offline import offline_visualizer
>>> vis = offline_visualizer()
>>> scene = build_scene(vis, "pendulum")
>>> draw_state(vis, scene, [0.1, 0.0, 0.2, 0.0])
>>> "<script src" in vis.static_html()
False
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from viz.errors import BadArgument, UnknownRig
from viz.geometry import (
    MachaGeometry,
    PendulumGeometry,
    RigGeometry,
    ToraGeometry,
    geometry_for,
    rig_names,
)
from viz.poses import FloatArray, body_poses, rotation_z, translation

#: Part colours per rig, ``0xRRGGBB`` (documented in the module docstring).
PART_COLOURS: dict[str, dict[str, int]] = {
    "macha": {
        "pedestal": 0x8C8C8C,
        "pivot": 0x202020,
        "beam": 0x2CA02C,
        "drive_point": 0xD62728,
        "drive_rod": 0x9467BD,
        "cart": 0x1F5FD6,
    },
    "pendulum": {"rails": 0x8C8C8C, "cart": 0x1F5FD6, "rod": 0xF08C1E},
    "tora": {"wall": 0x8C8C8C, "spring": 0xE6C619, "cart": 0x1F5FD6, "arm": 0xF08C1E},
}

ShapeKind = Literal["box", "cylinder", "sphere"]


@dataclass(frozen=True)
class PartSpec:
    """One visual part of a rig, as data.

    Attributes
    ----------
    body : str
        The pose it rides on, e.g. ``"cart_to_world"``.
    name : str
        Part name, a key of :data:`PART_COLOURS` for the rig.
    kind : {"box", "cylinder", "sphere"}
        Shape. A cylinder follows three.js: its axis is the part's local y, centred.
    size_m : tuple of float
        Box ``(x, y, z)`` extents, cylinder ``(height, radius)``, sphere ``(radius,)`` [m].
    colour : int
        ``0xRRGGBB``.
    offset : ndarray, shape (4, 4)
        Part frame in the body frame.
    """

    body: str
    name: str
    kind: ShapeKind
    size_m: tuple[float, ...]
    colour: int
    offset: FloatArray


@dataclass(frozen=True)
class RigScene:
    """A rig drawn in a meshcat visualizer.

    Attributes
    ----------
    rig : str
        Rig name.
    geometry : PendulumGeometry or MachaGeometry or ToraGeometry
        The dimensions used.
    root : str
        meshcat path of the rig's group, relative to the visualizer (``"frictionlab/pendulum"``).
    parts : tuple of PartSpec
        What was drawn.
    """

    rig: str
    geometry: RigGeometry
    root: str
    parts: tuple[PartSpec, ...]

    @property
    def bodies(self) -> tuple[str, ...]:
        """Pose names of the bodies, in drawing order, without repeats."""
        return tuple(dict.fromkeys(p.body for p in self.parts))

    def body_path(self, body: str) -> str:
        """meshcat path of the group that carries ``body`` (a pose name like ``cart_to_world``)."""
        return f"{self.root}/{body.removesuffix('_to_world')}"


def _along_z(length_m: float, start_m: float = 0.0) -> FloatArray:
    """Offset of a three.js cylinder (axis y) so it runs along body z from ``start_m``."""
    R = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])
    return translation([0.0, 0.0, start_m + 0.5 * length_m])[0] @ R


def _along_x(length_m: float, start_m: float = 0.0, y_m: float = 0.0) -> FloatArray:
    """Offset of a three.js cylinder (axis y) so it runs along body x from ``start_m``."""
    return translation([start_m + 0.5 * length_m, y_m, 0.0])[0] @ rotation_z(-0.5 * np.pi)[0]


def _at(x: float, y: float = 0.0, z: float = 0.0) -> FloatArray:
    return translation([x, y, z])[0]


def _pendulum_parts(g: PendulumGeometry) -> list[PartSpec]:
    c = PART_COLOURS["pendulum"]
    gauge = 0.35 * g.cart_size_m[1]
    half = 0.5 * g.rail_length_m
    rails = [
        PartSpec("rail_to_world", "rails", "cylinder", (g.rail_length_m, 0.01), c["rails"], o)
        for o in (_along_x(g.rail_length_m, -half, -gauge), _along_x(g.rail_length_m, -half, gauge))
    ]
    return [
        *rails,
        PartSpec("cart_to_world", "cart", "box", g.cart_size_m, c["cart"], np.eye(4)),
        PartSpec(
            "rod_to_world",
            "rod",
            "cylinder",
            (g.rod_length_m, g.rod_radius_m),
            c["rod"],
            _along_z(g.rod_length_m),
        ),
        PartSpec("rod_to_world", "rod", "sphere", (2.0 * g.rod_radius_m,), c["rod"], _at(0, 0, 0)),
    ]


def _macha_parts(g: MachaGeometry) -> list[PartSpec]:
    c = PART_COLOURS["macha"]
    section = g.beam_section_m
    return [
        PartSpec(
            "pivot_to_world",
            "pedestal",
            "box",
            (section, section, g.pivot_height_m),
            c["pedestal"],
            _at(0.0, 0.0, -0.5 * g.pivot_height_m),
        ),
        PartSpec(
            "pivot_to_world",
            "pivot",
            "cylinder",
            (2.5 * section, 0.6 * section),
            c["pivot"],
            np.eye(4),
        ),
        PartSpec(
            "beam_to_world",
            "beam",
            "box",
            (g.beam_length_m, 1.5 * section, 0.5 * section),
            c["beam"],
            _at(g.beam_start_m + 0.5 * g.beam_length_m, 0.0, -0.25 * section),
        ),
        PartSpec(
            "drive_point_to_world", "drive_point", "sphere", (section,), c["drive_point"], np.eye(4)
        ),
        PartSpec(
            "drive_rod_to_world",
            "drive_rod",
            "cylinder",
            (1.0, 0.3 * section),
            c["drive_rod"],
            _along_z(1.0),
        ),
        PartSpec(
            "cart_to_world",
            "cart",
            "box",
            g.cart_size_m,
            c["cart"],
            # The body origin is the cart's centre of mass, h above the beam's top face.
            _at(0.0, 0.0, 0.5 * g.cart_size_m[2] - g.cart_com_height_m),
        ),
    ]


def _tora_parts(g: ToraGeometry) -> list[PartSpec]:
    c = PART_COLOURS["tora"]
    wall_height = 2.0 * g.cart_height_m + g.cart_size_m[2]
    return [
        PartSpec(
            "wall_to_world",
            "wall",
            "box",
            (0.03, 1.5 * g.cart_size_m[1], wall_height),
            c["wall"],
            _at(-0.015, 0.0, 0.5 * wall_height - g.cart_height_m),
        ),
        PartSpec(
            "spring_to_world",
            "spring",
            "cylinder",
            (1.0, g.spring_radius_m),
            c["spring"],
            _along_x(1.0),
        ),
        PartSpec("cart_to_world", "cart", "box", g.cart_size_m, c["cart"], np.eye(4)),
        PartSpec(
            "arm_to_world",
            "arm",
            "cylinder",
            (g.arm_length_m, g.arm_radius_m),
            c["arm"],
            translation([0.0, 0.0, 0.5 * g.cart_size_m[2] + g.arm_radius_m])[0]
            @ _along_x(g.arm_length_m),
        ),
        PartSpec(
            "arm_to_world",
            "arm",
            "sphere",
            (3.0 * g.arm_radius_m,),
            c["arm"],
            _at(g.arm_length_m, 0.0, 0.5 * g.cart_size_m[2] + g.arm_radius_m),
        ),
    ]


def scene_parts(rig: str, geometry: RigGeometry | None = None) -> tuple[PartSpec, ...]:
    """Describe the visual parts of ``rig`` (pure data, no meshcat).

    Raises
    ------
    UnknownRig
        If ``rig`` is not drawable.
    """
    g = geometry if geometry is not None else geometry_for(rig)
    if rig == "pendulum" and isinstance(g, PendulumGeometry):
        return tuple(_pendulum_parts(g))
    if rig == "macha" and isinstance(g, MachaGeometry):
        return tuple(_macha_parts(g))
    if rig == "tora" and isinstance(g, ToraGeometry):
        return tuple(_tora_parts(g))
    if rig not in rig_names():
        raise UnknownRig(rig, rig_names())
    raise BadArgument("geometry", f"the {rig} geometry dataclass", type(g).__name__)


def _meshcat_object(part: PartSpec) -> Any:
    import meshcat.geometry as mg

    material = mg.MeshLambertMaterial(color=part.colour)
    if part.kind == "box":
        shape: Any = mg.Box(list(part.size_m))
    elif part.kind == "cylinder":
        shape = mg.Cylinder(part.size_m[0], radius=part.size_m[1])
    else:
        shape = mg.Sphere(part.size_m[0])
    return mg.Mesh(shape, material)


def camera_placement(
    rig: str, geometry: RigGeometry
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Where the default camera looks and from where, scaled to the rig's size.

    Returns
    -------
    target : tuple of float
        World point the camera looks at [m].
    offset : tuple of float
        Camera position relative to ``target`` [m] (in front, the −y side, slightly above).
    """
    g = geometry
    if isinstance(g, PendulumGeometry):
        size = max(g.rail_length_m, g.rod_length_m + g.pivot_height_m)
        target = (0.0, 0.0, 0.5 * (g.pivot_height_m + g.rod_length_m))
    elif isinstance(g, MachaGeometry):
        size = g.beam_length_m + 0.3
        target = (g.beam_start_m + 0.45 * g.beam_length_m, 0.0, 0.75 * g.pivot_height_m)
    elif isinstance(g, ToraGeometry):
        size = g.wall_to_cart_m + g.arm_length_m
        target = (0.5 * (g.arm_length_m - g.wall_to_cart_m), 0.0, g.cart_height_m)
    else:
        raise UnknownRig(f"{rig} with {type(g).__name__}", rig_names())
    return target, (0.12 * size, -1.15 * size, 0.4 * size)


def set_camera(vis: Any, rig: str, geometry: RigGeometry | None = None, *, root: str) -> None:
    """Frame ``rig`` in meshcat's default camera: from the front (the −y side), slightly above.

    meshcat's orbit camera always looks at the viewer's origin, so the rig's group at ``root``
    is shifted to bring its centre there (and the floor grid with it); poses inside the group
    stay in the rig's world frame. The camera object lives in a frame rotated so that three.js'
    y is the world z: a world offset ``(dx, dy, dz)`` is the camera position ``(dx, dz, −dy)``
    there. meshcat's origin axes are hidden.
    """
    target, (dx, dy, dz) = camera_placement(rig, geometry or geometry_for(rig))
    shift = translation([-target[0], -target[1], -target[2]])[0]
    vis[root].set_transform(shift)
    vis["/Grid"].set_transform(translation([0.0, 0.0, -target[2]])[0])
    vis["/Cameras/default/rotated/<object>"].set_property("position", [dx, dz, -dy])
    vis["/Axes"].set_property("visible", False)


def build_scene(
    vis: Any,
    rig: str,
    geometry: RigGeometry | None = None,
    *,
    root: str = "frictionlab",
    camera: bool = True,
) -> RigScene:
    """Draw the rig's parts in ``vis`` at the rig's rest state and return the scene handle.

    Parameters
    ----------
    vis : meshcat.Visualizer
        Any visualizer (live server, Jupyter, or :func:`viz.offline.offline_visualizer`).
    rig : str
        ``"pendulum"``, ``"macha"`` or ``"tora"``.
    geometry : optional
        Drawing dimensions (:func:`viz.geometry.geometry_for`); defaults when omitted.
    root : str
        meshcat path under which the rig's group is created.
    camera : bool
        Also frame the rig in the default camera (:func:`set_camera`).

    Returns
    -------
    RigScene
    """
    g = geometry if geometry is not None else geometry_for(rig)
    parts = scene_parts(rig, g)
    scene = RigScene(rig=rig, geometry=g, root=f"{root}/{rig}", parts=parts)
    counts: dict[str, int] = {}
    for part in parts:
        index = counts.get(part.name, 0)
        counts[part.name] = index + 1
        node = vis[scene.body_path(part.body)][f"{part.name}_{index}"]
        node.set_object(_meshcat_object(part))
        node.set_transform(part.offset)
    if camera:
        set_camera(vis, rig, g, root=scene.root)
    draw_state(vis, scene, np.zeros(4))
    return scene


def draw_state(vis: Any, scene: RigScene, x: ArrayLike) -> None:
    """Move every body of ``scene`` to its pose at the state ``x`` of shape ``(4,)``."""
    poses = body_poses(scene.rig, x, scene.geometry)
    for body in scene.bodies:
        vis[scene.body_path(body)].set_transform(poses[body])


def part_world_transforms(scene: RigScene, x: ArrayLike) -> list[FloatArray]:
    """World transform ``T_body(x) · offset`` of every part of ``scene`` at state ``x``.

    Used by the tests (where does the rod's tip end up?) and by anything that needs the drawn
    geometry without a browser.
    """
    poses = body_poses(scene.rig, x, scene.geometry)
    return [poses[p.body] @ p.offset for p in scene.parts]
