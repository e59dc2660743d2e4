"""The condensed QP of the online MPC: inputs only, parameters updated by matrix products.

For ``formulation="condensed"`` of :class:`mpc.OnlineMPC`. Eliminating the states with
``X = Φ x + Γ U + Λ e`` (``Λ_k = Σ_{j<k} A^j``, ``e`` the affine term) leaves

.. math::

    \\min_U ½ Uᵀ H U + (F θ)ᵀ U \\quad \\text{s.t.} \\quad
    w_l + S θ ≤ G U ≤ w_u + S θ, \\qquad θ = (x, u_prev, x_s, u_s, e),

with ``H = 2(ΓᵀQ̄Γ + R̄)`` dense (``N n_u`` square; the cross terms of a moving input target,
:mod:`mpc.spec`, included) and the hard constraint rows, each two-sided (inputs ``u_k``, rates
``u_k − u_{k−1}``, hard state bounds ``x_k``), so a box is one row, not two. Every sample costs one matrix-vector product ``Fθ`` (and ``Sθ`` only when some
bound depends on θ: rate bounds, state bounds) instead of the sparse form's slice writes, and
OSQP factorises an ``N n_u + n_c`` KKT system instead of one of size
``(N + 1) n_x + N n_u + n_c``: for the pendulum at N = 50 (50 variables and 50 rows instead of
254 and 254) an ADMM iteration costs about half as much.

Soft state bounds keep their slacks as variables after ``U`` (one-sided rows
``x_k ∓ s_k`` against the finite bounds, ``s ≥ 0``). This is exact (same plan, slacks and cost
as the sparse form at tight tolerances). ADMM alone converges badly on it (every inactive
slack's ``s ≥ 0`` row carries the multiplier ρ, large against ``H``: command errors of 1e-2–1 V
at eps 1e-4), so the soft preset polishes (:meth:`mpc.OSQPSettings.control` with
``soft_state_bounds=True``), which makes the polished solves exact (median |Δu| ~1e-9 V
against a tight solve with the slacks active), and :class:`mpc.OnlineMPC` tries certified
slack-free solves first (:mod:`mpc.exact_penalty`). ``formulation="auto"`` condenses soft problems
unless ρ is very large against the smallest curvature of ``H``
(:data:`mpc.online.CONDENSED_SOFT_MAX_PENALTY_RATIO`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from mpc.condensed import prediction_matrices
from mpc.spec import MPCSpec
from mpc.validation import FloatArray


@dataclass(frozen=True)
class CondensedLayout:
    """Positions in the condensed QP (same names as :class:`mpc.indexing.QPLayout`)."""

    n_u: int
    horizon: int
    n_constraints: int
    has_slacks: bool = False
    n_bounded: int = 0

    @property
    def n_slack_vars(self) -> int:
        """``N n_bounded`` with soft state bounds, else 0."""
        return self.horizon * self.n_bounded if self.has_slacks else 0

    @property
    def n_variables(self) -> int:
        """``N n_u`` plus the slacks."""
        return self.horizon * self.n_u + self.n_slack_vars

    def u(self, k: int) -> slice:
        """Entries of ``u_k``."""
        return slice(k * self.n_u, (k + 1) * self.n_u)

    @property
    def inputs(self) -> slice:
        """All inputs ``U = (u_0, …, u_{N−1})`` (the start of the decision vector)."""
        return slice(0, self.horizon * self.n_u)

    @property
    def slacks(self) -> slice:
        """All slacks ``(s_1, …, s_N)``, after the inputs."""
        start = self.horizon * self.n_u
        return slice(start, start + self.n_slack_vars)


@dataclass(frozen=True)
class CondensedMaps:
    """The matrices of the condensed problem.

    Attributes
    ----------
    H : ndarray, shape (N n_u, N n_u)
    F : ndarray, shape (N n_u, n_θ)
    Y : ndarray, shape (n_θ, n_θ)
        Cost constant ``θᵀ Y θ`` (the MPC cost is ``½UᵀHU + θᵀFᵀU + θᵀYθ``).
    G : ndarray, shape (n_c, N n_u)
        Input columns of the rows.
    G_s : ndarray, shape (n_c, n_s)
        Slack columns of the rows (``n_s = N·n_bounded`` with soft state bounds, else 0).
    w_l, w_u : ndarray, shape (n_c,)
        Constant parts of the row bounds (±inf where a row is one-sided).
    S : ndarray, shape (n_c, n_θ)
        Dependence of both row bounds on θ.
    slack_cost : ndarray, shape (n_s,)
        ℓ1 weights ρ of the slacks (their linear cost).
    slack_quadratic : float
        σ (the slack Hessian is ``2σ I``).
    Phi, Gamma, Lam : ndarray
        Prediction matrices of ``X = Φ x + Γ U + Λ e``.
    """

    H: FloatArray
    F: FloatArray
    Y: FloatArray
    G: FloatArray
    G_s: FloatArray
    w_l: FloatArray
    w_u: FloatArray
    S: FloatArray
    slack_cost: FloatArray
    slack_quadratic: float
    Phi: FloatArray
    Gamma: FloatArray
    Lam: FloatArray


def condensed_maps(spec: MPCSpec) -> CondensedMaps:
    """Condense ``spec`` with the parameter ``θ = (x, u_prev, x_s, u_s, e)``.

    Soft state bounds keep their slacks as decision variables after ``U``: the rows
    ``x_k ≤ x_max + s_k`` and ``x_k ≥ x_min − s_k`` (one-sided, only where the bound is finite)
    and ``s_k ≥ 0``, with the cost ``ρᵀ s_k + σ‖s_k‖²`` of :mod:`mpc.spec`.
    """
    N, n_x, n_u = spec.horizon, spec.n_x, spec.n_u
    Phi, Gamma = prediction_matrices(spec.A, spec.B, N)
    Lam = np.zeros((N * n_x, n_x))
    acc = np.zeros((n_x, n_x))
    Ak = np.eye(n_x)
    for k in range(N):
        acc = acc + Ak
        Ak = spec.A @ Ak
        Lam[k * n_x : (k + 1) * n_x] = acc
    n_theta = 3 * n_x + 2 * n_u
    Q_w, S_w, R_w = spec.stage_weights  # stage cost [dx; du]ᵀ W [dx; du] (mpc.spec)
    Qbar = np.kron(np.eye(N), Q_w)  # on X = (x_1..x_N); x_N gets the terminal weight
    Qbar[-n_x:, -n_x:] = spec.P_N
    Rbar = np.kron(np.eye(N), R_w)
    Cbar = np.zeros((N * n_x, N * n_u))  # cross terms of x_k (k = 1..N−1) with u_k
    for k in range(1, N):
        Cbar[(k - 1) * n_x : k * n_x, k * n_u : (k + 1) * n_u] = S_w
    # Selectors of θ = (x, u_prev, x_s, u_s, e): X − X_s = Γ U + D θ, U_s = E_us θ,
    # x_0 − x_s = E_x0 θ; E_0 picks u_0 out of U.
    ones_x = np.kron(np.ones((N, 1)), np.eye(n_x))
    ones_u = np.kron(np.ones((N, 1)), np.eye(n_u))
    D = np.hstack([Phi, np.zeros((N * n_x, n_u)), -ones_x, np.zeros((N * n_x, n_u)), Lam])
    E_us = np.zeros((N * n_u, n_theta))
    E_us[:, 2 * n_x + n_u : 2 * n_x + 2 * n_u] = ones_u
    E_x0 = np.zeros((n_x, n_theta))
    E_x0[:, :n_x] = np.eye(n_x)
    E_x0[:, n_x + n_u : 2 * n_x + n_u] = -np.eye(n_x)
    E_0 = np.zeros((n_u, N * n_u))
    E_0[:, :n_u] = np.eye(n_u)
    GQ = Gamma.T @ Qbar
    H = 2.0 * (GQ @ Gamma + Rbar + Gamma.T @ Cbar + Cbar.T @ Gamma)
    F = 2.0 * (GQ @ D - Gamma.T @ Cbar @ E_us + Cbar.T @ D - Rbar @ E_us + E_0.T @ S_w.T @ E_x0)
    Y = (
        E_x0.T @ Q_w @ E_x0
        + D.T @ Qbar @ D
        - 2.0 * D.T @ Cbar @ E_us
        + E_us.T @ Rbar @ E_us
        - 2.0 * E_x0.T @ S_w @ E_0 @ E_us
    )
    free_response = np.zeros((N * n_x, n_theta))
    free_response[:, :n_x] = Phi
    free_response[:, n_theta - n_x :] = Lam
    u_prev_map = None
    if spec.has_rate_bounds:
        u_prev_map = np.zeros((n_u, n_theta))
        u_prev_map[:, n_x : n_x + n_u] = np.eye(n_u)
    soft = spec.uses_slacks
    G, w_l, w_u, S = two_sided_rows(spec, Gamma, free_response, u_prev_map, state_rows=not soft)
    J = spec.bounded_states
    n_s = N * J.size if soft else 0
    G_s = np.zeros((G.shape[0], n_s))
    slack_cost = np.tile(spec.soft_penalty[J], N) if soft else np.zeros(0)
    if soft:
        sel = np.kron(np.eye(N), np.eye(n_x)[J])
        SG, S_x = sel @ Gamma, -sel @ free_response
        I_s, inf_s = np.eye(n_s), np.full(n_s, np.inf)
        x_max, x_min = np.tile(spec.x_max[J], N), np.tile(spec.x_min[J], N)
        up, lo = np.isfinite(x_max), np.isfinite(x_min)
        blocks = [
            (G, G_s, w_l, w_u, S),
            (SG[up], -I_s[up], -inf_s[up], x_max[up], S_x[up]),  # x_k − s_k ≤ x_max
            (SG[lo], I_s[lo], x_min[lo], inf_s[lo], S_x[lo]),  # x_k + s_k ≥ x_min
            (np.zeros((n_s, N * n_u)), I_s, np.zeros(n_s), inf_s, np.zeros((n_s, n_theta))),
        ]
        G, G_s, w_l, w_u, S = (np.concatenate([b[i] for b in blocks]) for i in range(5))
    return CondensedMaps(
        H=0.5 * (H + H.T),
        F=F,
        Y=0.5 * (Y + Y.T),
        G=G,
        G_s=G_s,
        w_l=w_l,
        w_u=w_u,
        S=S,
        slack_cost=slack_cost,
        slack_quadratic=float(spec.soft_quadratic) if soft else 0.0,
        Phi=Phi,
        Gamma=Gamma,
        Lam=Lam,
    )


def two_sided_rows(
    spec: MPCSpec,
    Gamma: FloatArray,
    free_response: FloatArray,
    u_prev_map: FloatArray | None,
    *,
    state_rows: bool = True,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The hard constraints as two-sided rows ``w_l + S θ ≤ G U ≤ w_u + S θ``.

    With ``X = Γ U + free_response · θ``: the input rows ``u_min ≤ u_k ≤ u_max``, the rate rows
    ``du_min ≤ u_k − u_{k−1} ≤ du_max`` (``u_{−1} = u_prev_map · θ``) and the hard state rows
    ``x_min ≤ x_k ≤ x_max``; a row whose two bounds are both infinite is dropped.

    Parameters
    ----------
    spec : MPCSpec
    Gamma : ndarray, shape (N n_x, N n_u)
    free_response : ndarray, shape (N n_x, n_θ)
    u_prev_map : ndarray, shape (n_u, n_θ), or None
        ``None`` when there are no rate bounds.
    state_rows : bool
        Include the state-bound rows (False when they are soft and built with slacks).

    Returns
    -------
    G : ndarray, shape (m, N n_u)
    w_l, w_u : ndarray, shape (m,)
    S : ndarray, shape (m, n_θ)
    """
    N, n_x, n_u = spec.horizon, spec.n_x, spec.n_u
    n_theta = free_response.shape[1]
    blocks: list[tuple[FloatArray, FloatArray, FloatArray, FloatArray]] = []

    def add(G: FloatArray, lo: FloatArray, hi: FloatArray, S: FloatArray) -> None:
        keep = np.isfinite(lo) | np.isfinite(hi)
        blocks.append((G[keep], lo[keep], hi[keep], S[keep]))

    I_U = np.eye(N * n_u)
    add(I_U, np.tile(spec.u_min, N), np.tile(spec.u_max, N), np.zeros((N * n_u, n_theta)))
    if u_prev_map is not None:
        S_up = np.zeros((N * n_u, n_theta))
        S_up[:n_u] = u_prev_map
        D = I_U - np.eye(N * n_u, k=-n_u)
        add(D, np.tile(spec.du_min, N), np.tile(spec.du_max, N), S_up)
    J = spec.bounded_states
    if J.size and state_rows:
        sel = np.kron(np.eye(N), np.eye(n_x)[J])
        add(sel @ Gamma, np.tile(spec.x_min[J], N), np.tile(spec.x_max[J], N), -sel @ free_response)
    G, w_l, w_u, S = (np.concatenate([b[i] for b in blocks]) for i in range(4))
    return G, w_l, w_u, S


