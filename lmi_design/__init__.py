"""H∞/H2 synthesis and analysis: generalized plants, LMIs, the Riccati reference."""

from lmi_design.certify import Certificate, certify_h2, certify_hinf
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
from lmi_design.norms import HinfNorm, h2norm, hinfnorm, sigma
from lmi_design.partition import PlantPartition, partition
from lmi_design.result import Diagnostics, H2Result, HinfResult, SynthesisStatus
from lmi_design.solvers import SolveStatus, available_solvers
from lmi_design.synthesis import hinfsyn

__all__ = [
    "AssumptionViolation",
    "Certificate",
    "CertificateFailed",
    "Diagnostics",
    "H2Result",
    "HinfFeasibilityProblem",
    "HinfNorm",
    "HinfResult",
    "InfeasibleLMI",
    "LmiDesignError",
    "NonFiniteData",
    "NotStabilizable",
    "PartitionError",
    "PlantPartition",
    "RegionError",
    "SolveStatus",
    "SolverUnavailable",
    "SynthesisStatus",
    "available_solvers",
    "build_hinf_feasibility",
    "certify_h2",
    "certify_hinf",
    "h2norm",
    "hinfnorm",
    "hinfsyn",
    "partition",
    "sigma",
]
