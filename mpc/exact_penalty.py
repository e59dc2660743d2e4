"""The hard-constraint shortcut of an exact ℓ1 penalty (soft state bounds, condensed form).

With soft state bounds the MPC minimises ``J(U) + Σ ρ_i s_i`` subject to
``x_min − s ≤ x ≤ x_max + s``, ``s ≥ 0`` (:mod:`mpc.spec`). The exact-penalty theorem gives a
cheap certificate: if the same problem with the state bounds *hard* (no slacks) is feasible and
its multipliers ``y_i`` of the state rows satisfy ``|y_i| ≤ ρ_i``, then its plan with ``s = 0``
is the soft problem's solution (the soft KKT conditions hold with the slack-bound multipliers
``ρ_i − |y_i| ≥ 0``; a quadratic slack weight σ adds nothing at ``s = 0``).

The hard condensed QP has no slack columns and no ``s ≥ 0`` rows, whose multipliers ρ (large
against the Hessian) make ADMM on the soft QP inaccurate without polishing
(:mod:`mpc.osqp_`). On the rig runner's pendulum MPC with the slacks inactive the hard solve
takes ~2 iterations and ~18 µs of OSQP time where the polished soft solve takes ~72 µs, with the
same command to 1e-8 V. :class:`HardShortcut` holds that second OSQP workspace; while the soft
plan's slacks are active it is not tried (it would be infeasible or certify nothing).
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from mpc.condensed_qp import CondensedVectors, build_condensed, condensed_hessian_data
from mpc.osqp_ import OSQPSettings, OSQPWorkspace, RawSolve
from mpc.spec import MPCSpec
from mpc.status import SolveStatus

_log = logging.getLogger(__name__)

#: A multiplier within this fraction of ρ does not certify (ADMM's duals are approximate).
_MARGIN = 1e-3
#: Soft-plan slacks above this [state units] keep the shortcut off for the next sample.
SLACK_ACTIVE = 1e-9


#: Iteration cap of the hard attempt: certified solves take ~2–12 iterations on the pendulum;
#: one that has not converged by then is a transient the soft solve handles (and the cap
#: bounds the extra cost of trying first).
HARD_MAX_ITER = 50


def hard_settings(settings: OSQPSettings) -> OSQPSettings:
    """The settings of the hard attempt: the soft solve's, unpolished, at most
    :data:`HARD_MAX_ITER` iterations."""
    return dataclasses.replace(
        settings, polishing=False, max_iter=min(settings.max_iter, HARD_MAX_ITER)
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

    def update_settings(self, settings: OSQPSettings) -> None:
        """Follow a settings change of the soft solve."""
        self._workspace.update_settings(hard_settings(settings))

    def solve(self) -> tuple[RawSolve, bool]:
        """Solve the hard QP at the current ``θ``; return it and whether it is certified.

        Certified: ``OPTIMAL`` and every state-row multiplier below ρ; the returned ``z`` is
        then in the soft layout (zero slacks) and is the soft problem's solution. Otherwise the
        soft problem must be solved (its slacks are active, or the hard problem is
        infeasible); the returned solve still says what the attempt cost.
        """
        self.attempts += 1
        v = self._vectors
        v.refresh()
        ws = self._workspace
        ws.update_vectors(q=v.q, l=v.l, u=v.u)
        raw = ws.solve()
        if raw.status is not SolveStatus.OPTIMAL:
            if not np.isfinite(raw.z).all():
                ws.warm_start(z=np.zeros(raw.z.size))
            return raw, False
        y_all = ws.dual()
        self._last_optimal = (raw.z, y_all)
        if not (np.abs(y_all[self._state_rows]) <= self._limit).all():
            return raw, False
        self.certified += 1
        z = np.zeros(self._n_soft_vars)
        z[: self._n_inputs] = raw.z
        return raw._replace(z=z), True
