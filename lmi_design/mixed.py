"""Mixed H2/H∞ output feedback with regional pole placement (Scherer, Gahinet & Chilali 1997).

Two generalized plants share the dynamics, the control and the measurement (``A, B2, C2,
D22``) and differ in their exogenous input and performance output: ``P∞: w∞ → z∞`` carries
the H∞ specification ``‖T∞‖∞ < γ``, ``P₂: w₂ → z₂`` the H2 objective.  One full-order
controller ``u = K y`` and **one** closed-loop Lyapunov matrix ``𝒳`` serve every
specification (SGC's relaxation, which makes the problem convex): with the linearising change
of variables of :mod:`lmi_design.reconstruct` (``𝐏 = Πᵀ𝒳Π``, ``𝐀 = Πᵀ𝒳𝒜Π``, ...), the
conditions are

- H∞ on ``P∞``: the transformed bounded-real-lemma matrix
  (:func:`lmi_design.reconstruct.hinf_matrix`) ``≺ 0``, continuous or discrete;
- H2 on ``P₂``: the LMIs of :mod:`lmi_design.h2` with ``trace W`` minimised;
- poles in each LMI region ``{z : L + Mz + Mᵀz̄ ≺ 0}`` (Chilali & Gahinet 1996):
  ``L ⊗ 𝐏 + M ⊗ 𝐀 + Mᵀ ⊗ 𝐀ᵀ ≺ 0`` (the congruence ``I ⊗ Π`` of
  ``L ⊗ 𝒳 + M ⊗ 𝒳𝒜 + Mᵀ ⊗ (𝒳𝒜)ᵀ``; regions are symmetric about the real axis, so this is the
  condition on ``eig 𝒜``).  Regions are sets of the plane the plant's time domain lives in
  (``s`` for continuous plants, ``z`` for discrete ones).

The common ``𝒳`` makes ``sqrt(trace W)`` an upper bound of the H2 cost that can exceed the best
cost of controllers meeting the H∞ bound; it is exact without the H∞ and region constraints.
As in :func:`lmi_design.h2syn`, one solve gives the optimum ``ν*`` of the relaxation, the
controller is rebuilt at ``trace W ≤ ν*(1 + δ)`` maximising the coupling margin, and it is
**certified**: the closed loops are recomputed, their poles checked against every region and
``‖T∞‖∞ ≤ γ(1 + 1e-3)``, ``‖T₂‖₂ ≤ sqrt(ν*(1 + δ))·(1 + 1e-3)``.  Without an H2 plant, ``γ`` is
minimised subject to the regions.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass
from typing import Any

import control
import cvxpy as cp
import numpy as np

from lmi_design import _algebra as alg
from lmi_design.assumptions import check_stabilizable
from lmi_design.certify import CERTIFICATE_RTOL
from lmi_design.errors import CertificateFailed, InfeasibleLMI, LmiDesignError, PartitionError
from lmi_design.h2 import _h2_constraints, h2syn_riccati
from lmi_design.norms import h2norm, hinfnorm, is_stable
from lmi_design.partition import PlantPartition, partition
from lmi_design.reconstruct import (
    LinearisedVariables,
    closed_loop_blocks,
    controller_from_variables,
    hinf_matrix,
)
from lmi_design.regions import LMIRegion
from lmi_design.result import SynthesisStatus
from lmi_design.scaling import (
    balancing_scaling,
    scale_performance,
    scale_states,
    transform_states,
    usable_pair_balancing,
)
from lmi_design.solvers import STRICTNESS, SolveStatus, solve

_log = logging.getLogger(__name__)

_MIXED_HAT_PENALTY = 1e-6
"""Weight of ``‖(Â, B̂, Ĉ, D̂)‖`` against the margin in the mixed rebuild (scaled plants).

