"""H∞ output-feedback synthesis by LMIs: optimal level, back-off, rebuild, certificate.

1. Checks: partition, finiteness, ``(A, B2)`` stabilisable and ``(C2, A)`` detectable.
2. Scaling: diagonal state balancing (:mod:`lmi_design.scaling`).
3. Optimal level: one solve of the projected LMIs (:class:`lmi_design.hinf_level.LevelProblem`,
   γ a variable). A solve without a bound on ``X, Y`` is tried first (singular problems need
   large ones), then bounded ones if the backend fails. An inaccurate solve of a regular
   problem is re-solved in coordinates taken from its solution and its LMI slacks (see
   "Why the level is re-centred" below). Each solution's
   ``X, Y`` are re-checked in double precision; the lowest level they prove is
   ``diagnostics.level_proven`` (:mod:`lmi_design.level_check`).
4. Rebuild: the plant's performance output is divided by the optimum (level ≈ 1), the states
   are transformed so that the optimal-level ``X`` and ``Y`` become equal and diagonal
   (:func:`lmi_design.scaling.pair_balancing`: variables of comparable size, which is what
   made every COMPleib problem certify), the level is backed off by ``δ`` and the
   linearised full LMI (:mod:`lmi_design.reconstruct`) is solved
   maximising the coupling margin of ``[[X, I], [I, Y]]`` under a bound on ``X, Y``; the
   controller follows from explicit formulas.  With ``explicit`` (:data:`EXPLICIT_REBUILD`)
   the first :data:`EXPLICIT_RUNGS` back-offs are tried in closed form first: the same margin
   problem on the *projected* LMIs (:mod:`lmi_design.level_margin`: the level's small cones,
   ``X, Y`` only) and the controller from ``X, Y`` by completing the square
   (:mod:`lmi_design.explicit_controller`); the LMI rebuild runs (and is only compiled) when
   that does not certify.  When the level came from a stopped centring solve and its
   re-centring, each back-off first tries the ``X, Y`` on the segment between the two
   solutions at that level (both LMIs and the coupling are affine in ``(X, Y, γ)``, so the
   segment point is feasible there): no margin solve, and the margin problem is compiled only
   if that does not certify (S&P 2.11: one solve and one compile fewer, the same coupling
   margin 0.20 and fastest controller pole 1.7e4 against 1.8e4 rad/s; ``cond(I − XY)`` 4.7e8
   against 5.2e6, the controller's realisation as well scaled).
5. Certificate: ``lft(P, K)`` is closed on the **original** plant, checked for stability and its
   ``‖·‖∞`` recomputed; it must be ``≤ γ(1 + δ)(1 + 1e-3)``.  On failure ``δ`` is widened ×4.

The level and rebuild problems take the plant as cvxpy parameters (DPP) and are compiled once
per shape and solver, kept in :data:`lmi_design.problem_cache.PROBLEM_CACHE` (bounded LRU,
thread-safe): a second synthesis of a plant of the same shape costs parameter updates and
solves only.

Why the level is re-centred
---------------------------
The first ``minimise γ`` solve stalls: Clarabel stops with ``AlmostSolved``
(``OPTIMAL_INACCURATE``, step length 0) at the *same iteration and the same level* for
``tol_feas = tol_gap_abs = tol_gap_rel`` of 1e-8, 1e-10 and 1e-12 (random_plant(10, 1000): 20
iterations, 5.2e-4 above the Riccati optimum, duality gap 1e-7 relative; random_plant(8, 801):
2.0e-4; S&P 2.11: 38 iterations, 2.8e-4), and the strictness margin does not move it either
(1e-6, 1e-8, 0: 5.2e-4, 6.7e-4, 1.1e-3).  Not a tolerance (no ``√tol`` law) and not the margin:
at the optimum the LMIs and the coupling drop rank while ``X, Y`` and the two LMI slacks span
5+ decades, and Clarabel's one-scalar-per-cone equilibration cannot resolve them.  A fixed-γ
margin problem (``max t`` with the LMIs ``⪯ −tI``, ``X, Y`` bounded) in coordinates with
``X_s, Y_s ≈ I`` stalled the same way (``t*`` ≈ −8e-6 at 1e-4 above the optimum, not
monotone), and so did the earlier refinements in those coordinates on some plants (solver
errors).  What converges is a second solve in coordinates where the first solution's ``X, Y``
*and both LMI slacks* are ≈ I (:func:`lmi_design.hinf_level.slack_congruence`, the ``W``
factors of :class:`lmi_design.hinf_level.LevelScaling`), with its margins relative to those
coordinates: Clarabel returns ``OPTIMAL`` in 15–29 iterations, and the level is *proven*
(:mod:`lmi_design.level_check`) within 4.1e-5 of the Riccati optimum on S&P 2.11 and within
7.8e-6 on the benchmark's random plants of order 4–10.  When that solve fails or proves less,
the older rescaled refinements run.  As the first solve only centres the second, it is
stopped after :data:`CENTRING_MAX_ITER` iterations (S&P 2.11 otherwise stalls from iteration 21
to 38; from iteration 25 the re-centred solve proves 4.7e-6 instead of 4.1e-5).

``D22 ≠ 0`` is handled by a loop shift: the design runs on ``D22 = 0`` and
``K = K̃ (I + D22 K̃)⁻¹``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import time
from collections.abc import Callable, Iterator
from typing import Any, NamedTuple, TypeVar

import control
import numpy as np

from lmi_design import _algebra as alg
from lmi_design import bilinear
from lmi_design.assumptions import check_stabilizable, riccati_violations
from lmi_design.certify import CERTIFICATE_RTOL, Certificate, certify_hinf
from lmi_design.errors import (
    AssumptionViolation,
    CertificateFailed,
    InfeasibleLMI,
    SolverFailed,
    solve_failure,
)
from lmi_design.explicit_controller import ExplicitControllerError, explicit_controller
from lmi_design.hinf_level import (
    CANON_BACKEND,
    LevelProblem,
    LevelScaling,
    level_shape,
    slack_congruence,
)
from lmi_design.level_check import proven_level
from lmi_design.level_margin import LevelMarginProblem
from lmi_design.partition import PlantPartition, partition
from lmi_design.problem_cache import PROBLEM_CACHE, ProblemCache
from lmi_design.reconstruct import (
    RebuildProblem,
    RebuildShape,
    build_rebuild_problem,
    controller_from_variables,
)
from lmi_design.regions import LMIRegion
from lmi_design.result import Diagnostics, HinfResult, SynthesisStatus
from lmi_design.scaling import (
    balancing_scaling,
    pair_balancing,
    scale_performance,
    scale_states,
    transform_states,
    usable_pair_balancing,
)
from lmi_design.solvers import SolveStatus, margin_solve_options, solve

_log = logging.getLogger(__name__)

_P = TypeVar("_P")

_LEVEL_BOUNDS: tuple[float | None, ...] = (None, 1e6, 1e4)
"""Bounds on ``X, Y`` tried, in order, for the optimal-level solve."""

_REFINE_PASSES = 2
"""Refinement solves of the optimal level (regular problems), in rescaled coordinates."""

_REFINE_STOP = 2e-5
"""A refinement that lowered the level by less than this (relative) ends the refinements.

