"""Offline multiparametric QP: critical regions by exact region exploration.

For the condensed problem ``min ½UᵀHU + θᵀFᵀU`` s.t. ``G U ≤ w + S θ`` (:mod:`mpc.condensed`)
and an active set ``𝒜`` satisfying LICQ, the KKT conditions give, with ``M = G_𝒜 H⁻¹ G_𝒜ᵀ``,

.. math::

    λ_𝒜(θ) = −M^{-1}\\big(w_𝒜 + (S_𝒜 + G_𝒜 H^{-1} F) θ\\big), \\qquad
    U(θ) = −H^{-1}\\big(F θ + G_𝒜ᵀ λ_𝒜(θ)\\big),

an affine law valid on the critical region ``{θ : λ_𝒜(θ) ≥ 0, G_ℐ U(θ) ≤ w_ℐ + S_ℐ θ}`` (ℐ the
inactive rows) intersected with the explored parameter box.

Exploration (instead of enumerating all active sets, which for N = 10 inputs with bounds is
3¹⁰ candidates, each feasible): start from the optimal active set at a feasible point; for
each region, find its facets, step a small distance across each facet, solve the QP there with
DAQP (dual active set, exact) and take the strictly active set (positive multipliers) as the
neighbour's. A face with nothing feasible beyond it is a boundary of the feasible set or of
the box. Faces whose neighbour could not be resolved (degenerate, lower-dimensional regions at
the step point) are counted; with none, the partition covers the feasible part of the box.

Finding the facets is most of the work. Per region: rows the box alone implies are dropped
(a closed-form bound), rays from the Chebyshev centre certify the facets they leave through
with clearance (no LP), and every remaining row gets one LP, the largest ball inside its face
(radius > 0: a facet, and its centre is where to cross), all solved by DAQP as proximal-point
LPs (:mod:`mpc.chebyshev`). The region found across a facet must touch the facet point; if it
does not, a sliver thinner than the step lies between (common with the nearly parallel state
bounds of consecutive steps at a fast sample rate), and bisection along the normal finds it.
Regions are memoised by active set. The regions met across each region's facets are kept as
its neighbours (:attr:`Partition.neighbours`), the search order of the point location.
"""

from __future__ import annotations

import logging
import time
import zlib
from collections import deque
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np

from mpc.chebyshev import ChebyshevLP
from mpc.condensed import CondensedQP
from mpc.errors import InvalidParameter, RegionTableError
from mpc.validation import FloatArray

_log = logging.getLogger(__name__)

_ROW_TOL = 1e-10  # rows with a smaller normal are dropped (constant, always true)
_RADIUS_TOL = 1e-9  # Chebyshev radius [θ units] below which a set counts as empty
_LAMBDA_TOL = 1e-9  # multipliers above this are strictly active
_TOUCH_TOL = 1e-8  # [θ units] a facet point this close to a region touches it


class ExplorationStatus(Enum):
    """How complete the explored partition is."""

    COMPLETE = "complete"
    UNRESOLVED_FACETS = "unresolved_facets"
    REGION_LIMIT = "region_limit"


@dataclass(frozen=True)
class CriticalRegion:
    """One critical region ``{θ : A θ ≤ b}`` with the law ``u_0 = K θ + k``.

    Attributes
    ----------
    active_set : tuple of int
        Rows of ``G`` active in the region.
    A : ndarray, shape (m_i, n_θ)
        Facet normals (unit length).
    b : ndarray, shape (m_i,)
    K : ndarray, shape (n_u, n_θ)
        Gain of the first input.
    k : ndarray, shape (n_u,)
    chebyshev_radius : float
        Radius of the largest ball in the region [θ units].
    chebyshev_center : ndarray, shape (n_θ,), optional
        Centre of that ball.
    """

    active_set: tuple[int, ...]
    A: FloatArray
    b: FloatArray
    K: FloatArray
    k: FloatArray
    chebyshev_radius: float
    chebyshev_center: FloatArray | None = None