Kept at the value it was validated with (the 16 random two-channel plants); the H∞ rebuild's
own weight (:data:`lmi_design.reconstruct._HAT_PENALTY`) is smaller because there it outweighed
the margin near the optimum."""

_FIRST_BOUNDS: tuple[float | None, ...] = (None, 1e6, 1e4)
"""Bounds on ``X, Y`` tried, in order, for the optimum of the relaxation (scaled plant)."""

_SCALE_ATTEMPTS = 4
"""Solves of the relaxation spent on finding a scaling of ``z₂`` with ``trace W`` of order one."""


@dataclass(frozen=True)
class MixedResult:
    """A certified mixed H2/H∞ output-feedback controller with pole placement.

    Attributes
    ----------
    K : control.StateSpace
        Controller ``u = K y`` (same sample time as the plants).
    gamma : float
        Recomputed ``‖lft(P∞, K)‖∞`` (``nan`` without an H∞ plant).
    gamma_bound : float
        The H∞ bound imposed (requested ``gamma``), or the optimum reached when ``γ`` was
        minimised.
    h2 : float
        Recomputed ``‖lft(P₂, K)‖₂`` (``nan`` without an H2 plant).
    h2_bound : float
        ``sqrt(trace W)`` of the rebuilt solution: the certified bound on ``h2``.
    h2_lmi : float
        ``sqrt(ν*)``: the optimum of the common-Lyapunov relaxation (before the back-off).
    poles : ndarray, shape (n_cl,)
        Closed-loop eigenvalues (``s`` or ``z``), each inside every region.
    regions : tuple of LMIRegion
    closed_loop_hinf, closed_loop_h2 : control.StateSpace or None
        ``lft(P∞, K)`` and ``lft(P₂, K)``.
    status : SynthesisStatus
    solver : str
    backoff : float
        Relative back-off ``δ`` of ``trace W`` (or of ``γ``) at which ``K`` was rebuilt.
    build_time_s, solve_time_s : float
        cvxpy build/compile time and backend time over all solves [s].
    """

    K: control.StateSpace
    gamma: float
    gamma_bound: float
    h2: float
    h2_bound: float
    h2_lmi: float
    poles: np.ndarray
    regions: tuple[LMIRegion, ...]
    closed_loop_hinf: control.StateSpace | None
    closed_loop_h2: control.StateSpace | None
    status: SynthesisStatus
    solver: str
    backoff: float
    build_time_s: float
    solve_time_s: float


@dataclass
class _Plants:
    """The two plants (either may be absent) in the scaled coordinates of the solve."""

    hinf: PlantPartition | None
    h2: PlantPartition | None

    @property
    def ref(self) -> PlantPartition:
        ref = self.hinf if self.hinf is not None else self.h2
        assert ref is not None
        return ref


def _check_plants(
    hinf_plant: control.StateSpace | None,
    h2_plant: control.StateSpace | None,
    nmeas: int,
    ncon: int,
) -> tuple[PlantPartition | None, PlantPartition | None]:
    if hinf_plant is None and h2_plant is None:
        raise PartitionError("hinf_plant/h2_plant", "at least one generalized plant", None)
    bi = partition(hinf_plant, nmeas, ncon) if hinf_plant is not None else None
    b2 = partition(h2_plant, nmeas, ncon) if h2_plant is not None else None
    if bi is not None and b2 is not None:
        for name in ("A", "B2", "C2", "D22"):
            if not np.array_equal(getattr(bi, name), getattr(b2, name)):
                raise PartitionError(
                    "h2_plant",
                    f"the same {name} as hinf_plant (one loop, two channels)",
                    "different",
                )
        if bi.dt != b2.dt:
            raise PartitionError("h2_plant", f"sample time {bi.dt} as hinf_plant", b2.dt)
    return bi, b2


def _constraints(
    plants: _Plants,
    v: LinearisedVariables,
    W: cp.Variable | None,
    level: Any,
    regions: tuple[LMIRegion, ...],
    strictness: float,
) -> list:
    ref = plants.ref
    P, A, _, _, _ = closed_loop_blocks(ref, v)
    n2 = 2 * ref.n
    cons = [alg.sym(P) >> max(strictness, STRICTNESS) * np.eye(n2)]
    if plants.hinf is not None:
        M = hinf_matrix(plants.hinf, v, level)
        cons.append(M << -strictness * np.eye(M.shape[0]))
    if plants.h2 is not None:
        assert W is not None
        cons += _h2_constraints(plants.h2, v, W, strictness=strictness)
    for region in regions:
        R = region.lmi(P, A)
        cons.append(R << -strictness * np.eye(R.shape[0]))
    return cons


def mixed_h2_hinf(
    nmeas: int,
    ncon: int,
    *,
    h2_plant: control.StateSpace | None = None,
    hinf_plant: control.StateSpace | None = None,
    gamma: float | None = None,
    regions: tuple[LMIRegion, ...] = (),
    solver: str = "CLARABEL",
    backoff: float = 1e-4,
    max_retries: int = 5,
) -> MixedResult:
    """Minimise the H2 bound of ``h2_plant`` s.t. ``‖T∞‖∞ < gamma`` and poles in ``regions``.

    Parameters
    ----------
    nmeas, ncon : int
        Numbers of measurements (last outputs) and controls (last inputs) of both plants.
    h2_plant : control.StateSpace, optional
        ``(w₂, u) → (z₂, y)``: the H2 objective.  Without it, ``γ`` is minimised.
    hinf_plant : control.StateSpace, optional
        ``(w∞, u) → (z∞, y)`` with the same ``A, B2, C2, D22`` (and sample time).
    gamma : float, optional
        H∞ bound on ``hinf_plant``; required with both plants, not allowed without
        ``hinf_plant``.
    regions : tuple of LMIRegion
        Pole regions (:func:`lmi_design.half_plane`, :func:`lmi_design.disk`,
        :func:`lmi_design.conic_sector`).
    solver : str
        Conic backend.
    backoff : float
        First relative back-off of the objective for the rebuild (widened ×4 on failure).
    max_retries : int
        Number of widenings before :class:`CertificateFailed`.

    Returns
    -------
    MixedResult

    Raises
    ------
    PartitionError
        No plant, plants that do not share ``A, B2, C2, D22``, a missing or spurious ``gamma``.
    NotStabilizable
        ``(A, B2)`` not stabilisable or ``(C2, A)`` not detectable.
    InfeasibleLMI
        The bound, the regions and the H2 finiteness cannot be met together.
    CertificateFailed
        No rebuilt controller passed the closed-loop checks.

    Examples
    --------
    >>> from lmi_design.reference_plants import sgc_example7
    >>> from lmi_design.regions import half_plane
    >>> r = mixed_h2_hinf(1, 1, h2_plant=sgc_example7("h2"), hinf_plant=sgc_example7("hinf"),
    ...                   gamma=15.0, regions=(half_plane(0.5),))
    >>> bool(r.gamma <= 15.0 * (1 + 1e-3) and r.poles.real.max() < -0.5 and r.h2 > 7.748)
    True
    """
    bi, b2 = _check_plants(hinf_plant, h2_plant, nmeas, ncon)
    if b2 is not None and bi is not None and gamma is None:
        raise PartitionError("gamma", "an H∞ bound for the mixed problem", None)
    if bi is None and gamma is not None:
        raise PartitionError("gamma", "None without hinf_plant", gamma)
    if gamma is not None and not (np.isfinite(gamma) and gamma > 0):
        raise PartitionError("gamma", "a finite H∞ bound > 0", gamma)
    if not all(isinstance(r, LMIRegion) for r in regions):
        raise PartitionError("regions", "a tuple of LMIRegion", regions)
    ref = bi if bi is not None else b2
    assert ref is not None
    check_stabilizable(ref)
    discrete = ref.is_discrete

    # One state scaling for both plants (balanced on their union); D22 by a loop shift
    # afterwards. The H∞ output is divided by γ: of the scalings of 𝒳 that are equivalent for
    # the H∞ LMI alone, this is the one whose w-term 𝒳ℬℬᵀ𝒳 matches the H2 Lyapunov inequality
    # (measured on SGC Example 7, relaxation optimum at γ = 100: 7.809 against 24.18 for the
    # unscaled "−γI" form, which also failed to solve for γ ≤ 30). The H2 output is divided
    # by an estimate of its cost so that trace W is of order one (near the H∞ optimum the
    # unscaled solve failed: ν ≈ 24 at γ = 10).
    union = dataclasses.replace(
        ref,
        B1=np.hstack([b.B1 for b in (bi, b2) if b is not None]),
        C1=np.vstack([b.C1 for b in (bi, b2) if b is not None]),
    )
    t = balancing_scaling(union)

    def prepare(b: PlantPartition | None, level: float | None) -> PlantPartition | None:
        if b is None:
            return None
        bs = scale_states(dataclasses.replace(b, D22=np.zeros_like(b.D22)), t)
        return scale_performance(bs, level) if level is not None else bs

    clock = [0.0, 0.0]  # build, solve [s]
    scale = _initial_h2_scale(h2_plant, nmeas, ncon)
    found: tuple[float, _Plants, _Relaxation] | None = None
    last_status = "not solved"
    for _ in range(_SCALE_ATTEMPTS):
        plants = _Plants(prepare(bi, gamma), prepare(b2, scale))
        relaxation = _solve_relaxation(plants, regions, discrete, solver, clock)
        if not relaxation.status.has_solution:
            last_status = f"{relaxation.raw_status} (z2 scaled by 1/{scale:g})"
            if b2 is None or found is not None:
                break
            scale *= 10.0
            continue
        found = (scale, plants, relaxation)
        nu = float(np.sqrt(max(relaxation.optimum, 0.0)))
        if b2 is None or 1.0 / 3.0 <= nu <= 3.0:
            break
        scale *= max(nu, 1e-6)
    if found is None:
        raise InfeasibleLMI(gamma, last_status, solver)
    scale, plants, relaxation = found
    optimum = relaxation.optimum
    _log.info("mixed relaxation optimum %.9g (H2 scale %.3g)", optimum, scale)
    if b2 is None and gamma is not None and optimum > 1.0:
        # H∞ only at a requested level: the H∞ output was divided by γ, so the optimum is the
        # ratio γ_min/γ; above 1 the regions (or the plant) need a larger level than asked.
        raise InfeasibleLMI(
            float(gamma),
            f"{relaxation.raw_status} (optimal level above the requested gamma)",
            solver,
            optimal_level=float(gamma) * optimum,
            proven_infeasible=relaxation.status is SolveStatus.OPTIMAL,
        )
    n = ref.n
    size = 10.0 * max(relaxation.size, 1.0)
    # Variable balancing (as the H∞ rebuild does): the state similarity making the relaxation's
    # X and Y equal and diagonal, so the rebuild SDP has variables of comparable size. The
    # controller u = K y does not depend on the state coordinates of the plant.
    T = _pair_balancing(relaxation)
    if T is not None:
        plants = _Plants(
            transform_states(plants.hinf, T) if plants.hinf is not None else None,
            transform_states(plants.h2, T) if plants.h2 is not None else None,
        )
        Ti = np.linalg.inv(T)
        assert relaxation.X is not None and relaxation.Y is not None
        Xb, Yb = Ti @ relaxation.X @ Ti.T, T.T @ relaxation.Y @ T
        size = 10.0 * max(
            np.linalg.eigvalsh((Xb + Xb.T) / 2)[-1], np.linalg.eigvalsh((Yb + Yb.T) / 2)[-1], 1.0
        )

    # Rebuild at a backed-off objective, maximising the coupling margin under a bound.
    v2 = LinearisedVariables.create(n, ref.m2, ref.p2)
    W2 = cp.Variable((b2.p1, b2.p1), symmetric=True, name="W") if b2 is not None else None
    cap = cp.Parameter(pos=True, name="cap")
    margin = cp.Variable(name="margin")
    level2: Any = cap if b2 is None else 1.0
    coupling = cp.bmat([[v2.X, np.eye(n)], [np.eye(n), v2.Y]])
    bound = cp.Parameter(pos=True, name="bound")
    cons = [
        *_constraints(plants, v2, W2, level2, regions, STRICTNESS),
        coupling >> margin * np.eye(2 * n),
        v2.X << bound * np.eye(n),
        v2.Y << bound * np.eye(n),
    ]
    if W2 is not None:
        cons.append(cp.trace(W2) <= cap)
    # A tiny penalty on the controller variables keeps the problem and its dual bounded (as
    # in lmi_design.reconstruct): without it the rebuild stalled (solver_error at every
    # back-off) on 3 of 16 random two-channel plants.
    hats = cp.hstack([cp.vec(getattr(v2, k), order="F") for k in ("Ah", "Bh", "Ch", "Dh")])
    second = cp.Problem(cp.Maximize(margin - _MIXED_HAT_PENALTY * cp.norm(hats)), cons)

    last = np.inf
    # A bound too tight for the backed-off level shows as a failure at every δ: the ladder is
    # repeated once with a looser bound (as the H∞ rebuild does).
    ladder = [(f, backoff * 4.0**k) for f in (1.0, 1e3) for k in range(max_retries + 1)]
    for factor, delta in ladder:
        bound.value = size * factor
        cap.value = max(optimum, 1e-12) * (1 + delta)
        t0 = time.perf_counter()
        rep = solve(second, solver)
        clock[0] += max(time.perf_counter() - t0 - rep.solve_time_s, 0.0)
        clock[1] += rep.solve_time_s
        if not rep.status.has_solution or not float(alg.value(margin)) > 0:
            _log.info("rebuild at δ = %.1e: %s", delta, rep.raw_status)
            continue
        values = v2.values()
        if b2 is not None and not discrete:
            values["Dh"] = _strictly_proper_feedthrough(b2, values["Dh"])
        cm = controller_from_variables(plants.ref, values)
        K = alg.loop_shift(control.ss(cm.AK, cm.BK, cm.CK, cm.DK, ref.dt), ref.D22)
        gamma_bound = float(gamma) if gamma is not None else float(cap.value)
        h2_bound = scale * float(np.sqrt(cap.value)) if b2 is not None else np.nan
        check = _certify(hinf_plant, h2_plant, K, gamma_bound, h2_bound, regions)
        if check is None:
            continue
        last = check.h2 if b2 is not None else check.gamma
        if not check.passed:
            continue
        status = (
            SynthesisStatus.OPTIMAL_INACCURATE
            if relaxation.status is SolveStatus.OPTIMAL_INACCURATE
            else SynthesisStatus.OPTIMAL
        )
        return MixedResult(
            K=K,
            gamma=check.gamma,
            gamma_bound=gamma_bound,
            h2=check.h2,
            h2_bound=h2_bound,
            h2_lmi=scale * float(np.sqrt(optimum)) if b2 is not None else np.nan,
            poles=check.poles,
            regions=tuple(regions),
            closed_loop_hinf=check.cl_hinf,
            closed_loop_h2=check.cl_h2,
            status=status,
            solver=solver.upper(),
            backoff=delta,
            build_time_s=clock[0],
            solve_time_s=clock[1],
        )
    if b2 is not None:
        target = scale * np.sqrt(optimum)
    else:  # H∞ only: the optimum is a level, or the ratio to the requested γ (plant scaled 1/γ)
        target = optimum * float(gamma) if gamma is not None else optimum
    raise CertificateFailed(target * (1 + CERTIFICATE_RTOL), last, len(ladder))


def _strictly_proper_feedthrough(b: PlantPartition, Dh: np.ndarray) -> np.ndarray:
    """``D̂`` with ``D11 + D12 D̂ D21 = 0`` exactly where possible (a finite continuous H2 norm).

    The LMI holds ``𝐃 = 0`` to solver precision only.  With ``D12`` of full column rank and
    ``D21`` of full row rank the solution is unique, ``−D12⁺ D11 D21⁺`` (exactly 0 for
    ``D11 = 0``); otherwise the residual is removed by least squares.  Unaffected by the state
    and performance scalings (they scale both sides alike).
    """
    D12p, D21p = np.linalg.pinv(b.D12), np.linalg.pinv(b.D21)
    if np.linalg.matrix_rank(b.D12) == b.m2 and np.linalg.matrix_rank(b.D21) == b.p2:
        return -D12p @ b.D11 @ D21p
    return Dh - D12p @ (b.D11 + b.D12 @ Dh @ b.D21) @ D21p


@dataclass(frozen=True)
class _Relaxation:
    """Optimum of the common-Lyapunov relaxation (scaled plants)."""

    optimum: float
    status: SolveStatus
    size: float
    raw_status: str
    X: np.ndarray | None = None
    Y: np.ndarray | None = None


def _solve_relaxation(
    plants: _Plants,
    regions: tuple[LMIRegion, ...],
    discrete: bool,
    solver: str,
    clock: list[float],
) -> _Relaxation:
    """``min trace W`` (or ``min γ`` without H2 plant); the last attempt's status on failure."""
    ref = plants.ref
    n = ref.n
    v = LinearisedVariables.create(n, ref.m2, ref.p2)
    W = None
    if plants.h2 is not None:
        W = cp.Variable((plants.h2.p1, plants.h2.p1), symmetric=True, name="W")
    g_var = cp.Variable(nonneg=True, name="gamma") if W is None else None
    level: Any = g_var if g_var is not None else 1.0
    objective = cp.trace(W) if W is not None else g_var
    # As in h2syn: the closure of the LMIs in discrete time, the strict ones in continuous time.
    eps = 0.0 if discrete else STRICTNESS
    t0 = time.perf_counter()
    base = _constraints(plants, v, W, level, regions, eps)
    solve_s = 0.0
    # Singular optima (an infimum with X or Y unbounded) can stall the backend: bounded
    # retries, as the H∞ level solve does.
    for first_bound in _FIRST_BOUNDS:
        extra = []
        if first_bound is not None:
            extra = [v.X << first_bound * np.eye(n), v.Y << first_bound * np.eye(n)]
        problem = cp.Problem(cp.Minimize(objective), [*base, *extra])
        report = solve(problem, solver)
        solve_s += report.solve_time_s
        if report.status.has_solution:
            break
    clock[0] += max(time.perf_counter() - t0 - solve_s, 0.0)
    clock[1] += solve_s
    if not report.status.has_solution:
        return _Relaxation(np.nan, report.status, np.nan, report.raw_status)
    size = max(np.linalg.eigvalsh(alg.value(v.X))[-1], np.linalg.eigvalsh(alg.value(v.Y))[-1])
    return _Relaxation(
        float(problem.value), report.status, float(size), report.raw_status,
        alg.value(v.X), alg.value(v.Y),
    )  # fmt: skip


