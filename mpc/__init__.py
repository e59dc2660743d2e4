"""Model predictive control for rigs with dry friction.

Online OSQP MPC (:class:`OnlineMPC`), explicit MPC (:class:`ExplicitMPC`), a Kalman filter with
an input-disturbance state for offset-free control (:class:`DisturbanceKalmanFilter`), friction
feedforward (:class:`FrictionFeedforward`, :class:`AdaptiveFrictionEstimator`) and the adapter
to the :class:`controllers.Controller` protocol (:class:`MPCController`).
"""

from mpc.adaptive import AdaptiveFrictionEstimator, EstimateHistory
from mpc.breakaway import BreakawayIntegrator
from mpc.condensed import CondensedQP, condense
from mpc.controller import MPCController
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
from mpc.explicit import ExplicitMPC, ExplicitSolution
from mpc.friction_ff import Dither, FrictionFeedforward
from mpc.lqr import LQRSolution, solve_lqr
from mpc.mpqp import CriticalRegion, ExplorationStatus, Partition, explore
from mpc.observer import DisturbanceKalmanFilter, StateEstimate
from mpc.online import MPCSolution, OnlineMPC, choose_formulation
from mpc.osqp_ import OSQPSettings
from mpc.point_location import RegionTable
from mpc.region_grid import RegionGrid
from mpc.spec import MPCSpec
from mpc.statistics import FallbackEvent, SolveStatistics
from mpc.status import CommandSource, SolveStatus
from mpc.target import SteadyState, TargetCalculator

__all__ = [
    "AdaptiveFrictionEstimator",
    "BreakawayIntegrator",
    "CommandSource",
    "CondensedQP",
    "CriticalRegion",
    "DimensionMismatch",
    "DisturbanceKalmanFilter",
    "Dither",
    "EstimateHistory",
    "ExplicitMPC",
    "ExplicitSolution",
    "ExplorationStatus",
    "FallbackEvent",
    "FrictionFeedforward",
    "InfeasibleConstraints",
    "InfeasibleState",
    "InfeasibleTarget",
    "InvalidParameter",
    "LQRSolution",
    "MPCController",
    "MPCError",
    "MPCSolution",
    "MPCSpec",
    "NonFiniteInput",
    "NotDetectable",
    "NotDiscreteTime",
    "NotStabilizable",
    "OSQPSettings",
    "OnlineMPC",
    "Partition",
    "RegionGrid",
    "RegionTable",
    "RegionTableError",
    "SolveStatistics",
    "SolveStatus",
    "StateEstimate",
    "SteadyState",
    "TargetCalculator",
    "choose_formulation",
    "condense",
    "explore",
    "solve_lqr",
]
