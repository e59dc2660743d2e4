"""H∞/H2 synthesis and analysis: generalized plants, LMIs, the Riccati reference."""

from lmi_design.errors import (
    AssumptionViolation,
    CertificateFailed,
    InfeasibleLMI,
    LmiDesignError,
    NonFiniteData,
    NotStabilizable,
    PartitionError,
    RegionError,
    SolverUnavailable,
)
from lmi_design.hinf_lmi import HinfFeasibilityProblem, build_hinf_feasibility
from lmi_design.partition import PlantPartition, partition
from lmi_design.solvers import SolveStatus, available_solvers

__all__ = [
    "AssumptionViolation",
    "CertificateFailed",
    "HinfFeasibilityProblem",
    "InfeasibleLMI",
    "LmiDesignError",
    "NonFiniteData",
    "NotStabilizable",
    "PartitionError",
    "PlantPartition",
    "RegionError",
    "SolveStatus",
    "SolverUnavailable",
    "available_solvers",
    "build_hinf_feasibility",
    "partition",
]