A fifth of the 1e-4 the level is asked to reach: after such a small move a further pass moves
it less, by amounts that are the solver's noise (random_plant(10, 1001): the second pass took
it from 1.0e-5 above the Riccati optimum to 1.8e-6 *below*).  Measured on 11 random plants of
order 6–10: 17% less time, the largest gap unchanged, no gap above 1.6e-5 that was not there."""


@dataclasses.dataclass
class _Clock:
    build_s: float = 0.0
    solve_s: float = 0.0
    compiled: int = 0
    reused: int = 0

    def add(self, total_s: float, solve_s: float) -> None:
        self.solve_s += solve_s
        self.build_s += max(total_s - solve_s, 0.0)


@contextlib.contextmanager
def _problem(
    cache: ProblemCache | None, key: tuple, build: Callable[[], _P], clock: _Clock
) -> Iterator[_P]:
    """A problem of shape ``key``, from ``cache`` when given (else built afresh)."""
    if cache is None:
        clock.compiled += 1
        yield build()
        return
    with cache.checkout(key, build) as (problem, hit):
        if hit:
            clock.reused += 1
        else:
            clock.compiled += 1
        yield problem


def _level_solve(
    b: PlantPartition,
    bound: float | None,
    solver: str,
    clock: _Clock,
    cache: ProblemCache | None,
    scaling: LevelScaling | None = None,
    *,
    recentred: float | None = None,
    lmis: list[np.ndarray] | None = None,
    centring: bool = False,
) -> tuple[float, SolveStatus, np.ndarray, np.ndarray]:
    """One optimal-level solve; ``recentred``: a margin relative to ``scaling`` (one of
    :data:`_RECENTRE_STRICTNESS`); ``lmis``, when given, receives ``F_X, F_Y`` of the solution.
    ``centring``: a first solve that only centres the next one, stopped after
    :data:`CENTRING_MAX_ITER` iterations (Clarabel); a stopped solve returns its iterate with
    status ``ITERATION_LIMIT``.

    An ``OPTIMAL_INACCURATE`` first solve is expected (see the module doc, "Why the level is
    re-centred") and is logged at INFO here; what the synthesis keeps is logged by the caller.
    """
    t0 = time.perf_counter()
    shape = level_shape(b, bounded=bound is not None)
    with _problem(
        cache, ("hinf-level", shape, solver.upper()), lambda: LevelProblem(shape), clock
    ) as lp:
        if recentred is not None:
            lp.assign(b, bound=bound, scaling=scaling, strictness=recentred, scaled_strictness=True)
        else:
            lp.assign(b, bound=bound, scaling=scaling)
        options: dict[str, Any] = _centring_options(solver) if centring else {}
        report = solve(lp.problem, solver, quiet=True, canon_backend=CANON_BACKEND, **options)
        clock.add(time.perf_counter() - t0, report.solve_time_s)
        stopped = report.status is SolveStatus.ITERATION_LIMIT and lp.gamma.value is not None
        if options and stopped:
            _log.info("centring level solve stopped after %d iterations", CENTRING_MAX_ITER)
        elif not report.status.has_solution:
            _log.info("optimal-level solve with bound %s: %s", bound, report.raw_status)
            return np.inf, report.status, np.empty((0, 0)), np.empty((0, 0))
        level, X, Y = lp.solution()
        if lmis is not None:
            lmis.extend(lp.lmi_values())
    return level, report.status, X, Y


CENTRING_MAX_ITER: int | None = 25
"""Interior-point iterations after which the first level solve of a regular problem stops
(Clarabel; ``None``: no cap).  That solve only sets the coordinates of the re-centred one, and
where it does not converge it stalls: S&P 2.11 spends iterations 21–38 with the duality gap
between 1e-5 and 4e-4 before ``AlmostSolved``.  The iterates do not depend on the tolerances,
so a solve that converges (SGC7: 21 iterations, random plants of order 4–8: 13–20) or stalls
(random order 6–10: 20–24) within the cap is unchanged; S&P 2.11 stops at 25 and its re-centred
solve, started from there, proves a level 4.7e-6 above the Riccati optimum (4.1e-5 from
iteration 38), in 25 + 33 + 25 iterations with the rebuild instead of 38 + 29 + 23.  A stopped solve whose re-centring proves nothing is solved again without the
cap before the rescaled refinements."""


def _centring_options(solver: str) -> dict[str, int]:
    """Options of the first (centring) level solve: the iteration cap, for Clarabel only."""
    if CENTRING_MAX_ITER is None or solver.upper() != "CLARABEL":
        return {}
    return {"max_iter": CENTRING_MAX_ITER}


_RECENTRE_STRICTNESS = (1e-7, 1e-6)
"""Margins ``ε`` of the re-centred solve, relative to the first solution's slack (``F_s ⪯ −εI``
with ``W``ᵀ(−F)``W ≈ I``; coupling ``⪰ εI`` with ``X_s, Y_s ≈ I``), the second tried only when
the first proves nothing.  1e-7, measured on random_plant (10, 1000), (10, 1001), (10, 0),
(8, 801), (6, 601) and S&P 2.11: proven levels 7.8e-6, 5e-7, 7e-7, 2.2e-6, 4.5e-7, 4.1e-5 above
the Riccati optimum (1e-6: 7.3e-5, ..., 4.1e-4 on S&P 2.11; the plain margin ``F ⪯ −εI`` of the
first solve: no proof on random_plant(10, 1000)).  The ZOH sample of random_plant(10, 1000)
(dt = 0.1 s) at 1e-7 comes out with ``λ_max(F) ≈ −9e-8`` for ``‖F‖ ≈ 8e5``, below the proof's
relative margin; at 1e-6 it proves 4.3e-5."""


def _recentred_scaling(
    X: np.ndarray, Y: np.ndarray, lmis: list[np.ndarray], k_x: int, k_y: int
) -> LevelScaling | None:
    """Coordinates where the first solution's ``X, Y`` and both LMI slacks are ≈ ``I``."""
    base = _refinement_scaling(X, Y, k_x, k_y, 0.5)
    if base is None or len(lmis) != 2:
        return None
    W_X, W_Y = (slack_congruence(F) for F in lmis)
    if not (np.all(np.isfinite(W_X)) and np.all(np.isfinite(W_Y))):
        return None
    return LevelScaling(base.T_X, base.T_Y, W_X, W_Y)


