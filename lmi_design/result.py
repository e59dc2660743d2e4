"""Result types of the H∞ / H2 syntheses: frozen dataclasses with a status enum."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import control
import numpy as np


class SynthesisStatus(enum.Enum):
    """How a synthesis ended (every returned controller has passed the certificate)."""

    OPTIMAL = "optimal"
    """Regular problem: the level is the optimum up to the (reported) back-off."""
    SUBOPTIMAL = "suboptimal"
    """A level was requested and met, or a regular optimal design certified only at a back-off
    wider than :data:`lmi_design.lmi_synthesis.MAX_BACKOFF` (10%) from the optimum."""
    SUBOPTIMAL_SINGULAR = "suboptimal_singular"
    """Singular problem (D12/D21 rank-deficient or imaginary-axis zeros): the optimum is an
    infimum that no controller attains; the certified level is the best reached near it."""
    OPTIMAL_INACCURATE = "optimal_inaccurate"
    """The solver reported an inaccurate optimum; the controller was still certified."""


@dataclass(frozen=True)
class Diagnostics:
    """Numerical diagnostics of a synthesis.

    Attributes
    ----------
    backoff : float
        Relative back-off from ``gamma_lmi`` at which the certified controller was rebuilt.
    certification_retries : int
        Back-off levels tried before one passed (0: the first did).
    cond_rebuild : float
        Condition number of the factor inverted by the reconstruction (``I − XY`` for the LMI
        path, ``I − γ⁻²Y∞X∞`` for the Riccati path).
    coupling_margin : float
        Smallest eigenvalue of ``[[X, I], [I, Y]]`` (scaled plant) of the rebuild solve.
    solver_status : str
        Mapped status of the optimal-level solve.
    assumptions_violated : tuple of str
        Riccati assumptions that fail for this plant (empty for a regular problem).
    problems_compiled, problems_reused : int
        LMI path: cvxpy problems built (and compiled) for this synthesis, and problems taken
        from :data:`lmi_design.problem_cache.PROBLEM_CACHE` instead (0 for Riccati).
    level_refinements : int
        LMI path: refinement solves of the optimal level that lowered it.
    level_proven : float
        LMI path: the lowest level that the ``X, Y`` of one of the optimal-level solves satisfy
        the projected LMIs at, re-checked in double precision
        (:func:`lmi_design.level_check.proven_level`): an upper bound on the optimum from the
        LMI solution alone, unlike ``gamma_lmi`` (the solver's level, which an inaccurate solve
        can put below the optimum); ``inf`` when no solve proves a level within 1% of its own,
        ``nan`` on the Riccati path.
    rebuild : str
        LMI path: how the certified controller was rebuilt, ``"lmi"`` (the linearised
        closed-loop LMI, :mod:`lmi_design.reconstruct`) or ``"explicit"`` (the closed form of
        :mod:`lmi_design.explicit_controller` from ``X, Y`` at the backed-off level: either the
        point on the segment between the stopped centring solve and the re-centred one, when
        the level came from those two (no solve), or a margin re-solve of the projected LMIs).
    via_bilinear : bool
        LMI path, discrete plants: True when the discrete level LMIs failed in the solver and
        the design ran on the plant's bilinear image (same H∞ norms; the controller mapped back
        and certified on the discrete plant; ``X, Y`` are the image's).
    """

    backoff: float
    certification_retries: int
    cond_rebuild: float
    coupling_margin: float
    solver_status: str
    assumptions_violated: tuple[str, ...]
    problems_compiled: int = 0
    problems_reused: int = 0
    level_refinements: int = 0
    level_proven: float = float("nan")
    rebuild: str = "lmi"
    via_bilinear: bool = False


@dataclass(frozen=True)
class HinfResult:
    """A certified H∞ controller.

    Attributes
    ----------
    K : control.StateSpace
        Controller, ``u = K y`` (python-control's convention); closed loop ``P.lft(K)``.
    gamma : float
        Certified level: the recomputed ``‖lft(P, K)‖∞`` of the returned controller.
    gamma_lmi : float
        The optimal (or requested) level reached by the LMI / γ-iteration.
    closed_loop : control.StateSpace
        ``lft(P, K)``, from ``w`` to ``z``.
    status : SynthesisStatus
    method : str
        ``"lmi"`` or ``"riccati"``.
    X, Y : ndarray, shape (n, n)
        LMI path: variables certifying level ``gamma_lmi·(1 + diagnostics.backoff)`` for the
        original plant (they satisfy the projected LMIs of :mod:`lmi_design.hinf_lmi` and the
        coupling condition). Riccati path: ``X∞, Y∞`` of the normalised plant.
    solver : str
        Backend (``"scipy"`` for Riccati).
    build_time_s, solve_time_s : float
        Problem build + cvxpy compile (or, for a cached problem, parameter update) time and
        backend time, summed over all solves [s] (Riccati: 0 and total).
    diagnostics : Diagnostics
    """

    K: control.StateSpace
    gamma: float
    gamma_lmi: float
    closed_loop: control.StateSpace
    status: SynthesisStatus
    method: str
    X: np.ndarray
    Y: np.ndarray
    solver: str
    build_time_s: float
    solve_time_s: float
    diagnostics: Diagnostics


@dataclass(frozen=True)
class H2Result:
    """A certified H2 controller.

    Attributes
    ----------
    K : control.StateSpace
        Controller, ``u = K y``.
    h2 : float
        Recomputed ``‖lft(P, K)‖₂`` of the returned controller.
    h2_lmi : float
        Optimal value reached by the LMI (``sqrt`` of the trace bound) or the Riccati formula.
    closed_loop : control.StateSpace
    status : SynthesisStatus
    method : str
    solver : str
    build_time_s, solve_time_s : float
    """

    K: control.StateSpace
    h2: float
    h2_lmi: float
    closed_loop: control.StateSpace
    status: SynthesisStatus
    method: str
    solver: str
    build_time_s: float
    solve_time_s: float
