"""Rig models: parameters, nonlinear dynamics, friction models, linearisation and simulation.

The three rigs of the lab papers (``CartPendulum``, ``Macha``, ``Tora``), each with a frozen
parameter dataclass whose fields state their source, exact linearisation to a
``control.StateSpace``, and a fixed-step simulator with exact stick–slip friction.

>>> import numpy as np, plants
>>> rig = plants.get_rig("pendulum")
>>> sys = rig.linearize(np.zeros(4), [0.0])          # inputs: u [V], then F_d [N]
>>> traj = plants.simulate(rig, plants.OpenLoop([0.0], 0.01), 0.5, x0=[np.pi, 0, 0, 0.1])
>>> [e.kind.value for e in traj.events]               # the sliding cart stops and sticks
['stick']
"""

from plants import friction
from plants.batch import BatchTrajectory, simulate_batch
from plants.closed_loop import simulate
from plants.errors import (
    InvalidParameter,
    InvalidSignal,
    PlantError,
    SampleTimeMismatch,
    StepperFailure,
    UnknownRig,
)
from plants.events import EventKind, StickSlipEvent
from plants.linear_law import LinearLaw
from plants.macha import Macha, MachaGeometry, MachaParams
from plants.open_loop import OpenLoop
from plants.pendulum import CartPendulum, CartPendulumGeometry, CartPendulumParams
from plants.pendulum_params_batch import CartPendulumParamsBatch
from plants.registry import RIGS, get_rig
from plants.rig import Rig
from plants.sensors import (
    SensorChannel,
    SensorLags,
    SensorSuite,
    default_sensors,
    ideal_sensors,
)
from plants.simulation import RigSimulation
from plants.tora import Tora, ToraGeometry, ToraParams
from plants.trajectory import Trajectory

__all__ = [
    "RIGS",
    "BatchTrajectory",
    "CartPendulum",
    "CartPendulumGeometry",
    "CartPendulumParams",
    "CartPendulumParamsBatch",
    "EventKind",
    "InvalidParameter",
    "InvalidSignal",
    "LinearLaw",
    "Macha",
    "MachaGeometry",
    "MachaParams",
    "OpenLoop",
    "PlantError",
    "Rig",
    "RigSimulation",
    "SampleTimeMismatch",
    "SensorChannel",
    "SensorLags",
    "SensorSuite",
    "StepperFailure",
    "StickSlipEvent",
    "Tora",
    "ToraGeometry",
    "ToraParams",
    "Trajectory",
    "UnknownRig",
    "default_sensors",
    "friction",
    "get_rig",
    "ideal_sensors",
    "simulate",
    "simulate_batch",
]