_REFINE_POWERS = (0.5, 0.0)
"""Exponents ``p`` of the refinement coordinates tried in turn (:func:`_refinement_scaling`)."""


def _refinement_scaling(
    X: np.ndarray, Y: np.ndarray, k_x: int, k_y: int, power: float
) -> LevelScaling | None:
    """Coordinates ``X = T Σ^p X_s Σ^p Tᵀ``, ``Y = T⁻ᵀ Σ^p Y_s Σ^p T⁻¹`` from the pair balancing
    ``T`` of the solution ``X, Y`` (``p = 1/2``: ``X_s = Y_s = I``; ``p = 0``: ``X_s = Y_s = Σ``)."""
    T = _variable_balancing(X, Y)
    if T is None:
        return None
    _, sigma = pair_balancing(X, Y)
    root = (sigma**power)[None, :]
    return LevelScaling(T * root, np.linalg.inv(T).T * root, np.eye(k_x), np.eye(k_y))


@dataclasses.dataclass(frozen=True)
class _Segment:
    """Two solutions of the projected LMIs (coordinates of the balanced plant) with the levels
    they prove: the stopped centring iterate (interior: a fair coupling margin, a level
    ``level_interior`` above the optimum) and the re-centred optimum (``level_optimum``).

    Both LMIs and the coupling are affine in ``(X, Y, γ)`` jointly, so every point of the segment
    between them is strictly feasible at the interpolated level: the ``X, Y`` of the closed-form
    rebuild at a backed-off level between the two, without the margin solve
    (:func:`_segment_point`)."""

    level_interior: float
    X_interior: np.ndarray
    Y_interior: np.ndarray
    level_optimum: float
    X_optimum: np.ndarray
    Y_optimum: np.ndarray


@dataclasses.dataclass(frozen=True)
class _Level:
    """Outcome of the optimal-level solves: the kept solution (``X, Y`` in the coordinates of
    the balanced plant), the refinements that lowered it, the lowest level any of the
    solves proves (:func:`lmi_design.level_check.proven_level`; ``inf`` if none) and, when the
    level came from a stopped centring solve and its re-centring, the :class:`_Segment`
    between the two.  ``proof``: the ``X, Y`` (same coordinates) that prove ``proven``, which
    need not be the kept ones (the re-centred solve proves the level, the rebuild is balanced
    on the first solution)."""

    level: float
    status: SolveStatus
    X: np.ndarray
    Y: np.ndarray
    refinements: int
    proven: float
    segment: _Segment | None = None
    proof: tuple[np.ndarray, np.ndarray] | None = None


def _optimal_level(
    bs: PlantPartition, solver: str, clock: _Clock, cache: ProblemCache | None, *, refine: bool
) -> _Level:
    """Optimal level with its ``X, Y`` (coordinates of ``bs``) and the refinements kept.

    The first solve that succeeds (bounds of :data:`_LEVEL_BOUNDS` in turn), when it is only
    ``OPTIMAL_INACCURATE`` (a converged solve is kept as it is), is refined by up to
    :data:`_REFINE_PASSES` solves of the same LMIs in the coordinates where the previous
    ``X, Y`` are the identity (:func:`_refinement_scaling`); the lowest level is kept (all are
    solutions of the same problem, the scaling only changes what the solver resolves). On
    random plants with rank-one ``B1``, ``C1`` the optimal ``X, Y`` span several decades, and a
    solve on these coordinates reaches the optimum where the first stalls at ~1e-3 (measured
    on the benchmark's plants of order 4–14: worst first solve 1.2e-3 above the Riccati
    optimum, after two passes 1e-4).  Only for regular problems (``refine``): for singular
    ones the optimum is an infimum, and a level closer to it made the rebuild need a back-off
    up to 100× wider (COMPleib DIS4, HE1).
    """
    status = SolveStatus.SOLVER_ERROR
    lmis: list[np.ndarray] = []
    for bound in _LEVEL_BOUNDS:
        lmis.clear()
        level, status, X, Y = _level_solve(
            bs, bound, solver, clock, cache, lmis=lmis, centring=refine
        )
        stopped = status is SolveStatus.ITERATION_LIMIT and X.size > 0
        if status.has_solution or stopped:
            break
    else:
        raise solve_failure(None, status.value, solver, "H∞ optimal-level solve")
    kept = 0
    if not refine or status is SolveStatus.OPTIMAL:
        proven = proven_level(bs, level, X, Y)
        return _kept(_Level(level, status, X, Y, kept, proven, proof=(X, Y)))
    first_proof: list[float] = []  # the first solution's proof, computed when first needed

    def first_proven() -> float:
        if not first_proof:
            first_proof.append(proven_level(bs, level, X, Y))
        return first_proof[0]

    shape = level_shape(bs, bounded=bound is not None)
    k_x, k_y = shape.k_x + shape.m1, shape.k_y + shape.p1
    # Re-centred solve: X, Y and both LMI slacks of the first solution become ≈ I, where the
    # first solve stalled (AlmostSolved) with X, Y and the slacks over 5+ decades.
    scaling = _recentred_scaling(X, Y, lmis, k_x, k_y)
    for eps in _RECENTRE_STRICTNESS if scaling is not None else ():
        level2, status2, X2, Y2 = _level_solve(
            bs, bound, solver, clock, cache, scaling, recentred=eps
        )
        proven2 = proven_level(bs, level2, X2, Y2) if status2.has_solution else np.inf
        # A proof ≤ the first solver level beats the first proof (which is ≥ that level).
        if proven2 <= level or proven2 < first_proven():
            # The rebuild is balanced on the first solution's X, Y: the re-centred one reaches
            # the optimum with X, Y ~30x larger (random_plant(10, 1000): eigenvalues to 3e5),
            # and rebuilding on it needed a back-off 4x wider (1.2e-3, not certified to 1e-3).
            segment = None
            if stopped and np.isfinite(first_proven()) and first_proven() > proven2:
                segment = _Segment(first_proven(), X, Y, proven2, X2, Y2)
            return _kept(_Level(level2, status2, X, Y, 1, proven2, segment, (X2, Y2)))
        _log.info("re-centred level solve (ε = %g): %s, proven %s", eps, status2, proven2)
        if np.isfinite(proven2):
            break  # a proof, only not a better one: a wider margin would not help
    if stopped:
        # The re-centring did not do it: the first solve again without the iteration cap, as
        # the start of the rescaled refinements.
        level, status, X, Y = _level_solve(bs, bound, solver, clock, cache)
        if not status.has_solution:
            raise solve_failure(None, status.value, solver, "H∞ optimal-level solve")
        first_proof.clear()
        if status is SolveStatus.OPTIMAL:
            return _kept(_Level(level, status, X, Y, kept, first_proven(), proof=(X, Y)))
    proven = first_proven()
    proof = (X, Y)
    powers = list(_REFINE_POWERS)
    for _ in range(_REFINE_PASSES):
        # Full normalisation (p = 1/2) resolves the most; where the solver fails on it (S&P
        # 2.11 as mixsyn builds it) the milder balanced coordinates (p = 0) still help, and
        # the failing one is not tried again on the next pass.
        for power in list(powers):
            scaling = _refinement_scaling(X, Y, k_x, k_y, power)
            if scaling is None:
                break
            level2, status2, X2, Y2 = _level_solve(bs, bound, solver, clock, cache, scaling)
            if status2.has_solution:
                proven2 = proven_level(bs, level2, X2, Y2)
                if proven2 < proven:
                    proven, proof = proven2, (X2, Y2)
                break
            if len(powers) > 1:
                powers.remove(power)
        if scaling is None or not (status2.has_solution and level2 < level):
            break
        improvement = 1.0 - level2 / level
        level, status, X, Y, kept = level2, status2, X2, Y2, kept + 1
        if improvement < _REFINE_STOP:
            break
    return _kept(_Level(level, status, X, Y, kept, proven, proof=proof))


