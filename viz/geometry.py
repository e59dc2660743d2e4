"""Drawing dimensions of the three rigs, in metres.

The pose maps (:mod:`viz.poses`) and the meshcat scenes (:mod:`viz.scenes`) need a few lengths
that the dynamics do not (rail length, box sizes). Each rig has a frozen dataclass here whose
defaults are the papers' numbers where the paper gives them (see ``RIGS.md``) and drawing
assumptions otherwise; every field names its source in its metadata. When a rig object from
:mod:`plants` is at hand, :func:`geometry_for` copies the fields its ``geometry`` attribute (or
its ``params``) provides, so the picture follows the model.

World frame of every scene: x to the right (along the rail / beam at rest), y away from the
viewer, z up; origin on the floor under the rig's reference point.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

from viz.errors import UnknownRig

logger = logging.getLogger(__name__)


def _dim(value: float, source: str) -> Any:
    return field(default=value, metadata={"unit": "m", "source": source})


@dataclass(frozen=True)
class PendulumGeometry:
    """Cart with an inverted pendulum (van der Linden & Lambrechts, 1993).

    The rod pivots on the cart's top face; ``alpha = 0`` is upright.
    """

    rod_length_m: float = _dim(0.57, "given: 0.57 m pivot to tip (paper 000)")
    rod_radius_m: float = _dim(0.012, "assumption: drawing only")
    rail_length_m: float = _dim(1.2, "assumption: drawing only, longer than the cart travel")
    rail_height_m: float = _dim(0.10, "assumption: height of the rail axis above the floor")
    cart_size_m: tuple[float, float, float] = field(
        default=(0.16, 0.12, 0.08),
        metadata={"unit": "m", "source": "assumption: drawing only (x, y, z extents)"},
    )

    @property
    def pivot_height_m(self) -> float:
        """Height of the rod pivot above the floor [m]: the cart's top face."""
        return self.rail_height_m + 0.5 * self.cart_size_m[2]


@dataclass(frozen=True)
class MachaGeometry:
    """MACHA: a cart rolling on a beam tilted about pivot A by a force at B (Lucet et al.).

    Beam coordinates: ``s`` along the beam from A (the cart position ``x``), up normal to it.
    As in :mod:`plants.macha`, A is taken at the beam's end: the beam spans ``s`` in
    ``[beam_start_m, beam_start_m + L]``.
    """

    beam_length_m: float = _dim(2.20, "given: L = 2.20 m (paper 001, Table 1)")
    pivot_to_drive_m: float = _dim(1.44, "given: d = 1.44 m (paper 001, Table 1)")
    cart_com_height_m: float = _dim(0.10, "given: h = 0.10 m (paper 001, Table 1)")
    beam_start_m: float = field(
        default=0.0,
        metadata={"unit": "m", "source": "assumption (as plants.macha): A at the beam's end"},
    )
    pivot_height_m: float = _dim(1.2, "assumption: the beam clears the floor at |theta| <= 0.5")
    beam_section_m: float = _dim(0.06, "assumption: drawing only (square section)")
    cart_size_m: tuple[float, float, float] = field(
        default=(0.20, 0.16, 0.12),
        metadata={"unit": "m", "source": "assumption: drawing only (x, y, z extents)"},
    )

    @property
    def beam_end_m(self) -> float:
        """Beam coordinate of the far end of the beam [m]."""
        return self.beam_start_m + self.beam_length_m


@dataclass(frozen=True)
class ToraGeometry:
    """TORA: a cart on a spring with an eccentric arm rotating in the horizontal plane.

    ``e = 0`` is the spring's rest position; the arm's centre of mass is at
    ``(e + l·sin θ, l·cos θ)`` in the horizontal plane, as in the paper's equations.
    """

    arm_length_m: float = _dim(0.15, "assumption: not given (paper 002 gives only m·l)")
    wall_to_cart_m: float = _dim(0.40, "assumption: drawing only, spring length at e = 0")
    cart_height_m: float = _dim(0.10, "assumption: height of the cart centre above the floor")
    cart_size_m: tuple[float, float, float] = field(
        default=(0.20, 0.20, 0.08),
        metadata={"unit": "m", "source": "assumption: drawing only (x, y, z extents)"},
    )
    arm_radius_m: float = _dim(0.012, "assumption: drawing only")
    spring_radius_m: float = _dim(0.015, "assumption: drawing only")


RigGeometry = PendulumGeometry | MachaGeometry | ToraGeometry

#: Drawable rigs by the names :func:`plants.get_rig` uses.
GEOMETRY_TYPES: dict[str, type[PendulumGeometry] | type[MachaGeometry] | type[ToraGeometry]] = {
    "macha": MachaGeometry,
    "pendulum": PendulumGeometry,
    "tora": ToraGeometry,
}


