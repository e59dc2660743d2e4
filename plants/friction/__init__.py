"""Friction models: pure functions and small frozen parameter classes.

Kinetic laws with a ``force(v) -> F`` form (for feedforward): Coulomb, viscous, Stribeck (the
MACHA regressor), the LuGre steady state. Stiction (Karnopp), the dynamic LuGre model,
position-periodic cogging and gear backlash complete the set. Forces act *on* the body
(opposing motion) unless a docstring says otherwise.
"""

from plants.friction.backlash import GearBacklash, deadzone, play
from plants.friction.cogging import CoggingForce
from plants.friction.kinetic import CoulombFriction, ViscousFriction, coulomb_force, viscous_force
from plants.friction.lugre import LuGreFriction, LuGreState
from plants.friction.stiction import KarnoppFriction
from plants.friction.stribeck import StribeckFriction, stribeck_regressor

__all__ = [
    "CoggingForce",
    "CoulombFriction",
    "GearBacklash",
    "KarnoppFriction",
    "LuGreFriction",
    "LuGreState",
    "StribeckFriction",
    "ViscousFriction",
    "coulomb_force",
    "deadzone",
    "play",
    "stribeck_regressor",
    "viscous_force",
]
