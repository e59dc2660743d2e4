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
commands within 1.4e-7 V of a tight solve. :class:`HardShortcut` holds their OSQP workspace;
when a solve is not certified, :class:`mpc.OnlineMPC` solves the soft QP (polished) as before.
With σ > 0 only the all-inside mode is used (the penalty is not linear on the other pieces).
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from mpc.condensed_qp import CondensedVectors, build_condensed, condensed_hessian_data
from mpc.osqp_ import OSQPSettings, OSQPWorkspace, RawSolve
from mpc.spec import MPCSpec
from mpc.status import SolveStatus
from mpc.validation import FloatArray

_log = logging.getLogger(__name__)

#: A multiplier within this fraction of ρ does not certify (ADMM's duals are approximate).
_MARGIN = 1e-3
#: Rounds of mode changes (rows moved between inside / above / below) per attempt.
MAX_ROUNDS = 3
#: A soft-solution row beyond its bound by more than this [state units] starts "above"/"below".
_MODE_TOL = 1e-9
#: Soft-plan slacks above this [state units] keep the shortcut off for the next sample.
SLACK_ACTIVE = 1e-9


#: Iteration cap of the hard attempt: certified solves take ~2–12 iterations on the pendulum;
#: one that has not converged by then is a transient the soft solve handles (and the cap
#: bounds the extra cost of trying first).
HARD_MAX_ITER = 50


#: Relative tolerance of the hard attempt at most this: with rows above/below their bounds the
#: linear cost carries ρ (1e3), and OSQP's relative dual tolerance scales with ‖q‖; at 1e-4 a
#: few certified commands were off by up to 0.4 V on the pendulum, at 1e-6 by ≤ 1.4e-7 V, for
#: the same median of 2 iterations.
HARD_EPS_REL = 1e-6


def hard_settings(settings: OSQPSettings) -> OSQPSettings:
    """The settings of the hard attempt: the soft solve's, unpolished, at most
    :data:`HARD_MAX_ITER` iterations and ``eps_rel`` at most :data:`HARD_EPS_REL`."""
    return dataclasses.replace(
        settings,
        polishing=False,
        max_iter=min(settings.max_iter, HARD_MAX_ITER),
        eps_rel=min(settings.eps_rel, HARD_EPS_REL),
    )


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
        P, A, layout, maps = build_condensed(hard)
        self._vectors = CondensedVectors(hard, maps, infinity)
        self._vectors.theta = soft_vectors.theta  # shared: one θ for both problems
        self._vectors.refresh()
        self._workspace = OSQPWorkspace(
            P, self._vectors.q, A, self._vectors.l, self._vectors.u, hard_settings(settings)
        )
        self._n_soft_vars = soft_vectors.q.size
        self._n_inputs = maps.H.shape[0]
        J = spec.bounded_states
        n_state_rows = spec.horizon * J.size
        # two_sided_rows puts the state rows last (input rows, rate rows, state rows).
        self._n_common = layout.n_constraints - n_state_rows
        self._state_rows = slice(self._n_common, layout.n_constraints)
        # The soft rows after the common ones (mpc.condensed_qp.condensed_maps): x − s ≤ x_max
        # where x_max is finite, x + s ≥ x_min where x_min is finite, then s ≥ 0.
        self._upper = np.isfinite(np.tile(spec.x_max[J], spec.horizon))
        self._lower = np.isfinite(np.tile(spec.x_min[J], spec.horizon))
        self._n_soft_rows = soft_vectors.l.size
        self._set_penalty(spec)
        self._G_state = np.ascontiguousarray(maps.G[self._state_rows])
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
        self._rho = np.tile(spec.soft_penalty[spec.bounded_states], spec.horizon)
        self._limit = (1.0 - _MARGIN) * self._rho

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
        yc = np.clip(y_hard[n:], -self._rho, self._rho)
        y = np.empty(self._n_soft_rows)
        y[:n] = y_hard[:n]
        n_up, n_lo = int(self._upper.sum()), int(self._lower.sum())
        y[n : n + n_up] = np.maximum(yc, 0.0)[self._upper]
        y[n + n_up : n + n_up + n_lo] = np.minimum(yc, 0.0)[self._lower]
        y[n + n_up + n_lo :] = np.abs(yc) - self._rho
        return z, y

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
        self._workspace.update_settings(hard_settings(settings))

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

    def solve(self) -> tuple[RawSolve, bool]:
        """Solve the hard-structured QP at the current ``θ``; return it and whether it is
        certified.

        Each state row is in a mode: inside (the hard row ``x_min ≤ x ≤ x_max``), above
        (``x ≥ x_max`` with the linear cost ``ρ (x − x_max)``) or below (``x ≤ x_min``, cost
        ``ρ (x_min − x)``); with σ = 0 these are the pieces of the ℓ1 penalty, and a solution
        whose state-row multipliers all satisfy ``|y| ≤ ρ`` satisfies the soft problem's
        optimality conditions (the subgradient of the penalty at a kink is ``[0, ρ]``). A row
        whose multiplier exceeds ρ changes mode and the QP is solved again, warm-started, up to
        :data:`MAX_ROUNDS` times and :data:`HARD_MAX_ITER` iterations in all. Certified: the
        returned ``z`` is in the soft layout (with the slacks) and is the soft problem's
        solution, the objective that of the soft problem. Otherwise the soft QP must be solved;
        the returned solve then says what the attempt cost.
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
        for _ in range(MAX_ROUNDS):
            if any_modes:
                q = v.q + self._G_state.T @ (self._rho * modes)
                l, u = v.l.copy(), v.u.copy()
                above, below = modes > 0, modes < 0
                l[rows] = np.where(above, u_in, np.where(below, -self._infinity, l_in))
                u[rows] = np.where(above, self._infinity, np.where(below, l_in, u_in))
            ws.update_vectors(q=q, l=l, u=u)
            raw = ws.solve()
            iterations += raw.iterations
            solver_time += raw.solver_time_s
            if raw.status is not SolveStatus.OPTIMAL:
                if not np.isfinite(raw.z).all():
                    ws.warm_start(z=np.zeros(raw.z.size))
                break
            y_all = ws.dual()
            y = y_all[rows]
            if not any_modes:
                self._last_optimal = (raw.z, y_all)
            if not np.count_nonzero(np.abs(y) > lim):
                self._modes = modes
                self.certified += 1
                return (
                    self._certified(raw, modes, any_modes, l_in, u_in, iterations, solver_time),
                    True,
                )
            if not self._modes_allowed:
                break
            up, down = y > lim, y < -lim
            new = modes.copy()
            new[(modes == 0) & up] = 1.0
            new[(modes == 0) & down] = -1.0
            new[(modes > 0) & down] = 0.0
            new[(modes < 0) & up] = 0.0
            if np.array_equal(new, modes) or iterations >= HARD_MAX_ITER:
                break
            modes = new
            any_modes = bool(np.count_nonzero(modes))
        if self._modes_allowed:
            self._modes = modes
        assert raw is not None
        return raw._replace(iterations=iterations, solver_time_s=solver_time), False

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
            r = self._G_state @ U
            z[self._n_inputs :] = np.maximum(0.0, np.maximum(r - u_in, l_in - r))
            above, below = modes > 0, modes < 0
            # The QP's linear term is ρ·r on a row above (−ρ·r below); the penalty is
            # ρ (r − x_max) (ρ (x_min − r)): add the constants.
            objective += float(
                -np.dot(self._rho[above], u_in[above]) + np.dot(self._rho[below], l_in[below])
            )
        return raw._replace(
            z=z, objective=objective, iterations=iterations, solver_time_s=solver_time
        )