class OptimalLevel(NamedTuple):
    """The optimal H∞ level of a plant by LMIs (:func:`optimal_level`).

    Attributes
    ----------
    level : float
        The solver's optimal level (not a bound: an inaccurate solve can put it below the
        optimum).
    status : SolveStatus
        Status of the level solve kept.
    proven : float
        The lowest level its ``X, Y`` satisfy the projected LMIs at, re-checked in double
        precision (:func:`lmi_design.level_check.proven_level`): an upper bound on the optimum;
        ``inf`` when nothing is proven.
    X, Y : ndarray, shape (n, n)
        The LMI solution that proves ``proven`` (re-checked in the balanced coordinates of
        :func:`lmi_design.scaling.balancing_scaling`, where the margins are meaningful),
        returned in the coordinates of the plant passed in.
    """

    level: float
    status: SolveStatus
    proven: float
    X: np.ndarray
    Y: np.ndarray


def optimal_level(
    b: PlantPartition, solver: str = "CLARABEL", cache: ProblemCache | None = PROBLEM_CACHE
) -> OptimalLevel:
    """The optimal H∞ level of ``b`` by the synthesis' own level solves, without a controller.

    The same steps as :func:`hinfsyn_lmi`'s step 3 (``D22`` dropped, states balanced, the
    re-centred solve on regular plants), so its ``proven`` level is the one a design would
    report as ``diagnostics.level_proven``.

    Parameters
    ----------
    b : PlantPartition
        The partitioned plant (:func:`lmi_design.partition.partition`).
    solver : str
        Conic backend.
    cache : ProblemCache or None
        Where compiled problems are kept (default: the process-wide one).

    Raises
    ------
    InfeasibleLMI, SolverFailed
        The level solves returned no solution (a verdict / a failure).

    Examples
    --------
    >>> import control
    >>> from lmi_design.partition import partition
    >>> P = control.ss([[-1.0]], [[1.0, 1.0]], [[1.0], [0.0], [1.0]],
    ...                [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    >>> found = optimal_level(partition(P, 1, 1))
    >>> found.level <= found.proven < 1.0  # the Riccati optimum is 0.5
    True
    """
    b0 = dataclasses.replace(b, D22=np.zeros_like(b.D22))
    t = balancing_scaling(b0)
    bs = scale_states(b0, t)
    regular = not tuple(riccati_violations(bs))
    found = _optimal_level(bs, solver, _Clock(), cache, refine=regular)
    Xs, Ys = found.proof if found.proof is not None else (found.X, found.Y)
    # x = S x̃ with S = diag(t): X = S X̃ Sᵀ, Y = S⁻ᵀ Ỹ S⁻¹.
    X = t[:, None] * Xs * t[None, :]
    Y = Ys / t[:, None] / t[None, :]
    return OptimalLevel(float(found.level), found.status, float(found.proven), X, Y)


def _kept(found: _Level) -> _Level:
    """``found``, logging a warning when the kept level solve is not a converged one."""
    if found.status is SolveStatus.OPTIMAL_INACCURATE:
        _log.warning(
            "optimal level from an OPTIMAL_INACCURATE solve (proven level %.6g, solver %.6g)",
            found.proven, found.level,
        )  # fmt: skip
    return found


def _variable_balancing(X: np.ndarray, Y: np.ndarray) -> np.ndarray | None:
    """The balancing similarity of the pair, or ``None`` if it is not usable (X, Y not SPD)."""
    balanced = usable_pair_balancing(X, Y)
    if balanced is None:
        return None
    T, sigma = balanced
    _log.info("variable balancing: σ in [%.3g, %.3g]", sigma.min(), sigma.max())
    return T


MAX_BACKOFF = 0.1
"""Largest first relative back-off ``δ`` accepted (``backoff``), and the largest at which a
certified design of a regular optimal synthesis is still labelled optimal: one certified only
at a wider back-off of the ladder is labelled :attr:`SynthesisStatus.SUBOPTIMAL` (its level is
more than 10% above the optimum; singular designs keep ``SUBOPTIMAL_SINGULAR``)."""