@dataclass(frozen=True)
class Partition:
    """The result of :func:`explore`.

    Attributes
    ----------
    regions : tuple of CriticalRegion
    status : ExplorationStatus
    unresolved_facets : int
    qp_solves, lp_solves : int
    ray_facets : int
        Facets certified by ray shooting (no LP needed).
    neighbours : tuple of tuple of int
        For each region, the indices of the regions met across its facets (a search order
        for point location: a closed-loop parameter that leaves a region usually enters one
        of these). Empty when unknown.
    offline_s : float
        Wall time of the exploration [s].
    theta_min, theta_max : ndarray
        The explored box.
    """

    regions: tuple[CriticalRegion, ...]
    status: ExplorationStatus
    unresolved_facets: int
    qp_solves: int
    lp_solves: int
    offline_s: float
    theta_min: FloatArray
    theta_max: FloatArray
    ray_facets: int = 0
    neighbours: tuple[tuple[int, ...], ...] = ()


class _Problem:
    def __init__(self, cqp: CondensedQP, theta_min: FloatArray, theta_max: FloatArray) -> None:
        self.cqp = cqp
        self.H_inv = np.linalg.inv(cqp.H)
        self.theta_min, self.theta_max = theta_min, theta_max
        n_t = cqp.n_theta
        self.box_A = np.vstack([np.eye(n_t), -np.eye(n_t)])
        self.box_b = np.concatenate([theta_max, -theta_min])
        self.qp_solves = 0
        self.last_qp_infeasible = False
        # Active sets already turned into regions (or found degenerate): the gap bisection and
        # the degenerate-point probes meet the same sets many times.
        self._regions: dict[tuple[int, ...], CriticalRegion | None] = {}
        self._lp = ChebyshevLP()
        self._H = np.ascontiguousarray(cqp.H)
        self._G = np.ascontiguousarray(cqp.G)
        self._lower = np.full(cqp.G.shape[0], -1e30)

    def solve_qp(self, theta: FloatArray) -> tuple[FloatArray, FloatArray] | None:
        import daqp

        self.qp_solves += 1
        cqp = self.cqp
        U, _, exitflag, info = daqp.solve(
            self._H, cqp.F @ theta, self._G, cqp.w + cqp.S @ theta, self._lower
        )
        self.last_qp_infeasible = exitflag == -1
        if exitflag != 1:
            return None
        return np.asarray(U), np.asarray(info["lam"])

    def region(self, active: tuple[int, ...]) -> CriticalRegion | None:
        """The critical region of ``active`` (sorted), or None if degenerate or empty (memoised)."""
        if active in self._regions:
            return self._regions[active]
        region = self._region(active)
        self._regions[active] = region
        return region

    def _region(self, active: tuple[int, ...]) -> CriticalRegion | None:
        cqp, Hi = self.cqp, self.H_inv
        G, w, S, F = cqp.G, cqp.w, cqp.S, cqp.F
        idx = list(active)
        if idx:
            G_A = G[idx]
            M = G_A @ Hi @ G_A.T
            if np.linalg.matrix_rank(M) < len(idx):
                return None  # LICQ fails: degenerate set
            Minv = np.linalg.inv(M)
            L = -Minv @ (S[idx] + G_A @ Hi @ F)
            l0 = -Minv @ w[idx]
            K = -Hi @ (F + G_A.T @ L)
            k = -Hi @ G_A.T @ l0
            rows_A = [-L]
            rows_b = [l0]
        else:
            K, k = -Hi @ F, np.zeros(Hi.shape[0])
            rows_A, rows_b = [], []
        inactive = np.setdiff1d(np.arange(G.shape[0]), idx)
        rows_A.append(G[inactive] @ K - S[inactive])
        rows_b.append(w[inactive] - G[inactive] @ k)
        rows_A.append(self.box_A)
        rows_b.append(self.box_b)
        A_r, b_r = np.vstack(rows_A), np.concatenate(rows_b)
        norms = np.linalg.norm(A_r, axis=1)
        constant = norms < _ROW_TOL
        if np.any(b_r[constant] < -1e-9):
            return None
        A_r, b_r, norms = A_r[~constant], b_r[~constant], norms[~constant]
        A_r, b_r = A_r / norms[:, None], b_r / norms
        center, radius = self.chebyshev(A_r, b_r)
        if radius <= _RADIUS_TOL:
            return None
        n_u = cqp.n_u
        # All rows are kept here; explore() drops those that turn out not to be facets.
        return CriticalRegion(
            active_set=tuple(sorted(idx)),
            A=A_r,
            b=b_r,
            K=K[:n_u].copy(),
            k=k[:n_u].copy(),
            chebyshev_radius=radius,
            chebyshev_center=center,
        )

    @property
    def lp_solves(self) -> int:
        """Chebyshev LPs solved so far."""
        return self._lp.solves

    def facet_balls(
        self, A: FloatArray, b: FloatArray, rows: list[int]
    ) -> list[tuple[FloatArray, float]]:
        """Largest ball in the face of each row ``i`` of ``{Aθ ≤ b}`` (rows unit length)."""
        return self._lp.facet_balls(A, b, rows)

    def chebyshev(
        self, A: FloatArray, b: FloatArray, eq: tuple[FloatArray, float] | None = None
    ) -> tuple[FloatArray, float]:
        """Largest ball ``{θ : Aθ + ‖a‖ r ≤ b}`` (rows unit length), optionally in a hyperplane."""
        return self._lp.ball(A, b, eq)


