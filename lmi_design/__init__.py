"""H∞/H2 synthesis and analysis: generalized plants, LMIs, the Riccati reference."""

from lmi_design.certify import Certificate, certify_h2, certify_hinf
from lmi_design.discretize import DiscretizationError, discretize_controller
from lmi_design.errors import (
    AssumptionViolation,
    CertificateFailed,
    InfeasibleLMI,
    LmiDesignError,
    NonFiniteData,
    NotStabilizable,
    PartitionError,
    RegionError,
    RiccatiInfeasible,
    SolverFailed,
    SolverUnavailable,
)
from lmi_design.h2 import h2syn
from lmi_design.hinf_lmi import HinfFeasibilityProblem, build_hinf_feasibility
from lmi_design.mixed import MixedResult, mixed_h2_hinf
from lmi_design.norms import HinfNorm, h2norm, hinfnorm, sigma
from lmi_design.partition import PlantPartition, partition
from lmi_design.problem_cache import PROBLEM_CACHE, ProblemCache
from lmi_design.regions import LMIRegion, conic_sector, disk, half_plane
from lmi_design.result import Diagnostics, H2Result, HinfResult, SynthesisStatus
from lmi_design.search import (
    NoCertifiedDesign,
    NoFeasibleParameter,
    ParameterNotAffine,
    SearchPath,
    SearchStatus,
    SearchStep,
    WeightSearchError,
    WeightSearchResult,
    largest_weight_parameter,
)
from lmi_design.solvers import SolveStatus, available_solvers
from lmi_design.standard_plant import (
    ExogenousInput,
    GeneralizedPlant,
    Injection,
    MixsynResult,
    PerformanceOutput,
    augw,
    build_generalized_plant,
    mixsyn,
)
from lmi_design.state_feedback import (
    StateFeedbackResult,
    hinfsyn_state_feedback,
    mixed_state_feedback,
)
from lmi_design.synthesis import hinfsyn
from lmi_design.weights import constant_weight, first_order_weight, makeweight, reference_weight

__all__ = [
    "PROBLEM_CACHE",
    "AssumptionViolation",
    "Certificate",
    "CertificateFailed",
    "Diagnostics",
    "DiscretizationError",
    "ExogenousInput",
    "GeneralizedPlant",
    "H2Result",
    "HinfFeasibilityProblem",
    "HinfNorm",
    "HinfResult",
    "InfeasibleLMI",
    "Injection",
    "LMIRegion",
    "LmiDesignError",
    "MixedResult",
    "MixsynResult",
    "NoCertifiedDesign",
    "NoFeasibleParameter",
    "NonFiniteData",
    "NotStabilizable",
    "ParameterNotAffine",
    "PartitionError",
    "PerformanceOutput",
    "PlantPartition",
    "ProblemCache",
    "RegionError",
    "RiccatiInfeasible",
    "SearchPath",
    "SearchStatus",
    "SearchStep",
    "SolveStatus",
    "SolverFailed",
    "SolverUnavailable",
    "StateFeedbackResult",
    "SynthesisStatus",
    "WeightSearchError",
    "WeightSearchResult",
    "augw",
    "available_solvers",
    "build_generalized_plant",
    "build_hinf_feasibility",
    "certify_h2",
    "certify_hinf",
    "conic_sector",
    "constant_weight",
    "discretize_controller",
    "disk",
    "first_order_weight",
    "h2norm",
    "h2syn",
    "half_plane",
    "hinfnorm",
    "hinfsyn",
    "hinfsyn_state_feedback",
    "largest_weight_parameter",
    "makeweight",
    "mixed_h2_hinf",
    "mixed_state_feedback",
    "mixsyn",
    "partition",
    "reference_weight",
    "sigma",
]