def _initial_h2_scale(h2_plant: control.StateSpace | None, nmeas: int, ncon: int) -> float:
    """The H2 optimum of ``h2_plant`` alone (a lower bound of the mixed cost) where the Riccati
    reference applies, else 1: the first guess of the scaling of ``z₂``."""
    if h2_plant is None:
        return 1.0
    try:
        value = h2syn_riccati(h2_plant, nmeas, ncon).h2
    except (LmiDesignError, np.linalg.LinAlgError, ValueError):
        return 1.0
    return float(value) if np.isfinite(value) and value > 0 else 1.0


def _pair_balancing(relaxation: _Relaxation) -> np.ndarray | None:
    """The balancing similarity of the relaxation's ``X, Y``, or ``None`` if not usable."""
    if relaxation.X is None or relaxation.Y is None:
        return None
    balanced = usable_pair_balancing(relaxation.X, relaxation.Y)
    return None if balanced is None else balanced[0]


@dataclass(frozen=True)
class _Check:
    """Recomputed closed loops of one rebuilt controller."""

    passed: bool
    gamma: float
    h2: float
    poles: np.ndarray
    cl_hinf: control.StateSpace | None
    cl_h2: control.StateSpace | None


def _certify(
    hinf_plant: control.StateSpace | None,
    h2_plant: control.StateSpace | None,
    K: control.StateSpace,
    gamma_bound: float,
    h2_bound: float,
    regions: tuple[LMIRegion, ...],
) -> _Check | None:
    """Close both loops on the original plants and check stability, regions and both norms."""
    mats = (K.A, K.B, K.C, K.D)
    if not all(np.all(np.isfinite(np.asarray(m, dtype=float))) for m in mats):
        return None
    cl_inf = hinf_plant.lft(K) if hinf_plant is not None else None
    cl_2 = h2_plant.lft(K) if h2_plant is not None else None
    cl = cl_inf if cl_inf is not None else cl_2
    assert cl is not None
    poles = np.linalg.eigvals(np.asarray(cl.A, dtype=float))
    if not is_stable(cl) or not all(r.contains(z) for r in regions for z in poles):
        return _Check(False, np.inf, np.inf, poles, cl_inf, cl_2)
    gamma_cl = hinfnorm(cl_inf).norm if cl_inf is not None else np.nan
    h2_cl = h2norm(cl_2) if cl_2 is not None else np.nan
    ok = True
    if cl_inf is not None:
        ok &= bool(gamma_cl <= gamma_bound * (1 + CERTIFICATE_RTOL))
    if cl_2 is not None:
        ok &= bool(h2_cl <= h2_bound * (1 + CERTIFICATE_RTOL))
    _log.info(
        "mixed certificate: γ %.6g / %.6g, h2 %.6g / %.6g", gamma_cl, gamma_bound, h2_cl, h2_bound
    )
    return _Check(ok, float(gamma_cl), float(h2_cl), poles, cl_inf, cl_2)