def _strictly_active(lam: FloatArray) -> tuple[int, ...]:
    return tuple(np.flatnonzero(lam > _LAMBDA_TOL).tolist())


def explore(
    cqp: CondensedQP,
    theta_min: object,
    theta_max: object,
    *,
    max_regions: int = 20_000,
    start: object | None = None,
) -> Partition:
    """Explore the critical regions of ``cqp`` inside the box ``[theta_min, theta_max]``.

    Parameters
    ----------
    cqp : CondensedQP
    theta_min, theta_max : array_like, shape (n_θ,)
        The parameter box (finite).
    max_regions : int
        Stop after this many regions (status ``REGION_LIMIT``).
    start : array_like, shape (n_θ,), optional
        A feasible starting parameter (default: the box centre).

    Raises
    ------
    RegionTableError
        If no feasible starting parameter is found.
    """
    n_t = cqp.n_theta
    lo = np.asarray(theta_min, dtype=float).reshape(-1)
    hi = np.asarray(theta_max, dtype=float).reshape(-1)
    if (
        lo.shape != (n_t,)
        or hi.shape != (n_t,)
        or not (np.isfinite(lo).all() and np.isfinite(hi).all())
    ):
        raise InvalidParameter("theta_min/theta_max", f"finite vectors of length {n_t}", (lo, hi))
    if np.any(lo >= hi):
        raise InvalidParameter("theta_min/theta_max", "theta_min < theta_max entrywise", (lo, hi))
    t0 = time.perf_counter()
    prob = _Problem(cqp, lo, hi)
    theta0 = 0.5 * (lo + hi) if start is None else np.asarray(start, dtype=float).reshape(-1)
    sol = prob.solve_qp(theta0)
    if sol is None:
        raise RegionTableError(f"the QP is infeasible at the starting parameter {theta0.tolist()}")
    step = 1e-6 * float(np.linalg.norm(hi - lo))
    first = _region_near(prob, theta0, sol[1], step)
    if first is None:
        raise RegionTableError(f"no full-dimensional region at the start {theta0.tolist()}")
    regions: dict[tuple[int, ...], CriticalRegion] = {first.active_set: first}
    queue: deque[CriticalRegion] = deque([first])
    unresolved = 0
    ray_facets = 0
    adjacent: dict[tuple[int, ...], set[tuple[int, ...]]] = {}
    status = ExplorationStatus.COMPLETE
    rng = np.random.default_rng(0)
    # A ray-shooting hit certifies a facet only this far from every other row [θ units]:
    # then the first crossing step (one step along the normal) stays inside the others.
    margin = 2.0 * step
    while queue:
        region = queue.popleft()
        facet_rows = []
        found: list[tuple[int, ...]] = []  # regions met across the facets (search hints)
        box = _box_rows(region.A, region.b, lo, hi)
        # Rows the box alone implies can never be facets (the box rows are in the region).
        implied = ~box & (_box_maximum(region.A, lo, hi) <= region.b - 1e-12)
        hits = _ray_facets(region, ~(box | implied), margin, rng)
        ray_facets += len(hits)
        tested = [i for i in np.flatnonzero(~(box | implied)).tolist() if i not in hits]
        faces = dict(zip(tested, prob.facet_balls(region.A, region.b, tested), strict=True))
        for i in range(region.A.shape[0]):
            a = region.A[i]
            if box[i]:
                facet_rows.append(i)  # kept (cheap, harmless if redundant); nothing beyond
                continue
            if implied[i]:
                continue
            if i in hits:
                center = hits[i]
            else:
                center, radius = faces[i]
                if radius <= _RADIUS_TOL:
                    continue  # not a facet: redundant or a lower-dimensional face
            facet_rows.append(i)
            if not _cross_facet(prob, region, center, a, step, lo, hi, regions, queue, found):
                unresolved += 1
            if len(regions) >= max_regions:
                status = ExplorationStatus.REGION_LIMIT
                queue.clear()
                break
        rows = np.asarray(facet_rows, dtype=int)
        regions[region.active_set] = replace(region, A=region.A[rows], b=region.b[rows])
        for other in found:
            if other != region.active_set:
                adjacent.setdefault(region.active_set, set()).add(other)
                adjacent.setdefault(other, set()).add(region.active_set)
    if status is ExplorationStatus.COMPLETE and unresolved:
        status = ExplorationStatus.UNRESOLVED_FACETS
    elapsed = time.perf_counter() - t0
    _log.info(
        "mp-QP: %d regions, %s, %d QPs, %d LPs (%s), %d facets by rays, %.2f s",
        len(regions),
        status.value,
        prob.qp_solves,
        prob.lp_solves,
        prob._lp.backend,
        ray_facets,
        elapsed,
    )
    return Partition(
        regions=tuple(regions.values()),
        status=status,
        unresolved_facets=unresolved,
        qp_solves=prob.qp_solves,
        lp_solves=prob.lp_solves,
        offline_s=elapsed,
        theta_min=lo,
        theta_max=hi,
        ray_facets=ray_facets,
        neighbours=_neighbour_indices(regions, adjacent),
    )