def check_backoff(backoff: float | None) -> None:
    """Refuse a ``backoff`` outside ``(0, MAX_BACKOFF]`` (``None``: the default) by ValueError."""
    if backoff is None:
        return
    if not (isinstance(backoff, int | float) and np.isfinite(backoff)):
        raise ValueError(f"backoff: expected a finite relative back-off; got {backoff!r}")
    if not 0 < backoff <= MAX_BACKOFF:
        raise ValueError(
            f"backoff: expected a relative back-off in (0, {MAX_BACKOFF}] (an optimal design "
            f"stays near the optimum; pass gamma= for a suboptimal level); got {backoff!r}"
        )


def hinfsyn_lmi(
    P: control.StateSpace,
    nmeas: int,
    ncon: int,
    *,
    gamma: float | None = None,
    solver: str = "CLARABEL",
    backoff: float = 3e-4,
    max_retries: int = 6,
    balance_variables: bool = True,
    cache: ProblemCache | None = PROBLEM_CACHE,
    pole_region: LMIRegion | None = None,
    explicit: bool | None = None,
) -> HinfResult:
    """H∞ synthesis by LMIs (see the module doc for the steps); use :func:`lmi_design.hinfsyn`.

    Parameters
    ----------
    P : control.StateSpace
        Generalized plant, continuous or discrete.
    nmeas, ncon : int
        Numbers of measurements (last outputs) and controls (last inputs).
    gamma : float, optional
        Requested level (suboptimal design); ``None`` for the optimum. The optimum is computed
        first (a level below it raises :class:`InfeasibleLMI` with both numbers); the rebuild
        then rebuilds the controller at the requested level (all of its slack; smaller back-offs
        from the optimum only if that fails) and certifies it against the requested level. ``gamma_lmi`` of the result is the optimum.
    solver : str
        Conic backend.
    backoff : float
        First relative back-off ``δ`` from the optimal level, in ``(0,`` :data:`MAX_BACKOFF` ``]``
        (a requested level is tried first).
    max_retries : int
        Number of widenings of ``δ`` (×4 each, after one extra ×2 rung) before
        :class:`CertificateFailed`.
    balance_variables : bool
        Before the rebuild, apply the state similarity that makes the optimal-level ``X`` and
        ``Y`` equal and diagonal (:func:`lmi_design.scaling.pair_balancing`), so the rebuild
        SDP has variables of comparable size.
    cache : ProblemCache or None
        Where compiled problems are kept between syntheses (default: the process-wide
        :data:`lmi_design.problem_cache.PROBLEM_CACHE`); ``None`` builds and compiles every
        problem afresh (same answers to solver tolerance, slower).
    pole_region : LMIRegion, optional
        Closed-loop pole region (:mod:`lmi_design.regions`, e.g. ``disk(0, r)`` to keep the
        poles, and in practice the controller's, below a sampling rate's Nyquist frequency)
        imposed in the rebuild with the H∞ Lyapunov matrix (conservative: it may need a wider
        back-off); the certificate then also checks every closed-loop pole is in the region.
    explicit : bool, optional
        Try the closed-form rebuild first (:data:`EXPLICIT_REBUILD` when ``None``): a margin
        re-solve of the projected LMIs and the explicit controller
        (:mod:`lmi_design.explicit_controller`), optimal designs (``gamma=None``) of regular
        problems without a pole region only (see :data:`EXPLICIT_REBUILD` for why not a
        requested level); the LMI rebuild runs when it does not certify.

    Raises
    ------
    PartitionError, NonFiniteData, NotStabilizable
        Bad plant.
    InfeasibleLMI
        The requested ``gamma`` is below the optimum (or the backend proved the LMIs
        infeasible).
    SolverFailed
        The optimal-level solve failed without a verdict (nothing proven; try
        ``method="riccati"`` or another solver).
    CertificateFailed
        No rebuilt controller passed the closed-loop certificate.
    """
    if gamma is not None and not (np.isfinite(gamma) and gamma > 0):
        raise ValueError(f"gamma: expected a finite level > 0 or None; got {gamma!r}")
    check_backoff(backoff)
    b = partition(P, nmeas, ncon)
    check_stabilizable(b)
    violations = tuple(riccati_violations(b))
    b0 = dataclasses.replace(b, D22=np.zeros_like(b.D22))
    t = balancing_scaling(b0)
    bs = scale_states(b0, t)
    clock = _Clock()
    if cache is not None and not isinstance(cache, ProblemCache):
        raise ValueError(f"cache: expected a ProblemCache or None; got {type(cache).__name__}")
    if pole_region is not None and not isinstance(pole_region, LMIRegion):
        raise ValueError(
            f"pole_region: expected an LMIRegion or None; got {type(pole_region).__name__}"
        )
    store = cache

    S = np.diag(t)  # x = S x̃ from the original to the rebuild coordinates
    try:
        found = _optimal_level(bs, solver, clock, store, refine=not violations)
    except SolverFailed:
        if not b.is_discrete or pole_region is not None:
            raise
        _log.info("discrete level solve failed: designing on the plant's bilinear image")
        return _via_bilinear(
            P, nmeas, ncon, gamma=gamma, solver=solver, backoff=backoff,
            max_retries=max_retries, balance_variables=balance_variables, cache=cache,
            explicit=explicit,
        )  # fmt: skip
    level, X1, Y1 = found.level, found.X, found.Y
    if gamma is not None and level > gamma:
        raise InfeasibleLMI(float(gamma), "infeasible", solver, optimal_level=level)
    # Relative back-offs from the optimum. A requested level is a suboptimal design: rebuild at
    # that level first, using all the slack it gives (near the optimum the controller's poles
    # run off to infinity: a barely backed-off rebuild can put them far above any sampling
    # rate), and fall back to smaller back-offs only if that rebuild fails to certify.
    # One ×2 rung before the ×4 ladder: a level within ~1e-5 of the optimum (the re-centred
    # solve) leaves some plants uncertifiable at δ = 3e-4 (random_plant(10, 1000)), and ×4 would
    # land at 1.2e-3, past the 1e-3 a certified optimal design should stay within.
    deltas = [backoff * 4.0**k for k in range(max_retries + 1)]
    deltas = sorted({*deltas, 2.0 * backoff})
    if gamma is not None:
        cap = float(gamma) / level - 1.0
        deltas = [cap, *sorted((d for d in deltas if d < cap), reverse=True)]
    bp = scale_performance(bs, level)
    # In the performance-scaled plant the level-one variables are level·X1 and Y1/level.
    T = _variable_balancing(level * X1, Y1 / level) if balance_variables else None
    if T is not None:
        bp = transform_states(bp, T)
        S = S @ T

    def to_rebuild(X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``X, Y`` of ``bs`` in the rebuild coordinates (performance-scaled, balanced)."""
        if T is None:
            return level * X, Y / level
        return np.linalg.solve(T, np.linalg.solve(T, level * X).T), T.T @ (Y / level) @ T

    Xb, Yb = to_rebuild(X1, Y1)
    size = max(np.linalg.eigvalsh((Xb + Xb.T) / 2)[-1], np.linalg.eigvalsh((Yb + Yb.T) / 2)[-1])
    bound = 10.0 * size

    # A bound too tight for the backed-off level shows as a failed certificate at every δ: the
    # whole ladder is repeated once with a looser bound.
    ladder = [(f, d) for f in _BOUND_FACTORS for d in deltas]
    shape = RebuildShape.of(bp, pole_region)
    key = ("hinf-rebuild", shape, solver.upper())
    if explicit is None:
        explicit = EXPLICIT_REBUILD
    if explicit and gamma is None and not violations and pole_region is None:
        found_explicit = _explicit_ladder(
            P,
            b,
            bp,
            ladder[:EXPLICIT_RUNGS],
            bound,
            solver,
            clock,
            S,
            found,
            store,
            to_rebuild,
        )
        if found_explicit is not None:
            return found_explicit
    with _problem(store, key, lambda: build_rebuild_problem(shape), clock) as rebuild:
        t0 = time.perf_counter()
        rebuild.assign(bp, bound=bound)
        clock.add(time.perf_counter() - t0, 0.0)
        result = _rebuild_ladder(
            P, b, bp, rebuild, ladder, bound, gamma, violations, solver, clock, S, found,
        )  # fmt: skip
    if isinstance(result, HinfResult):
        return result
    last_norm, attempts = result
    raise CertificateFailed(
        level * (1.0 + deltas[-1]) * (1 + CERTIFICATE_RTOL), last_norm, attempts
    )


def _via_bilinear(P: control.StateSpace, nmeas: int, ncon: int, **options: Any) -> HinfResult:
    """The discrete design of ``P`` done on its bilinear (Tustin) image.

    Used when the discrete level LMIs fail in the solver: with a fast sample time the plant's
    ``A ≈ I`` (pendulum combined design at 2 ms: poles at ``z = 1`` and ``0.99994``) and the
    discrete LMIs carry their information in differences ``O(dt)`` of ``O(1)`` terms, which
    Clarabel does not resolve (solver_error at every bound).  The bilinear map preserves the
    H∞ norm of every closed loop and maps controllers one to one (:mod:`lmi_design.bilinear`),
    so the image's optimum is the discrete optimum and its controller, mapped back, reaches the
    same level; the controller is certified again on the discrete plant.  ``X, Y`` of the
    result are the image's (continuous LMIs, states scaled as below);
    ``diagnostics.via_bilinear`` is True.
    """
    dt = float(P.dt)
    A, B, C, D = (np.asarray(m, dtype=float) for m in (P.A, P.B, P.C, P.D))
    try:
        Ac, Bc, Cc, Dc = bilinear.to_continuous(A, B, C, D, dt)
    except AssumptionViolation as exc:
        raise SolverFailed(
            None, "solver_error", str(options["solver"]).upper(), "H∞ optimal-level solve",
            f"its bilinear image does not exist ({exc}); try method='riccati' or another solver",
        ) from exc  # fmt: skip
    # The map's B_c ≈ √(T/2)·B and C_c ≈ C/√(2T) for a sampled plant (A ≈ I + T·A_s): the
    # state scaling x_c = x/√c (c = 2/T) undoes this lopsidedness and leaves the image close to
    # the sampled continuous plant (the transfer matrix is unchanged).  Pendulum combined
    # design at 2 ms: without it the level solve is OPTIMAL_INACCURATE and proves 3.2e-3 above
    # the Riccati optimum (certified 4.6e-3); with it it is as well posed as the continuous plant.
    root_c = np.sqrt(2.0 / dt)
    Pc = control.ss(Ac, Bc * root_c, Cc / root_c, Dc)
    res = hinfsyn_lmi(Pc, nmeas, ncon, **options)
    Kd = bilinear.statespace_to_discrete(res.K, dt)
    gamma = options.get("gamma")
    target = res.gamma_lmi * (1.0 + res.diagnostics.backoff) if gamma is None else float(gamma)
    cert = certify_hinf(P, Kd, target)
    if not cert.passed:
        raise CertificateFailed(target * (1 + CERTIFICATE_RTOL), cert.norm, 1)
    return dataclasses.replace(
        res,
        K=Kd,
        gamma=float(cert.norm),
        closed_loop=cert.closed_loop,
        diagnostics=dataclasses.replace(res.diagnostics, via_bilinear=True),
    )


def _rebuild_ladder(
    P: control.StateSpace,
    b: PlantPartition,
    bp: PlantPartition,
    rebuild: RebuildProblem,
    ladder: list[tuple[float, float]],
    bound: float,
    gamma: float | None,
    violations: tuple[str, ...],
    solver: str,
    clock: _Clock,
    S: np.ndarray,
    found: _Level,
) -> HinfResult | tuple[float, int]:
    """Rebuild and certify along ``ladder`` (bound factor, δ); the first certified result, or
    ``(last norm, attempts)`` when none certifies. ``found`` is the optimal level solve."""
    level = found.level
    last_norm, attempts = np.inf, 0
    for attempt, (factor, delta) in enumerate(ladder):
        attempts = attempt + 1
        rebuild.bound.value = bound * factor
        rebuild.gamma.value = 1.0 + delta
        t0 = time.perf_counter()
        # quiet: a failed rung is logged here (INFO) and the ladder's outcome is what counts
        # (a result, or CertificateFailed for the caller to report).
        report = solve(rebuild.problem, solver, quiet=True, **margin_solve_options(solver))
        clock.add(time.perf_counter() - t0, report.solve_time_s)
        margin = float(alg.value(rebuild.margin))
        if not report.status.has_solution or not margin > 0:
            # Every rung is tried: on the singular pendulum tracking plant a smaller back-off
            # of the same bound solves where the full-slack rung failed in the solver (skipping
            # them moved the weight search's design 13 % below θ* and its sampled controller
            # let the pendulum fall).
            _log.info("rebuild at δ = %.2e: %s, margin %s", delta, report.raw_status, margin)
            continue
        values = rebuild.solution(bp)
        cm = controller_from_variables(bp, values)
        K = alg.loop_shift(control.ss(cm.AK, cm.BK, cm.CK, cm.DK, b.dt), b.D22)
        # A requested level is what the controller must meet; otherwise the backed-off one.
        cert = certify_hinf(P, K, level * (1.0 + delta) if gamma is None else float(gamma))
        last_norm = cert.norm
        _log.info(
            "δ = %.2e: stable %s, ‖T‖∞/γ_lmi − 1 = %.3e, cond(I − XY) = %.2e",
            delta, cert.stable, cert.norm / level - 1.0, cm.cond_I_minus_XY,
        )  # fmt: skip
        if not cert.passed:
            continue
        region = rebuild.shape.region
        if region is not None:
            outside = [z for z in np.linalg.eigvals(cert.closed_loop.A) if not region.contains(z)]
            if outside:
                _log.info(
                    "δ = %.2e: %d closed-loop poles outside %s", delta, len(outside), region.name
                )
                continue
        return _result(
            K, cert, values, cm.cond_I_minus_XY, margin, delta, attempt, gamma, violations,
            solver, clock, S, found,
        )  # fmt: skip
    return last_norm, attempts


def _result(
    K: control.StateSpace,
    cert: Certificate,
    values: dict[str, np.ndarray],
    cond: float,
    margin: float,
    delta: float,
    attempt: int,
    gamma: float | None,
    violations: tuple[str, ...],
    solver: str,
    clock: _Clock,
    S: np.ndarray,
    found: _Level,
    rebuild: str = "lmi",
) -> HinfResult:
    """The :class:`HinfResult` of a certified rebuild (``values``: its ``X, Y`` in the
    rebuild coordinates; ``found``: the optimal level solve)."""
    level = found.level
    if gamma is not None or (delta > MAX_BACKOFF and not violations):
        # A regular design certified only far from the optimum is not an optimal one; a
        # singular one says so by SUBOPTIMAL_SINGULAR (its optimum is an infimum, wide
        # back-offs are usual: COMPleib NN3).
        status = SynthesisStatus.SUBOPTIMAL
    elif found.status is SolveStatus.OPTIMAL_INACCURATE:
        status = SynthesisStatus.OPTIMAL_INACCURATE
    elif violations:
        status = SynthesisStatus.SUBOPTIMAL_SINGULAR
    else:
        status = SynthesisStatus.OPTIMAL
    # Back to the original plant: the performance scaling z' = z/level maps a closed-loop
    # Lyapunov matrix 𝒳' to level·𝒳' (so X = X'/level, Y = level·Y'), and the state
    # similarity x = S x̃ maps X̃ to S X̃ Sᵀ and Ỹ to S⁻ᵀ Ỹ S⁻¹.
    S_inv = np.linalg.inv(S)
    X = S @ values["X"] @ S.T / level
    Y = S_inv.T @ values["Y"] @ S_inv * level
    return HinfResult(
        K=K,
        gamma=float(cert.norm),
        gamma_lmi=float(level),
        closed_loop=cert.closed_loop,
        status=status,
        method="lmi",
        X=X,
        Y=Y,
        solver=solver.upper(),
        build_time_s=clock.build_s,
        solve_time_s=clock.solve_s,
        diagnostics=Diagnostics(
            backoff=delta,
            certification_retries=attempt,
            cond_rebuild=cond,
            coupling_margin=margin,
            solver_status=found.status.value,
            assumptions_violated=violations,
            problems_compiled=clock.compiled,
            problems_reused=clock.reused,
            level_refinements=found.refinements,
            level_proven=found.proven,
            rebuild=rebuild,
        ),
    )


EXPLICIT_REBUILD: bool = True
"""Default of ``hinfsyn_lmi(explicit=...)``: try the closed-form rebuild first.

Measured (``frictionlab bench hinf --discrete --rebuild lmi|explicit``, orders 4–10, 2 seeds,
SGC7 and S&P 2.11, continuous and ZOH): certified on all 30 plants either way (all 30 in closed
form), the same back-offs except one (ZOH rand4-1: δ 6e-4 instead of 3e-4, certified 5.2e-4
above the optimum instead of 2.1e-4), fastest controller poles per plant 0.67–1.15× the LMI
rebuild's (discrete: largest ``|z|`` 1.0–1.12×), warm designs as fast
continuous (ratio to SLICOT within noise) and 1.6–3.6× faster discrete at order 6–10 (order 10:
4.7× SB10DD instead of 14.7×); cold S&P 2.11 ~40% less (no rebuild compile).
A requested level (``gamma=``, a suboptimal design) keeps the LMI rebuild: with the slack of
the pendulum paper's combined design at γ = 1 the closed form's central ``Ĉ, B̂`` put a
controller pole at 3.1e3 rad/s where the LMI rebuild's is ≈ 413 (above the 2 ms loop's
Nyquist frequency, which the reproduction flags)."""


EXPLICIT_RUNGS = 2
"""Back-offs of the ladder tried by the closed-form rebuild before the LMI rebuild takes over
(the first two: ``3e-4``, ``6e-4`` by default).  Where the closed form needs more (discrete
random order 10: certified only at δ ≥ 5e-3) the LMI rebuild certifies closer to the optimum."""


EXPLICIT_MARGIN_MAX_ITER = 40
"""Iteration cap of the margin re-solve of the closed-form rebuild (Clarabel).  Its ``X, Y``
need only be feasible with a fair coupling margin, not optimal (the controller is certified on
the closed loop): S&P 2.11 otherwise polishes ``t`` for 107 iterations."""


def _explicit_margin_options(solver: str) -> dict[str, Any]:
    """Options of the closed-form rebuild's margin solve: the rebuild's, plus the cap."""
    options: dict[str, Any] = margin_solve_options(solver)
    if solver.upper() == "CLARABEL":
        options["max_iter"] = EXPLICIT_MARGIN_MAX_ITER
    return options


_BOUND_FACTORS = (1.0, 1e3)
"""Factors on the rebuild's bound on ``X, Y`` (10× the balanced optimal-level ones): the
back-off ladder is run with the first, then repeated with the second when nothing certifies."""


def _segment_point(
    found: _Level,
    delta: float,
    bound: float,
    to_rebuild: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray] | None:
    """``X, Y`` (rebuild coordinates) at level ``found.level·(1 + δ)`` on ``found.segment``,
    or ``None`` when there is no segment, the level is not inside it or the point exceeds
    ``bound``.  The caller passes the looser bound of the ladder (:data:`_BOUND_FACTORS`): the
    re-centred optimum is large along the directions where the optimum drops rank (S&P 2.11:
    ``λ_max(Y) ≈ 2e7`` against 5e3 for the centring iterate), yet its segment point at
    ``δ = 3e-4`` gives a controller as well conditioned as the margin solve's (fastest pole
    1.7e4 against 1.8e4 rad/s), and the certificate decides anyway."""
    seg = found.segment
    if seg is None:
        return None
    target = found.level * (1.0 + delta)
    if not seg.level_optimum < target:
        return None
    weight = 1.0  # on the interior iterate
    if seg.level_interior > target:
        weight = (target - seg.level_optimum) / (seg.level_interior - seg.level_optimum)
    X = weight * seg.X_interior + (1.0 - weight) * seg.X_optimum
    Y = weight * seg.Y_interior + (1.0 - weight) * seg.Y_optimum
    Xb, Yb = to_rebuild((X + X.T) / 2, (Y + Y.T) / 2)
    Xb, Yb = (Xb + Xb.T) / 2, (Yb + Yb.T) / 2
    if max(np.linalg.eigvalsh(Xb)[-1], np.linalg.eigvalsh(Yb)[-1]) > bound:
        return None
    return Xb, Yb


def _coupling_margin(X: np.ndarray, Y: np.ndarray) -> float:
    """``λ_min([[X, I], [I, Y]])``."""
    n = X.shape[0]
    return float(np.linalg.eigvalsh(np.block([[X, np.eye(n)], [np.eye(n), Y]]))[0])


def _explicit_ladder(
    P: control.StateSpace,
    b: PlantPartition,
    bp: PlantPartition,
    ladder: list[tuple[float, float]],
    bound: float,
    solver: str,
    clock: _Clock,
    S: np.ndarray,
    found: _Level,
    cache: ProblemCache | None,
    to_rebuild: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
) -> HinfResult | None:
    """The closed-form rebuild along ``ladder``: for each (bound factor, δ) the explicit
    controller from ``X, Y`` at ``1 + δ``, first from the point of ``found.segment`` at that
    level (:func:`_segment_point`; no solve), then from the margin re-solve of the projected
    LMIs (:class:`lmi_design.level_margin.LevelMarginProblem`, checked out and compiled only
    when needed); the first certified result, ``None`` when none certifies.  Optimal designs
    only (no requested level): ``found`` is the optimal level solve."""
    shape = level_shape(bp, bounded=True)
    key = ("hinf-level-margin", shape, solver.upper())
    with contextlib.ExitStack() as stack:
        margin_problem: list[LevelMarginProblem] = []
        for attempt, (factor, delta) in enumerate(ladder):
            t0 = time.perf_counter()
            point = _segment_point(found, delta, bound * max(_BOUND_FACTORS), to_rebuild)
            clock.add(time.perf_counter() - t0, 0.0)
            if point is not None:
                Xm, Ym = point
                result = _explicit_attempt(
                    P, b, bp, Xm, Ym, _coupling_margin(Xm, Ym), delta, attempt, solver, clock,
                    S, found, "segment",
                )  # fmt: skip
                if result is not None:
                    return result
            if not margin_problem:
                margin_problem.append(
                    stack.enter_context(
                        _problem(cache, key, lambda: LevelMarginProblem(shape), clock)
                    )
                )
            mp = margin_problem[0]
            t0 = time.perf_counter()
            mp.assign(bp, gamma=1.0 + delta, bound=bound * factor)
            report = solve(
                mp.problem,
                solver,
                quiet=True,
                canon_backend=CANON_BACKEND,
                **_explicit_margin_options(solver),
            )
            clock.add(time.perf_counter() - t0, report.solve_time_s)
            stopped = report.status is SolveStatus.ITERATION_LIMIT and mp.margin.value is not None
            if not (report.status.has_solution or stopped):
                _log.info("explicit rebuild at δ = %.2e: margin solve %s", delta, report.raw_status)
                continue
            margin, Xm, Ym = mp.solution()
            result = _explicit_attempt(
                P, b, bp, Xm, Ym, margin, delta, attempt, solver, clock, S, found, "margin solve"
            )  # fmt: skip
            if result is not None:
                return result
    return None


def _explicit_attempt(
    P: control.StateSpace,
    b: PlantPartition,
    bp: PlantPartition,
    Xm: np.ndarray,
    Ym: np.ndarray,
    margin: float,
    delta: float,
    attempt: int,
    solver: str,
    clock: _Clock,
    S: np.ndarray,
    found: _Level,
    source: str,
) -> HinfResult | None:
    """The closed-form controller from ``Xm, Ym`` (rebuild coordinates) at ``1 + δ``, certified
    on the original plant; its result, or ``None`` when it does not exist or certify."""
    level = found.level
    try:
        cm = explicit_controller(bp, Xm, Ym, 1.0 + delta)
    except ExplicitControllerError as exc:
        _log.info("explicit rebuild (%s) at δ = %.2e: %s", source, delta, exc)
        return None
    if not all(np.all(np.isfinite(M)) for M in (cm.AK, cm.BK, cm.CK, cm.DK)):
        return None
    K = alg.loop_shift(control.ss(cm.AK, cm.BK, cm.CK, cm.DK, b.dt), b.D22)
    cert = certify_hinf(P, K, level * (1.0 + delta))
    _log.info(
        "explicit (%s) δ = %.2e: stable %s, ‖T‖∞/γ_lmi − 1 = %.3e, cond(I − XY) = %.2e",
        source, delta, cert.stable, cert.norm / level - 1.0, cm.cond_I_minus_XY,
    )  # fmt: skip
    if not cert.passed:
        return None
    return _result(
        K, cert, {"X": Xm, "Y": Ym}, cm.cond_I_minus_XY, margin, delta, attempt,
        None, (), solver, clock, S, found, "explicit",
    )  # fmt: skip
