"""Control laws behind one protocol: LTI designs, the papers' laws and baselines."""

from controllers.errors import ControllerError, NonFiniteCommand
from controllers.lti import LTIController
from controllers.protocol import Controller, check_measurement, checked_command

__all__ = [
    "Controller",
    "ControllerError",
    "LTIController",
    "NonFiniteCommand",
    "check_measurement",
    "checked_command",
]