def _cross_facet(
    prob: _Problem,
    region: CriticalRegion,
    center: FloatArray,
    a: FloatArray,
    step: float,
    lo: FloatArray,
    hi: FloatArray,
    regions: dict[tuple[int, ...], CriticalRegion],
    queue: deque[CriticalRegion],
    found: list[tuple[int, ...]],
) -> bool:
    """Step across the facet at ``center`` (normal ``a``); queue a new neighbour. Resolved?

    The region found beyond must touch the facet point ``center``; if it does not, a sliver
    thinner than the step lies in between, and bisection along the normal finds it.
    """
    for scale in (1.0, 10.0, 100.0):
        theta = center + scale * step * a
        if np.any(theta < lo) or np.any(theta > hi):
            return True  # outside the box: nothing to explore
        if np.all(region.A @ theta <= region.b + 1e-12):
            continue  # the step did not leave the region: take a longer one
        neighbour = _region_at(prob, theta, step, regions, queue, found)
        if neighbour is None:
            if prob.last_qp_infeasible:
                return True  # boundary of the feasible set
            continue
        if not _touches(neighbour, center):
            _fill_gap(prob, center, a, scale * step, step, regions, queue, found)
        return True
    return False


def _neighbour_indices(
    regions: dict[tuple[int, ...], CriticalRegion],
    adjacent: dict[tuple[int, ...], set[tuple[int, ...]]],
) -> tuple[tuple[int, ...], ...]:
    index = {key: i for i, key in enumerate(regions)}
    return tuple(
        tuple(sorted(index[o] for o in adjacent.get(key, ()) if o in index)) for key in regions
    )


def _region_at(
    prob: _Problem,
    theta: FloatArray,
    step: float,
    regions: dict[tuple[int, ...], CriticalRegion],
    queue: deque[CriticalRegion],
    found: list[tuple[int, ...]],
) -> CriticalRegion | None:
    """The region holding ``θ`` (queued if new, noted in ``found``), or None."""
    sol = prob.solve_qp(theta)
    if sol is None:
        return None
    region = regions.get(_strictly_active(sol[1]))
    if region is None:
        neighbour = _region_near(prob, theta, sol[1], step)
        if neighbour is None:
            return None
        region = regions.get(neighbour.active_set)
        if region is None:
            region = regions[neighbour.active_set] = neighbour
            queue.append(neighbour)
    found.append(region.active_set)
    return region


