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
each region, find its facets with one LP per inequality (the largest ball inside the face;
radius > 0 means a facet, and its centre is where to cross), step a small distance across the
facet, solve the QP there with DAQP (dual active set, exact) and take the strictly active set
(positive multipliers) as the neighbour's. A face with nothing feasible beyond it is a boundary
of the feasible set or of the box. Faces whose neighbour could not be resolved (degenerate,
lower-dimensional regions at the step point) are counted; with none, the partition covers the
feasible part of the box (facet-to-facet property assumed, which holds for non-degenerate
mp-QPs).
"""

from __future__ import annotations

import logging
import time
from collections import deque
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np
import scipy.optimize

from mpc.condensed import CondensedQP
from mpc.errors import InvalidParameter, RegionTableError
from mpc.validation import FloatArray

_log = logging.getLogger(__name__)

_ROW_TOL = 1e-10  # rows with a smaller normal are dropped (constant, always true)
_RADIUS_TOL = 1e-9  # Chebyshev radius [θ units] below which a set counts as empty
_LAMBDA_TOL = 1e-9  # multipliers above this are strictly active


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
    """

    active_set: tuple[int, ...]
    A: FloatArray
    b: FloatArray
    K: FloatArray
    k: FloatArray
    chebyshev_radius: float


@dataclass(frozen=True)
class Partition:
    """The result of :func:`explore`.

    Attributes
    ----------
    regions : tuple of CriticalRegion
    status : ExplorationStatus
    unresolved_facets : int
    qp_solves, lp_solves : int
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


class _Problem:
    def __init__(self, cqp: CondensedQP, theta_min: FloatArray, theta_max: FloatArray) -> None:
        self.cqp = cqp
        self.H_inv = np.linalg.inv(cqp.H)
        self.theta_min, self.theta_max = theta_min, theta_max
        n_t = cqp.n_theta
        self.box_A = np.vstack([np.eye(n_t), -np.eye(n_t)])
        self.box_b = np.concatenate([theta_max, -theta_min])
        self.qp_solves = 0
        self.lp_solves = 0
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
        if exitflag != 1:
            return None
        return np.asarray(U), np.asarray(info["lam"])

    def region(self, active: tuple[int, ...]) -> CriticalRegion | None:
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
        _, radius = self.chebyshev(A_r, b_r)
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
        )

    def chebyshev(
        self, A: FloatArray, b: FloatArray, eq: tuple[FloatArray, float] | None = None
    ) -> tuple[FloatArray, float]:
        """Largest ball ``{θ : Aθ + ‖a‖ r ≤ b}`` (rows unit length), optionally in a hyperplane."""
        self.lp_solves += 1
        n = A.shape[1]
        if eq is None:
            coef = np.ones(A.shape[0])
            A_eq = b_eq = None
        else:
            a_eq, b_val = eq
            proj = A - np.outer(A @ a_eq, a_eq)
            coef = np.linalg.norm(proj, axis=1)
            A_eq = np.concatenate([a_eq, [0.0]])[None, :]
            b_eq = np.array([b_val])
        res = scipy.optimize.linprog(
            c=np.concatenate([np.zeros(n), [-1.0]]),
            A_ub=np.hstack([A, coef[:, None]]),
            b_ub=b,
            A_eq=A_eq,
            b_eq=b_eq,
            bounds=[(None, None)] * n + [(0.0, 1e3)],
            method="highs",
        )
        if res.status != 0:
            return np.zeros(n), 0.0
        return res.x[:n], float(res.x[n])


def _strictly_active(lam: FloatArray) -> tuple[int, ...]:
    return tuple(int(i) for i in np.flatnonzero(lam > _LAMBDA_TOL))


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
    status = ExplorationStatus.COMPLETE
    while queue:
        region = queue.popleft()
        facet_rows = []
        for i in range(region.A.shape[0]):
            a, b = region.A[i], region.b[i]
            if _is_box_row(a, b, lo, hi):
                facet_rows.append(i)  # kept (cheap, harmless if redundant); nothing beyond
                continue
            center, radius = prob.chebyshev(
                np.delete(region.A, i, axis=0), np.delete(region.b, i), eq=(a, b)
            )
            if radius <= _RADIUS_TOL:
                continue  # not a facet: redundant or a lower-dimensional face
            facet_rows.append(i)
            if not _cross_facet(prob, region, center, a, step, lo, hi, regions, queue):
                unresolved += 1
            if len(regions) >= max_regions:
                status = ExplorationStatus.REGION_LIMIT
                queue.clear()
                break
        rows = np.asarray(facet_rows, dtype=int)
        regions[region.active_set] = replace(region, A=region.A[rows], b=region.b[rows])
    if status is ExplorationStatus.COMPLETE and unresolved:
        status = ExplorationStatus.UNRESOLVED_FACETS
    elapsed = time.perf_counter() - t0
    _log.info(
        "mp-QP: %d regions, %s, %d QPs, %d LPs, %.2f s",
        len(regions),
        status.value,
        prob.qp_solves,
        prob.lp_solves,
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
) -> bool:
    """Step across the facet at ``center`` (normal ``a``); queue a new neighbour. Resolved?"""
    for scale in (1.0, 10.0, 100.0):
        theta = center + scale * step * a
        if np.any(theta < lo) or np.any(theta > hi):
            return True  # outside the box: nothing to explore
        if np.all(region.A @ theta <= region.b + 1e-12):
            continue  # the step did not leave the region: take a longer one
        sol = prob.solve_qp(theta)
        if sol is None:
            return True  # boundary of the feasible set
        if _strictly_active(sol[1]) in regions:
            return True
        neighbour = _region_near(prob, theta, sol[1], step)
        if neighbour is not None:
            if neighbour.active_set not in regions:
                regions[neighbour.active_set] = neighbour
                queue.append(neighbour)
            return True
    return False


def _is_box_row(a: FloatArray, b: float, lo: FloatArray, hi: FloatArray) -> bool:
    j = int(np.argmax(np.abs(a)))
    if abs(abs(a[j]) - 1.0) > 1e-12:
        return False
    return bool((a[j] > 0 and abs(b - hi[j]) < 1e-12) or (a[j] < 0 and abs(b + lo[j]) < 1e-12))


def _region_near(
    prob: _Problem, theta: FloatArray, lam: FloatArray, step: float
) -> CriticalRegion | None:
    """The region of the strictly active set at ``θ``; on degeneracy, of a nearby point."""
    region = prob.region(_strictly_active(lam))
    if region is not None:
        return region
    rng = np.random.default_rng(abs(hash(theta.tobytes())) % (2**32))
    for _ in range(5):
        probe = theta + 10.0 * step * rng.standard_normal(theta.size)
        sol = prob.solve_qp(probe)
        if sol is None:
            continue
        region = prob.region(_strictly_active(sol[1]))
        if region is not None:
            return region
    return None
