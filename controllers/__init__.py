"""Control laws behind one protocol: LTI designs, the papers' laws and baselines."""

from controllers.baselines import CoulombCompensation, Dither, PIDController
from controllers.errors import ControllerError, NonFiniteCommand
from controllers.law_errors import ExosystemAmplitudeTooLarge, InvalidParameter
from controllers.lqg import LQGDesign, design_lqg
from controllers.lti import LTIController, NonFiniteControllerState
from controllers.macha_adaptive import MachaAdaptive
from controllers.macha_sliding_mode import MachaSlidingMode, VariableRho
from controllers.protocol import Controller, check_measurement, checked_command
from controllers.reference import FilteredStep, FilteredStepSequence
from controllers.state_feedback import (
    LqrDesign,
    LqrStatus,
    StateFeedbackController,
    pendulum_lqr,
)
from controllers.tora_low_level import ArmFrictionCompensation
from controllers.tora_regulator import ToraOutputRegulator

__all__ = [
    "ArmFrictionCompensation",
    "Controller",
    "ControllerError",
    "CoulombCompensation",
    "Dither",
    "ExosystemAmplitudeTooLarge",
    "FilteredStep",
    "FilteredStepSequence",
    "InvalidParameter",
    "LQGDesign",
    "LTIController",
    "LqrDesign",
    "LqrStatus",
    "MachaAdaptive",
    "MachaSlidingMode",
    "NonFiniteCommand",
    "NonFiniteControllerState",
    "PIDController",
    "StateFeedbackController",
    "ToraOutputRegulator",
    "VariableRho",
    "check_measurement",
    "checked_command",
    "design_lqg",
    "pendulum_lqr",
]