def _touches(region: CriticalRegion, theta: FloatArray) -> bool:
    return bool(np.all(region.A @ theta <= region.b + _TOUCH_TOL))


def _fill_gap(
    prob: _Problem,
    center: FloatArray,
    a: FloatArray,
    distance: float,
    step: float,
    regions: dict[tuple[int, ...], CriticalRegion],
    queue: deque[CriticalRegion],
    found: list[tuple[int, ...]],
) -> None:
    """Bisect ``center + t a``, ``0 < t < distance``, for the regions between (slivers)."""
    t_hi = distance
    for _ in range(40):
        t_hi *= 0.5
        if t_hi < 1e-3 * step:  # thinner slivers are below the point-location tolerance
            return
        region = _region_at(prob, center + t_hi * a, step, regions, queue, found)
        if region is not None and _touches(region, center):
            return


def _box_rows(A: FloatArray, b: FloatArray, lo: FloatArray, hi: FloatArray) -> np.ndarray:
    """Mask of the rows that are faces of the box ``lo ≤ θ ≤ hi`` (unit rows ±e_j, bound)."""
    j = np.argmax(np.abs(A), axis=1)
    rows = np.arange(A.shape[0])
    aj = A[rows, j]
    unit = np.abs(np.abs(aj) - 1.0) <= 1e-12
    upper = (aj > 0) & (np.abs(b - hi[j]) < 1e-12)
    lower = (aj < 0) & (np.abs(b + lo[j]) < 1e-12)
    return np.asarray(unit & (upper | lower))


def _box_maximum(A: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """``max_{lo ≤ θ ≤ hi} a_iᵀ θ`` of every row, shape (m,)."""
    return np.asarray(np.maximum(A * hi, A * lo).sum(axis=1))


def _ray_facets(
    region: CriticalRegion, candidates: np.ndarray, margin: float, rng: np.random.Generator
) -> dict[int, FloatArray]:
    """Facets certified by ray shooting from the Chebyshev centre, with a point on each.

    A ray from an interior point leaves the polytope through the row it meets first; if at
    that exit point every other row still has slack ≥ ``margin``, the point is in the relative
    interior of a full-dimensional face: the row is a facet, no LP needed. The rays go along
    each candidate row's normal (which usually exits through that row) and in random
    directions. Rows that no ray certifies are left to the LP test.
    """
    c = region.chebyshev_center
    A, b = region.A, region.b
    if c is None or not candidates.any():
        return {}
    n = A.shape[1]
    random = rng.standard_normal((n, 4 * n))
    D = np.hstack([A[candidates].T, random / np.linalg.norm(random, axis=0)])
    slack = b - A @ c  # > 0: c is the centre of a ball inside
    P = A @ D  # rate at which each row's slack is used up along each ray
    with np.errstate(divide="ignore", invalid="ignore"):
        T = np.where(P > 1e-14, slack[:, None] / P, np.inf)
    first = np.argmin(T, axis=0)
    cols = np.arange(D.shape[1])
    t_exit = T[first, cols]
    left = slack[:, None] - t_exit[None, :] * P
    left[first, cols] = np.inf
    clearance = left.min(axis=0)
    out: dict[int, FloatArray] = {}
    best: dict[int, float] = {}
    for col in np.flatnonzero(np.isfinite(t_exit) & (clearance >= margin)):
        row = int(first[col])
        if candidates[row] and clearance[col] > best.get(row, -1.0):
            best[row] = float(clearance[col])
            out[row] = c + t_exit[col] * D[:, col]
    return out


def _region_near(
    prob: _Problem, theta: FloatArray, lam: FloatArray, step: float
) -> CriticalRegion | None:
    """The region of the strictly active set at ``θ``; on degeneracy, of a nearby point."""
    region = prob.region(_strictly_active(lam))
    if region is not None:
        return region
    # A seed from the bytes of θ (crc32, not hash(): that is salted per process), so that
    # the exploration is reproducible from run to run.
    rng = np.random.default_rng(zlib.crc32(theta.tobytes()))
    for _ in range(5):
        probe = theta + 10.0 * step * rng.standard_normal(theta.size)
        sol = prob.solve_qp(probe)
        if sol is None:
            continue
        region = prob.region(_strictly_active(sol[1]))
        if region is not None:
            return region
    return None