def build_condensed(
    spec: MPCSpec,
) -> tuple[sp.csc_matrix, sp.csc_matrix, CondensedLayout, CondensedMaps]:
    """``P`` (CSC upper triangle), ``A = [G, G_s]`` (CSC), the layout and the maps.

    ``P = blkdiag(H, 2σ I)``: the full dense upper triangle of ``H`` and the slack diagonal
    are kept in the pattern (explicit zeros) so that weight changes are data-only updates.
    """
    maps = condensed_maps(spec)
    n_U, n_s = maps.H.shape[0], maps.G_s.shape[1]
    n = n_U + n_s
    rows, cols = np.triu_indices(n_U)
    order = np.lexsort((rows, cols))
    rows = np.concatenate([rows[order], n_U + np.arange(n_s)])
    cols = np.concatenate([cols[order], n_U + np.arange(n_s)])
    indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=n))])
    P = sp.csc_matrix((condensed_hessian_data(maps), rows, indptr), shape=(n, n))
    A = sp.csc_matrix(np.hstack([maps.G, maps.G_s]))
    A.eliminate_zeros()
    layout = CondensedLayout(
        n_u=spec.n_u,
        horizon=spec.horizon,
        n_constraints=maps.G.shape[0],
        has_slacks=n_s > 0,
        n_bounded=int(spec.bounded_states.size),
    )
    return P, A, layout, maps


