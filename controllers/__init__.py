"""Control laws behind one protocol: LTI designs, the papers' laws and baselines."""

from controllers.baselines import CoulombCompensation, Dither, PIDController
from controllers.errors import ControllerError, NonFiniteCommand
from controllers.law_errors import ExosystemAmplitudeTooLarge, InvalidParameter
from controllers.lti import LTIController
from controllers.protocol import Controller, check_measurement, checked_command

__all__ = [
    "Controller",
    "ControllerError",
    "CoulombCompensation",
    "Dither",
    "ExosystemAmplitudeTooLarge",
    "InvalidParameter",
    "LTIController",
    "NonFiniteCommand",
    "PIDController",
    "check_measurement",
    "checked_command",
]
