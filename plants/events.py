"""Stick–slip events recorded by the simulator."""

from __future__ import annotations

import enum
from dataclasses import dataclass


class EventKind(enum.Enum):
    """What happened at a friction joint."""

    #: The joint's velocity reached zero and static friction holds it: it is now at rest.
    STICK = "stick"
    #: A joint at rest broke away: the force needed to hold it exceeded the break-away force.
    SLIP = "slip"
    #: The velocity crossed zero but static friction could not hold it: it moves the other way.
    REVERSAL = "reversal"
    #: A body hit a hard end stop (:mod:`plants.end_stops`); ``joint`` names the stopped state.
    IMPACT = "impact"


@dataclass(frozen=True)
class StickSlipEvent:
    """One stick–slip event.

    Attributes
    ----------
    t : float
        Time of the event [s] (located within the physics step for STICK and REVERSAL).
    joint : str
        Name of the friction joint (``rig.friction_joint_names``).
    kind : EventKind
        Stick, slip or reversal.
    position : float
        The joint's coordinate at the event [m] or [rad].
    holding_force : float
        The friction force that would hold the joint at rest at that instant [N] or [N·m];
        its magnitude is compared with the break-away force (0 for an IMPACT).
    impact_velocity : float
        The joint's velocity just before the event [m/s]: that of the impact for an IMPACT,
        0 for the stick-slip kinds (they all happen at rest).
    """

    t: float
    joint: str
    kind: EventKind
    position: float
    holding_force: float
    impact_velocity: float = 0.0

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form (``impact_velocity`` only for impacts)."""
        out: dict[str, object] = {
            "t": self.t,
            "joint": self.joint,
            "kind": self.kind.value,
            "position": self.position,
            "holding_force": self.holding_force,
        }
        if self.kind is EventKind.IMPACT:
            out["impact_velocity"] = self.impact_velocity
        return out

    @classmethod
    def from_dict(cls, data: dict[str, object]) -> StickSlipEvent:
        """Inverse of :meth:`to_dict`."""
        return cls(
            t=float(data["t"]),  # type: ignore[arg-type]
            joint=str(data["joint"]),
            kind=EventKind(data["kind"]),
            position=float(data["position"]),  # type: ignore[arg-type]
            holding_force=float(data["holding_force"]),  # type: ignore[arg-type]
            impact_velocity=float(data.get("impact_velocity", 0.0)),  # type: ignore[arg-type]
        )