def condensed_hessian_data(maps: CondensedMaps) -> FloatArray:
    """Data of ``P`` in the pattern of :func:`build_condensed` (column-major upper triangle)."""
    upper = maps.H.T[np.tril_indices(maps.H.shape[0])]
    return np.concatenate([upper, np.full(maps.G_s.shape[1], 2.0 * maps.slack_quadratic)])


class CondensedVectors:
    """``q = F θ``, ``l = w_l + S θ``, ``u = w_u + S θ`` with ``θ`` written part by part.

    Same setter names as :class:`mpc.qp_builder.QPVectors`; :meth:`refresh` computes the
    vectors from the current ``θ``. The bounds are kept clipped to ``±infinity`` (OSQP's
    infinity), and :attr:`bounds_vary` says whether they depend on θ at all (not with input
    bounds only), so that the control loop sends OSQP only what changed.

    Parameters
    ----------
    spec : MPCSpec
    maps : CondensedMaps
    infinity : float
        The solver's infinity (``OSQP_INFTY``); infinite bounds are stored as ``±infinity``.
    """

    def __init__(self, spec: MPCSpec, maps: CondensedMaps, infinity: float = np.inf) -> None:
        self._spec = spec
        self._infinity = float(infinity)
        n_x, n_u = spec.n_x, spec.n_u
        self._sl = {
            "x": slice(0, n_x),
            "u_prev": slice(n_x, n_x + n_u),
            "x_s": slice(n_x + n_u, 2 * n_x + n_u),
            "u_s": slice(2 * n_x + n_u, 2 * n_x + 2 * n_u),
            "e": slice(2 * n_x + 2 * n_u, 3 * n_x + 2 * n_u),
        }
        self._sl_x, self._sl_u_prev = self._sl["x"], self._sl["u_prev"]  # set every sample
        self.theta = np.zeros(3 * n_x + 2 * n_u)
        n_U = maps.H.shape[0]
        self.q = np.zeros(n_U + maps.G_s.shape[1])
        self._q_inputs = self.q[:n_U]  # a view: F θ is written into it in place
        self._s = np.zeros(maps.G.shape[0])
        self._use_maps(maps)

    def _use_maps(self, maps: CondensedMaps) -> None:
        inf = self._infinity
        self.maps = maps
        self._w_l = np.clip(maps.w_l, -inf, inf)
        self._w_u = np.clip(maps.w_u, -inf, inf)
        # An infinite side stays infinite whatever θ is: its rows of S do not apply.
        self._inf_l = np.flatnonzero(~np.isfinite(maps.w_l))
        self._inf_u = np.flatnonzero(~np.isfinite(maps.w_u))
        self.bounds_vary = bool(np.any(maps.S))
        self._S = maps.S if self.bounds_vary else None
        self.l = self._w_l.copy()
        self.u = self._w_u.copy()
        self.q[maps.H.shape[0] :] = maps.slack_cost

    def set_bounds(self, spec: MPCSpec) -> None:
        """Bounds live in ``w_l, w_u``: rebuild the maps (same rows required)."""
        self._use_maps(condensed_maps(spec))
        self._spec = spec

    refresh_weights = set_bounds

    def set_state(self, x: FloatArray) -> None:
        """``θ_x = x``."""
        self.theta[self._sl_x] = x

    def set_u_prev(self, u_prev: FloatArray) -> None:
        """``θ_u_prev``."""
        self.theta[self._sl_u_prev] = u_prev

    def set_target(self, x_s: FloatArray, u_s: FloatArray) -> None:
        """``θ_x_s``, ``θ_u_s``."""
        self.theta[self._sl["x_s"]] = x_s
        self.theta[self._sl["u_s"]] = u_s

    def set_affine(self, e: FloatArray) -> None:
        """``θ_e``."""
        self.theta[self._sl["e"]] = e

    def refresh(self) -> None:
        """Recompute ``q`` (and, if :attr:`bounds_vary`, ``l`` and ``u``) from ``θ``."""
        np.dot(self.maps.F, self.theta, out=self._q_inputs)
        if self._S is not None:
            s = self._s
            np.dot(self._S, self.theta, out=s)
            np.add(self._w_l, s, out=self.l)
            np.add(self._w_u, s, out=self.u)
            if self._inf_l.size:
                self.l[self._inf_l] = -self._infinity
            if self._inf_u.size:
                self.u[self._inf_u] = self._infinity

    def states(self, U: FloatArray) -> FloatArray:
        """Predicted ``x_0..x_N`` for the plan ``U`` (flattened), shape (N + 1, n_x)."""
        spec, th = self._spec, self.theta
        x0 = th[self._sl["x"]]
        X = self.maps.Phi @ x0 + self.maps.Gamma @ U + self.maps.Lam @ th[self._sl["e"]]
        return np.vstack([x0, X.reshape(spec.horizon, spec.n_x)])

    def constant(self) -> float:
        """Cost terms independent of ``U`` (so that objective + constant = MPC cost)."""
        th = self.theta
        return float(th @ self.maps.Y @ th)
