"""Certified solves of an exact ℓ1 penalty (soft state bounds, condensed form) without slacks.

With soft state bounds the MPC minimises ``J(U) + Σ ρ_i s_i`` subject to
``x_min − s ≤ x ≤ x_max + s``, ``s ≥ 0`` (:mod:`mpc.spec`); with σ = 0 that is
``J(U) + Σ ρ_i dist(x_i(U), [x_min, x_max])``, convex and piecewise quadratic. Put each state
row in a *mode*: inside (the hard row ``x_min ≤ x_i ≤ x_max``), above (``x_i ≥ x_max`` with the
linear cost ``ρ_i (x_i − x_max)``) or below (``x_i ≤ x_min``, cost ``ρ_i (x_min − x_i)``). The
QP of one choice of modes has the rows and Hessian of the hard-bounded condensed QP, only its
vectors change. If its multipliers of the state rows all satisfy ``|y_i| ≤ ρ_i``, its plan is
the soft problem's solution: ``0`` lies in the soft objective's subdifferential (the
penalty's subgradient at a kink is ``[0, ρ_i]``). With all rows inside this is the exact-penalty
theorem (the hard solution is the soft one when its multipliers are below ρ). A row whose
multiplier exceeds ρ changes mode and the QP is solved again (warm-started), a few rounds.

Why: the slack columns and their ``s ≥ 0`` rows, whose multipliers are ρ (large against the
condensed Hessian), make ADMM on the soft QP inaccurate unless polished, and polishing costs
~50–60 µs per solve on the rig runner's pendulum MPC (N = 20). The mode QPs need no slacks and
~2 iterations: measured on that problem, ~10–18 µs of OSQP time with or without active slacks,
commands within 2e-7 V of the exact soft optimum. :class:`HardShortcut` holds their OSQP workspace;
when a solve is not certified, :class:`mpc.OnlineMPC` solves the soft QP (polished) as before.
The state rows of the mode QPs are scaled to unit norm in ``U``, and a certificate needs OSQP's
primal residual below :data:`CERT_MAX_VIOLATION` in those units as well as the multipliers:
certifying on the multipliers alone, with the rows in state units, let plans that violate a
first-stage row by 6e-5 rad (0.27 V of ``U``) pass (review S3).
With σ > 0 only the all-inside mode is used (the penalty is not linear on the other pieces).

A plan is certified only when it passes the full KKT check of the exact-penalty problem
(:mod:`mpc.penalty_kkt`: stationarity, hard-row feasibility, every multiplier's sign and size
for its row's side), not on ``|y| ≤ ρ`` alone. On kicked transients the mode QPs' ADMM is slow
(an "inside" row the plan cannot satisfy makes a mode QP infeasible; otherwise the primal
residual falls 0.3 → 0.06 in 25 iterations), so a round gets at most :data:`ROUND_MAX_ITER`
iterations, an unconverged round still moves rows to the modes its multipliers point to, and
when no round certifies, the active-set finish (:mod:`mpc.active_set`) solves the equality
QP of ADMM's sign pattern exactly and is certified by the same check. On the bench's kicked
segment (2000 steps) that leaves 12 uncertified-and-inaccurate steps instead of 78 (inaccurate
or at the budget) and no command more than 2.5e-6 V off (3.1 V before).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp

from mpc.active_set import ActiveSetFinish
from mpc.condensed_qp import (
    CondensedMaps,
    CondensedVectors,
    build_condensed,
    condensed_hessian_data,
    condensed_maps,
)
from mpc.osqp_ import (
    SOLVED_STATUS_VAL,
    TIME_LIMIT_STATUS_VAL,
    OSQPSettings,
    OSQPWorkspace,
    RawSolve,
)
from mpc.penalty_kkt import PenaltyKKT, PenaltyKKTCheck
from mpc.spec import MPCSpec
from mpc.status import SolveStatus
from mpc.validation import FloatArray

_log = logging.getLogger(__name__)

#: A multiplier within this fraction of ρ does not certify (ADMM's duals are approximate).
_MARGIN = 1e-3
#: Rounds of mode changes (rows moved between inside / above / below) per attempt.
MAX_ROUNDS = 6
#: Iterations of the first solve of a round at most: a mode QP that has not converged by then
#: changes the modes its multipliers point to (review weak point: on kicked transients the
#: shifted modes leave an "inside" row the plan cannot satisfy, the QP is infeasible and ADMM
#: spent the whole budget on it).
ROUND_MAX_ITER = 25
#: A soft-solution row beyond its bound by more than this [state units] starts "above"/"below".
_MODE_TOL = 1e-9
#: Soft-plan slacks above this [state units] keep the shortcut off for the next sample.
SLACK_ACTIVE = 1e-9


#: Iteration cap of the hard attempt: certified solves take ~2–12 iterations on the pendulum;
#: one that has not converged by then is a transient the soft solve handles (and the cap
#: bounds the extra cost of trying first).
HARD_MAX_ITER = 50

#: Statuses of a round whose iterate can still point to better modes.
_ROUND_STATUSES = (SolveStatus.OPTIMAL, SolveStatus.MAX_ITER, SolveStatus.INFEASIBLE)


def _finite(z: FloatArray) -> bool:
    """Whether every entry of ``z`` is finite: one dot product on the hot path
    (``isfinite(...).all()`` costs a few µs), the exact test only when it overflows."""
    return math.isfinite(z.dot(z)) or bool(np.isfinite(z).all())


def _shifted_duals(
    y: FloatArray, rows: slice, rho: FloatArray, old: FloatArray, new: FloatArray
) -> FloatArray:
    """OSQP multipliers of the mode QP ``new`` with the total ones of the mode QP ``old``.

    A state row's multiplier of the exact-penalty problem is OSQP's plus ``ρ̃·mode`` (the
    linear cost of an "above" row is ``ρ̃`` per unit); keeping it fixed across a mode change,
    OSQP's part becomes ``y + ρ̃ (old − new)``.
    """
    out = y.copy()
    out[rows] += rho * (old - new)
    return out


#: Tolerances of the hard attempt at most these. The state rows of the hard QP are scaled to
#: unit norm in ``U`` (:func:`_row_scale`), so OSQP's primal residual on them is a distance in
#: input units [V for the pendulum], not in state units: unscaled, a first-stage row moves only
#: ~1e-4 rad per volt at 2 ms, and a row violated by 6e-5 (inside eps_abs 1e-4) with all
#: ``|y| ≈ 0`` let certified commands be off by 0.27 V (review S3). The relative tolerance is
#: small because the scaled rows are large (``x/‖G_i‖``, ~3e3 on the first stage) and ‖q‖
#: carries ρ. Measured on the pendulum-mpc loop with kicks (600 steps, 423 certified) against
#: the exact soft problem (cvxpy + Clarabel): max |Δu| 3.5e-6 V at (1e-6, 1e-6), 2e-7 V at
#: (1e-7, 1e-8), still a median of 2 iterations; (1e-9, 1e-9) doubles the median iterations.
HARD_EPS_ABS = 1e-7
HARD_EPS_REL = 1e-8

#: A certified plan violates no row of its modes by more than this distance in ``U`` [input
#: units]: a check of OSQP's primal residual, whose relative part grows with the scaled rows.
CERT_MAX_VIOLATION = 1e-6


def hard_settings(settings: OSQPSettings) -> OSQPSettings:
    """The settings of the hard attempt: the soft solve's, unpolished, at most
    :data:`HARD_MAX_ITER` iterations, ``eps_abs`` at most :data:`HARD_EPS_ABS` and ``eps_rel``
    at most :data:`HARD_EPS_REL`."""
    return dataclasses.replace(
        settings,
        polishing=False,
        max_iter=min(settings.max_iter, HARD_MAX_ITER),
        eps_abs=min(settings.eps_abs, HARD_EPS_ABS),
        eps_rel=min(settings.eps_rel, HARD_EPS_REL),
    )


def _row_scale(maps: CondensedMaps, state_rows: slice) -> FloatArray:
    """``d`` with ``d_i = 1/‖G_i‖₂`` on the state rows (1 elsewhere and on zero rows)."""
    d = np.ones(maps.G.shape[0])
    norms = np.linalg.norm(maps.G[state_rows], axis=1)
    d[state_rows] = np.where(norms > 0.0, 1.0 / np.where(norms > 0.0, norms, 1.0), 1.0)
    return d


def _scaled(maps: CondensedMaps, d: FloatArray) -> CondensedMaps:
    """The rows of ``maps`` multiplied by ``d`` (``d_i G_i U`` between ``d_i`` times the bounds)."""
    return dataclasses.replace(
        maps, G=maps.G * d[:, None], w_l=maps.w_l * d, w_u=maps.w_u * d, S=maps.S * d[:, None]
    )


class _ScaledVectors(CondensedVectors):
    """:class:`CondensedVectors` of the hard QP with its rows scaled by a fixed ``d``."""

    def __init__(self, spec: MPCSpec, maps: CondensedMaps, infinity: float, d: FloatArray) -> None:
        self._d = d
        super().__init__(spec, _scaled(maps, d), infinity)

    def set_bounds(self, spec: MPCSpec) -> None:
        """Rebuild the maps (same rows, same model: the scale is kept)."""
        self._use_maps(_scaled(condensed_maps(spec), self._d))
        self._spec = spec

    refresh_weights = set_bounds


class HardShortcut:
    """Solve the hard-bounded condensed QP and certify it for the soft one.

    Parameters
    ----------
    spec : MPCSpec
        The soft problem (``spec.uses_slacks``).
    soft_vectors : CondensedVectors
        The soft problem's vectors; their parameter ``θ`` array is shared (written by the
        soft vectors' setters, read here).
    settings : OSQPSettings
        The soft solve's settings (the hard attempt drops polishing).
    infinity : float
        OSQP's infinity.
    """

    def __init__(
        self,
        spec: MPCSpec,
        soft_vectors: CondensedVectors,
        settings: OSQPSettings,
        infinity: float,
    ) -> None:
        hard = dataclasses.replace(spec, state_constraints="hard")
        P, _, layout, maps = build_condensed(hard)
        J = spec.bounded_states
        n_state_rows = spec.horizon * J.size
        # two_sided_rows puts the state rows last (input rows, rate rows, state rows).
        self._n_common = layout.n_constraints - n_state_rows
        self._state_rows = slice(self._n_common, layout.n_constraints)
        d = _row_scale(maps, self._state_rows)
        self._d = d[self._state_rows]  # scaled row = d · state row; y_state = d · y_scaled
        self._vectors = _ScaledVectors(hard, maps, infinity, d)
        self._vectors.theta = soft_vectors.theta  # shared: one θ for both problems
        self._vectors.refresh()
        A = sp.csc_matrix(self._vectors.maps.G)
        A.eliminate_zeros()
        self._settings = hard_settings(settings)
        self._workspace = OSQPWorkspace(
            P, self._vectors.q, A, self._vectors.l, self._vectors.u, self._settings
        )
        self._budget = (self._settings.max_iter, self._settings.time_limit_s)
        self._n_soft_vars = soft_vectors.q.size
        self._n_inputs = maps.H.shape[0]
        # The soft rows after the common ones (mpc.condensed_qp.condensed_maps): x − s ≤ x_max
        # where x_max is finite, x + s ≥ x_min where x_min is finite, then s ≥ 0.
        self._upper = np.isfinite(np.tile(spec.x_max[J], spec.horizon))
        self._lower = np.isfinite(np.tile(spec.x_min[J], spec.horizon))
        self._n_soft_rows = soft_vectors.l.size
        self._n_up, self._n_lo = int(self._upper.sum()), int(self._lower.sum())
        self._set_penalty(spec)
        self._G_state = np.ascontiguousarray(self._vectors.maps.G[self._state_rows])
        self._n_bounded = int(J.size)
        self._infinity = float(infinity)
        self._modes_allowed = float(spec.soft_quadratic) == 0.0
        self._modes = np.zeros(n_state_rows)  # 0 inside, +1 above x_max, −1 below x_min
        self._l_in: FloatArray | None = None
        self._u_in: FloatArray | None = None
        self._last_optimal: tuple[np.ndarray, np.ndarray] | None = None
        self.attempts = 0
        self.certified = 0

    def _set_penalty(self, spec: MPCSpec) -> None:
        self._rho_state = np.tile(spec.soft_penalty[spec.bounded_states], spec.horizon)
        # In the scaled rows: ρ per unit of d·x, so that ρ̃ · d·dist = ρ · dist.
        self._rho = self._rho_state / self._d
        self._limit = (1.0 - _MARGIN) * self._rho
        # The exact-penalty KKT check of a plan (mpc.penalty_kkt), on the scaled rows: hard
        # input and rate rows (ρ = inf), soft state rows with ρ̃ = ρ/d and σ̃ = σ/d².
        n = self._n_common
        rho_rows = np.concatenate([np.full(n, np.inf), self._rho])
        sigma = float(spec.soft_quadratic)
        sigma_rows = np.concatenate([np.zeros(n), sigma / self._d**2])
        maps = self._vectors.maps  # rebuilt by refresh_weights: its H may be new
        # The check also counts state rows with |y| above the certificate's limit (the
        # all-inside rounds ask it there, in the same compiled call).
        limit_rows = np.concatenate([np.full(n, np.inf), self._limit])
        self.kkt = PenaltyKKT(maps.H, maps.G, rho_rows, sigma_rows, limit_rows)
        self._finish = ActiveSetFinish(maps.H, maps.G, rho_rows) if sigma == 0.0 else None
        self.finished = 0  # certified plans that came from the active-set finish
        self.last_check: PenaltyKKTCheck | None = None

    def soft_warm_start(self) -> tuple[np.ndarray, np.ndarray] | None:
        """A primal–dual starting point for the soft QP from the last optimal hard solve.

        The plan with zero slacks; the state-row multipliers clipped to ``[−ρ, ρ]`` and split
        onto the upper and lower soft rows, and ``−(ρ − |y|)`` on the ``s ≥ 0`` rows (the
        slack stationarity ``ρ − y_up + y_lo + y_s = 0``). None before any optimal solve.
        """
        if self._last_optimal is None:
            return None
        z_hard, y_hard = self._last_optimal
        z = np.zeros(self._n_soft_vars)
        z[: self._n_inputs] = z_hard
        n = self._n_common
        rho = self._rho_state
        yc = np.clip(y_hard[n:] * self._d, -rho, rho)  # back to the state rows' units
        y = np.empty(self._n_soft_rows)
        y[:n] = y_hard[:n]
        n_up, n_lo = self._n_up, self._n_lo
        y[n : n + n_up] = np.maximum(yc, 0.0)[self._upper]
        y[n + n_up : n + n_up + n_lo] = np.minimum(yc, 0.0)[self._lower]
        y[n + n_up + n_lo :] = np.abs(yc) - rho
        return z, y

    def check_soft(self, z: FloatArray, y: FloatArray) -> PenaltyKKTCheck:
        """The exact-penalty KKT check of a soft QP solution (soft layout ``z``, multipliers
        ``y`` of its rows) at the current ``θ``.

        The state-row multiplier is ``y_up + y_lo`` of the row's soft rows (``x − s ≤ x_max``,
        ``x + s ≥ x_min``), in the scaled rows' units ``y / d``; the slacks are not needed (the
        exact-penalty problem in ``U`` alone, :mod:`mpc.penalty_kkt`).
        """
        v = self._vectors
        v.refresh()
        n, n_up, n_lo = self._n_common, self._n_up, self._n_lo
        y_state = np.zeros(self._d.size)
        y_state[self._upper] += y[n : n + n_up]
        y_state[self._lower] += y[n + n_up : n + n_up + n_lo]
        y_rows = np.concatenate([y[:n], y_state / self._d])
        check = self.kkt.check(z[: self._n_inputs], v.q, v.l, v.u, y_rows)
        self.last_check = check
        return check

    def refresh_weights(self, spec: MPCSpec, *, hessian_changed: bool) -> None:
        """Follow a weight or bound change of the soft problem (same rows)."""
        hard = dataclasses.replace(spec, state_constraints="hard")
        self._vectors.set_bounds(hard)
        if hessian_changed:
            self._workspace.update_hessian(condensed_hessian_data(self._vectors.maps))
        self._set_penalty(spec)
        self._modes_allowed = float(spec.soft_quadratic) == 0.0
        self._modes = np.zeros_like(self._modes)

    def update_settings(self, settings: OSQPSettings) -> None:
        """Follow a settings change of the soft solve."""
        self._settings = hard_settings(settings)
        self._workspace.update_settings(self._settings)
        self._budget = (self._settings.max_iter, self._settings.time_limit_s)

    def _set_budget(self, max_iter: int, time_limit_s: float | None) -> None:
        """The iteration and time budget of the next round (OSQP updated only on a change)."""
        if (max_iter, time_limit_s) != self._budget:
            self._workspace.set_budget(max_iter, time_limit_s)
            self._budget = (max_iter, time_limit_s)

    @property
    def modes_allowed(self) -> bool:
        """Whether violated rows can be certified too (σ = 0: the penalty is linear there)."""
        return self._modes_allowed

    def observe_soft(self, z: FloatArray) -> None:
        """Take the row modes of the next attempt from a soft solution (soft layout ``z``)."""
        if not self._modes_allowed or self._l_in is None or self._u_in is None:
            return
        r = self._G_state @ z[: self._n_inputs]
        modes = np.zeros(r.size)
        modes[r > self._u_in + _MODE_TOL] = 1.0
        modes[r < self._l_in - _MODE_TOL] = -1.0
        self._modes = modes

    def solve(self, *, finish: bool | Callable[[], bool] = True) -> tuple[RawSolve, bool]:
        """Solve the hard-structured QP at the current ``θ``; return it and whether it is
        certified.

        Each state row is in a mode: inside (the hard row ``x_min ≤ x ≤ x_max``), above
        (``x ≥ x_max`` with the linear cost ``ρ (x − x_max)``) or below (``x ≤ x_min``, cost
        ``ρ (x_min − x)``); with σ = 0 these are the pieces of the ℓ1 penalty, and a solution
        whose state-row multipliers all satisfy ``|y| ≤ ρ`` satisfies the soft problem's
        optimality conditions (the subgradient of the penalty at a kink is ``[0, ρ]``). A row
        whose multiplier exceeds ρ changes mode and the QP is solved again, warm-started, up to
        :data:`MAX_ROUNDS` times and :data:`HARD_MAX_ITER` iterations in all (each round gets
        what the earlier ones left, and so does the time limit of the settings). The state rows
        are scaled to unit norm in ``U``, so that OSQP's primal tolerance on them is a distance
        in input units. Certified: the returned ``z`` is in the soft layout (the slacks are the
        true violations of the plan) and is the soft problem's solution, the objective that of
        the soft problem at that plan (with the true penalty ``ρ max(0, x − x_max, x_min − x)``).
        Otherwise the soft QP must be solved; the returned solve then says what the attempt
        cost. ``finish=False`` skips the active-set finish (:class:`mpc.OnlineMPC` on a cold
        step, where the dense finish of :mod:`mpc.dense_finish` follows instead); a callable
        is asked only when the finish would run (the cold test costs µs per step, and a
        certified round does not need it).
        """
        self.attempts += 1
        v = self._vectors
        v.refresh()
        ws = self._workspace
        rows = self._state_rows
        l_in, u_in = v.l[rows].copy(), v.u[rows].copy()
        self._l_in, self._u_in = l_in, u_in
        modes = self._modes
        # Flags as Python bools: ndarray.any() costs µs per call on the hot path.
        any_modes = self._modes_allowed and bool(np.count_nonzero(modes))
        if any_modes:  # the previous sample's modes, one stage on
            n_j = self._n_bounded
            modes = np.concatenate([modes[n_j:], modes[-n_j:]])
        q, l, u = v.q, v.l, v.u
        iterations, solver_time = 0, 0.0
        raw: RawSolve | None = None
        lim = self._limit
        max_iter, time_limit = self._settings.max_iter, self._settings.time_limit_s
        vectors_stale = True
        for _ in range(MAX_ROUNDS):
            if vectors_stale:
                if any_modes:
                    q = v.q + self._G_state.T @ (self._rho * modes)
                    l, u = v.l.copy(), v.u.copy()
                    above, below = modes > 0, modes < 0
                    l[rows] = np.where(above, u_in, np.where(below, -self._infinity, l_in))
                    u[rows] = np.where(above, self._infinity, np.where(below, l_in, u_in))
                else:
                    q, l, u = v.q, v.l, v.u
                ws.update_vectors(q=q, l=l, u=u)
            # Solve, and go on (warm, same QP) while the plan is farther than
            # CERT_MAX_VIOLATION from its rows: OSQP's relative primal tolerance grows with
            # the scaled rows' values. Each solve gets the budget the earlier ones left; the
            # first of a round at most ROUND_MAX_ITER, so that a mode QP that cannot converge
            # (an "inside" row the plan cannot satisfy makes it infeasible) still leaves
            # iterations for the modes its multipliers point to.
            raw = None
            residual = math.inf  # OSQP's primal residual of an OPTIMAL solve (else inf)
            while raw is None or (
                raw.status is SolveStatus.OPTIMAL
                and iterations < HARD_MAX_ITER
                and residual > CERT_MAX_VIOLATION
            ):
                left_s = None if time_limit is None else time_limit - solver_time
                if left_s is not None and left_s <= 0.0:
                    break
                cap = HARD_MAX_ITER - iterations
                if raw is None:
                    cap = min(cap, ROUND_MAX_ITER)
                self._set_budget(min(max_iter, cap), left_s)
                raw = ws.solve()
                residual = ws.primal_residual() if raw.status is SolveStatus.OPTIMAL else math.inf
                iterations += raw.iterations
                solver_time += raw.solver_time_s
            # A NaN residual (a non-finite plan) is not converged; a converged plan's
            # finiteness is the KKT check's first test.
            converged = raw is not None and residual <= CERT_MAX_VIOLATION
            if (
                raw is None
                or raw.status not in _ROUND_STATUSES
                or (not converged and not _finite(raw.z))
            ):
                if raw is not None and not _finite(raw.z):
                    ws.warm_start(z=np.zeros(raw.z.size))
                break
            y_all = ws.dual()
            y = y_all[rows]
            if converged and not any_modes:
                self._last_optimal = (raw.z, y_all)
            check = None
            if converged:
                if any_modes:
                    # Certified only with every |y| ≤ lim; the plan's multipliers of the
                    # exact-penalty problem are then OSQP's plus ρ̃ on rows above (−ρ̃
                    # below), the linear cost of the mode moved onto its row.
                    if not np.count_nonzero(np.abs(y) > lim):
                        y_rows = y_all.copy()
                        y_rows[rows] += self._rho * modes
                        check = self.kkt.check(raw.z, v.q, v.l, v.u, y_rows)
                else:
                    # All rows inside: OSQP's multipliers are the plan's; the check counts
                    # the rows with |y| > lim in the same call (the hot path of a calm loop).
                    check = self.kkt.check(raw.z, v.q, v.l, v.u, y_all)
                    if check.saturated:
                        check = None
            if check is not None:
                self.last_check = check
                if not check.passed:
                    _log.debug("hard attempt: KKT check failed %s", check)
                    if not _finite(raw.z):
                        ws.warm_start(z=np.zeros(raw.z.size))
                    break
                self._modes = modes
                self.certified += 1
                return (
                    self._certified(raw, modes, any_modes, l_in, u_in, iterations, solver_time),
                    True,
                )
            if iterations >= HARD_MAX_ITER:
                break
            new = modes
            if self._modes_allowed:
                up, down = y > lim, y < -lim
                new = modes.copy()
                new[(modes == 0) & up] = 1.0
                new[(modes == 0) & down] = -1.0
                new[(modes > 0) & down] = 0.0
                new[(modes < 0) & up] = 0.0
            if np.array_equal(new, modes):
                if converged:
                    break  # a converged plan whose multipliers ask for no change: not certified
                vectors_stale = False  # not converged yet: the same QP, more iterations
                continue
            # Warm start of the next mode QP: the same plan and total multipliers
            # (y + ρ̃·mode: a row moved onto its linear cost keeps its subgradient).
            ws.warm_start(z=raw.z, y=_shifted_duals(y_all, rows, self._rho, modes, new))
            modes = new
            any_modes = bool(np.count_nonzero(modes))
            vectors_stale = True
        if (
            self._finish is not None
            and raw is not None
            and raw.status in _ROUND_STATUSES
            and _finite(raw.z)
            and (finish if isinstance(finish, bool) else finish())
        ):
            finished = self._finish_from(raw, modes, l_in, u_in, iterations, solver_time)
            if finished is not None:
                return finished, True
        if self._modes_allowed:
            self._modes = modes
        if raw is None:  # no time left for even one solve
            raw = RawSolve(
                np.zeros(self._n_inputs),
                SolveStatus.TIME_LIMIT,
                TIME_LIMIT_STATUS_VAL,
                0,
                0.0,
                float("nan"),
            )
        return raw._replace(iterations=iterations, solver_time_s=solver_time), False

    def _finish_from(
        self,
        raw: RawSolve,
        modes: FloatArray,
        l_in: FloatArray,
        u_in: FloatArray,
        iterations: int,
        solver_time: float,
    ) -> RawSolve | None:
        """The active-set finish (:mod:`mpc.active_set`) from the last round's iterate: its
        certified plan (the KKT check passed) in the soft layout, or None."""
        finish = self._finish
        assert finish is not None
        v = self._vectors
        rows = self._state_rows
        y_rows = self._workspace.dual()
        y_rows[rows] += self._rho * modes
        state = finish.guess(v.maps.G @ raw.z, y_rows, v.l, v.u)
        result = finish.solve(v.q, v.l, v.u, state)
        if result is None:
            return None
        U, y = result
        check = self.kkt.check(U, v.q, v.l, v.u, y)
        self.last_check = check
        if not check.passed:
            _log.debug("active-set finish: KKT check failed %s", check)
            return None
        r = self._G_state @ U
        modes = np.zeros(r.size)
        modes[r > u_in + _MODE_TOL] = 1.0
        modes[r < l_in - _MODE_TOL] = -1.0
        self._modes = modes
        self.certified += 1
        self.finished += 1
        # The mode QP's objective at U, as _certified expects it (it swaps in the penalty).
        q_mode = v.q + self._G_state.T @ (self._rho * modes)
        objective = float(0.5 * U @ (v.maps.H @ U) + q_mode @ U)
        solved = raw._replace(
            z=U, status=SolveStatus.OPTIMAL, status_val=SOLVED_STATUS_VAL, objective=objective
        )
        return self._certified(solved, modes, True, l_in, u_in, iterations, solver_time)

    def _certified(
        self,
        raw: RawSolve,
        modes: FloatArray,
        any_modes: bool,
        l_in: FloatArray,
        u_in: FloatArray,
        iterations: int,
        solver_time: float,
    ) -> RawSolve:
        z = np.zeros(self._n_soft_vars)
        U = raw.z
        z[: self._n_inputs] = U
        objective = raw.objective
        if any_modes:
            r = self._G_state @ U  # scaled rows: d·x
            s = np.maximum(0.0, np.maximum(r - u_in, l_in - r))  # d times the violation
            z[self._n_inputs :] = s / self._d
            # The QP's linear term carries ρ̃·r on a row above (−ρ̃·r below); the soft
            # objective has the true penalty ρ̃ max(0, r − ũ, l̃ − r) instead, never negative
            # (an "above" row that ended slightly below its bound costs nothing, review S3).
            rho = self._rho
            objective += float(np.dot(rho, s) - np.dot(rho * modes, r))
        # All inside: the plan is within CERT_MAX_VIOLATION (in U) of every row; its slacks
        # and penalty are taken as zero.
        return raw._replace(
            z=z, objective=objective, iterations=iterations, solver_time_s=solver_time
        )
