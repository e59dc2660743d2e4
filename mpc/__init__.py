"""Model predictive control for rigs with dry friction.

Online OSQP MPC (:class:`OnlineMPC`), explicit MPC (:class:`ExplicitMPC`), a Kalman filter with
an input-disturbance state for offset-free control (:class:`DisturbanceKalmanFilter`), friction
feedforward (:class:`FrictionFeedforward`, :class:`AdaptiveFrictionEstimator`) and the adapter
to the :class:`controllers.Controller` protocol (:class:`MPCController`).
"""

from mpc.condensed import CondensedQP, condense
from mpc.errors import (
    DimensionMismatch,
    InfeasibleConstraints,
    InfeasibleState,
    InfeasibleTarget,
    InvalidParameter,
    MPCError,
    NonFiniteInput,
    NotDetectable,
    NotDiscreteTime,
    NotStabilizable,
    RegionTableError,
)
from mpc.lqr import LQRSolution, solve_lqr
from mpc.online import MPCSolution, OnlineMPC
from mpc.osqp_ import OSQPSettings
from mpc.spec import MPCSpec
from mpc.statistics import FallbackEvent, SolveStatistics
from mpc.status import CommandSource, SolveStatus
from mpc.target import SteadyState, TargetCalculator

__all__ = [
    "CommandSource",
    "CondensedQP",
    "DimensionMismatch",
    "FallbackEvent",
    "InfeasibleConstraints",
    "InfeasibleState",
    "InfeasibleTarget",
    "InvalidParameter",
    "LQRSolution",
    "MPCError",
    "MPCSolution",
    "MPCSpec",
    "NonFiniteInput",
    "NotDetectable",
    "NotDiscreteTime",
    "NotStabilizable",
    "OSQPSettings",
    "OnlineMPC",
    "RegionTableError",
    "SolveStatistics",
    "SolveStatus",
    "SteadyState",
    "TargetCalculator",
    "condense",
    "solve_lqr",
]
