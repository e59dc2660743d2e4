"""Rig models: parameters, nonlinear dynamics, friction models, linearisation and simulation.

The three rigs of the lab papers (``CartPendulum``, ``Macha``, ``Tora``), each with a frozen
parameter dataclass whose fields state their source, exact linearisation to a
``control.StateSpace``, and a fixed-step simulator with exact stick–slip friction.
"""

from plants.errors import (
    InvalidParameter,
    InvalidSignal,
    PlantError,
    SampleTimeMismatch,
    StepperFailure,
    UnknownRig,
)
from plants.macha import Macha, MachaGeometry, MachaParams
from plants.pendulum import CartPendulum, CartPendulumGeometry, CartPendulumParams
from plants.registry import RIGS, get_rig
from plants.rig import Rig
from plants.tora import Tora, ToraGeometry, ToraParams

__all__ = [
    "RIGS",
    "CartPendulum",
    "CartPendulumGeometry",
    "CartPendulumParams",
    "InvalidParameter",
    "InvalidSignal",
    "Macha",
    "MachaGeometry",
    "MachaParams",
    "PlantError",
    "Rig",
    "SampleTimeMismatch",
    "StepperFailure",
    "Tora",
    "ToraGeometry",
    "ToraParams",
    "UnknownRig",
    "get_rig",
]