def rig_names() -> tuple[str, ...]:
    """Return the names of the rigs :mod:`viz` can draw, sorted."""
    return tuple(sorted(GEOMETRY_TYPES))


def default_geometry(rig: str) -> RigGeometry:
    """Return the default drawing dimensions of the rig called ``rig``.

    Raises
    ------
    UnknownRig
        If ``rig`` is not one of :func:`rig_names`.
    """
    try:
        return GEOMETRY_TYPES[rig]()
    except KeyError:
        raise UnknownRig(rig, rig_names()) from None


def _positive(value: Any) -> float | None:
    if isinstance(value, int | float) and not isinstance(value, bool) and 0 < value < float("inf"):
        return float(value)
    return None


def _box(value: Any) -> tuple[float, float, float] | None:
    if isinstance(value, tuple | list) and len(value) == 3:
        sizes = tuple(_positive(v) for v in value)
        if all(v is not None for v in sizes):
            return (float(sizes[0]), float(sizes[1]), float(sizes[2]))  # type: ignore[arg-type]
    return None


def _from_plant(rig: str, source: Any) -> dict[str, Any]:
    """Map the names :mod:`plants` uses (``CartPendulumGeometry``, ...) onto our fields."""

    def get(name: str) -> Any:
        return getattr(source, name, None)

    changes: dict[str, Any] = {}
    box = _box(get("cart_size_m"))
    if box is not None:
        changes["cart_size_m"] = box
    cart_x = box[0] if box is not None else None
    if rig == "pendulum":
        for ours in ("rod_length_m", "rod_radius_m"):
            if (v := _positive(get(ours))) is not None:
                changes[ours] = v
        if (half := _positive(get("track_half_length_m"))) is not None:
            changes["rail_length_m"] = 2.0 * half + (cart_x or PendulumGeometry.cart_size_m[0])
    elif rig == "macha":
        pairs = (
            ("beam_length_m", ("beam_length_m",)),
            ("pivot_to_drive_m", ("drive_lever_m", "d_m")),
            ("cart_com_height_m", ("cart_height_m", "h_m")),
        )
        for ours, theirs in pairs:
            found = next((v for n in theirs if (v := _positive(get(n))) is not None), None)
            if found is not None:
                changes[ours] = found
    elif rig == "tora":
        if (v := _positive(get("arm_length_m"))) is not None:
            changes["arm_length_m"] = v
        if (half := _positive(get("travel_half_length_m"))) is not None:
            changes["wall_to_cart_m"] = half + 0.5 * (cart_x or ToraGeometry.cart_size_m[0]) + 0.1
    return changes


def geometry_for(
    rig: str, plant: Any = None, *, params: Mapping[str, Any] | None = None
) -> RigGeometry:
    """Return the drawing dimensions of ``rig``, taken from ``plant`` where it provides them.

    Parameters
    ----------
    rig : str
        ``"pendulum"``, ``"macha"`` or ``"tora"``.
    plant : object, optional
        A :mod:`plants` rig object. Its ``params`` and then its ``geometry``
        (``CartPendulumGeometry.track_half_length_m``, ``MachaGeometry.drive_lever_m``,
        ``ToraGeometry.arm_length_m``, ``cart_size_m``, ...) replace the defaults where they hold
        positive finite numbers.
    params : mapping, optional
        A run's parameter record (``Trajectory.meta["params"]``: ``rod_length_m``,
        ``track_half_length_m``, ``d_m``, ``h_m``, ...), applied last.

    Returns
    -------
    PendulumGeometry or MachaGeometry or ToraGeometry

    Examples
    --------
    >>> geometry_for("macha").pivot_to_drive_m
    1.44
    """
    base = default_geometry(rig)
    changes: dict[str, Any] = {}
    sources = (
        getattr(plant, "params", None),
        getattr(plant, "geometry", None),
        SimpleNamespace(**params) if isinstance(params, Mapping) else None,
    )
    for source in sources:
        if source is not None:
            changes.update(_from_plant(rig, source))
    if changes:
        logger.debug("geometry of %s from the plant: %s", rig, changes)
    return dataclasses.replace(base, **changes)


def plant_geometry(rig: str, meta: Mapping[str, Any] | None = None) -> RigGeometry:
    """Drawing dimensions of ``rig`` as :mod:`plants` builds it, with a run's ``meta`` applied.

    Falls back to the defaults (with a debug log) when :mod:`plants` cannot build the rig.
    """
    plant = None
    try:
        import plants

        kwargs = {}
        variant = (meta or {}).get("variant")
        if rig == "tora" and isinstance(variant, str):
            kwargs["variant"] = variant
        plant = plants.get_rig(rig, **kwargs)
    except Exception as exc:  # plants missing or refusing: draw with the defaults
        logger.debug("plants.get_rig(%r) unavailable for drawing: %s", rig, exc)
    params = (meta or {}).get("params")
    return geometry_for(rig, plant, params=params if isinstance(params, Mapping) else None)
