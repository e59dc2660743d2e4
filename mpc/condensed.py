"""The condensed (input-only) form of the MPC problem, parametrised by the state.

Eliminating the states with ``X = Φ x + Γ U`` (``X = (x_1, …, x_N)``, ``U = (u_0, …, u_{N−1})``,
``Φ_k = A^k``, ``Γ_{k,j} = A^{k−1−j} B`` for ``j < k``) turns the problem of :mod:`mpc.spec` with
hard (or no) state bounds and no affine term into the multiparametric QP

.. math::

    \\min_U \\; ½ Uᵀ H U + θᵀ Fᵀ U \\quad \\text{s.t.} \\quad G U ≤ w + S θ,

with the parameter ``θ = (x, u_prev, r)`` (``u_prev`` only with rate bounds, ``r`` only with
tracked outputs) and the target ``(x_s, u_s)`` a fixed linear function of ``r``. It is used by
:mod:`mpc.explicit` (offline mp-QP) and by dense peers such as DAQP. Soft state constraints
are not condensed (their slacks would enlarge the mp-QP); :class:`InvalidParameter` says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mpc.errors import InvalidParameter
from mpc.spec import MPCSpec
from mpc.target import TargetCalculator
from mpc.validation import FloatArray


@dataclass(frozen=True)
class CondensedQP:
    """``min ½UᵀHU + θᵀFᵀU + θᵀYθ`` s.t. ``G U ≤ w + S θ`` (see the module docstring).

    Attributes
    ----------
    H : ndarray, shape (N n_u, N n_u)
        Positive definite Hessian.
    F : ndarray, shape (N n_u, n_θ)
        Linear term ``f = F θ``.
    Y : ndarray, shape (n_θ, n_θ)
        Cost constant ``θᵀ Y θ`` (so that ½UᵀHU + θᵀFᵀU + θᵀYθ is the MPC cost).
    G : ndarray, shape (n_c, N n_u)
    w : ndarray, shape (n_c,)
    S : ndarray, shape (n_c, n_θ)
    n_x, n_u, n_r, horizon : int
    has_u_prev : bool
        Whether ``θ`` contains ``u_prev``.
    """

    H: FloatArray
    F: FloatArray
    Y: FloatArray
    G: FloatArray
    w: FloatArray
    S: FloatArray
    n_x: int
    n_u: int
    n_r: int
    horizon: int
    has_u_prev: bool

    @property
    def n_theta(self) -> int:
        """Length of the parameter ``θ``."""
        return self.n_x + (self.n_u if self.has_u_prev else 0) + self.n_r

    def theta(
        self, x: FloatArray, u_prev: FloatArray | None = None, reference: FloatArray | None = None
    ) -> FloatArray:
        """Assemble ``θ = (x, u_prev, r)`` (missing parts taken as zero)."""
        parts = [np.asarray(x, dtype=float).reshape(-1)]
        if self.has_u_prev:
            parts.append(np.zeros(self.n_u) if u_prev is None else np.asarray(u_prev, float))
        if self.n_r:
            parts.append(np.zeros(self.n_r) if reference is None else np.asarray(reference, float))
        return np.concatenate(parts)

    def cost(self, U: FloatArray, theta: FloatArray) -> float:
        """The MPC cost of the input sequence ``U`` (flattened) at ``θ``."""
        U = np.asarray(U, dtype=float).reshape(-1)
        return float(0.5 * U @ self.H @ U + theta @ self.F.T @ U + theta @ self.Y @ theta)


def prediction_matrices(A: FloatArray, B: FloatArray, N: int) -> tuple[FloatArray, FloatArray]:
    """``Φ`` (N n_x × n_x) and ``Γ`` (N n_x × N n_u) with ``(x_1..x_N) = Φ x_0 + Γ U``."""
    n_x, n_u = B.shape
    Phi = np.zeros((N * n_x, n_x))
    Gamma = np.zeros((N * n_x, N * n_u))
    Ak = np.eye(n_x)
    powers = [np.eye(n_x)]
    for k in range(N):
        Ak = A @ Ak
        Phi[k * n_x : (k + 1) * n_x] = Ak
        powers.append(Ak)
    for k in range(N):
        for j in range(k + 1):
            Gamma[k * n_x : (k + 1) * n_x, j * n_u : (j + 1) * n_u] = powers[k - j] @ B
    return Phi, Gamma


def hard_constraint_rows(
    spec: MPCSpec,
    Gamma: FloatArray,
    free_response: FloatArray,
    u_prev_map: FloatArray | None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The hard constraints of a condensed MPC as ``G U ≤ w + S θ``.

    With the predicted states ``X = Γ U + free_response · θ``, the rows are the input bounds,
    the rate bounds ``|u_k − u_{k−1}|`` (``u_{−1} = u_prev_map · θ``) and the hard state bounds;
    rows whose bound is infinite are dropped.

    Parameters
    ----------
    spec : MPCSpec
        Bounds and horizon.
    Gamma : ndarray, shape (N n_x, N n_u)
        Input-to-state prediction matrix.
    free_response : ndarray, shape (N n_x, n_θ)
        The stacked states' dependence on the parameter θ.
    u_prev_map : ndarray, shape (n_u, n_θ), or None
        Where ``u_prev`` sits in θ; ``None`` when there are no rate bounds.

    Returns
    -------
    G : ndarray, shape (m, N n_u)
    w : ndarray, shape (m,)
    S : ndarray, shape (m, n_θ)
    """
    N, n_x, n_u = spec.horizon, spec.n_x, spec.n_u
    n_theta = free_response.shape[1]
    rows_G: list[FloatArray] = []
    rows_w: list[FloatArray] = []
    rows_S: list[FloatArray] = []

    def add(G: FloatArray, w: FloatArray, S: FloatArray) -> None:
        keep = np.isfinite(w)
        rows_G.append(G[keep])
        rows_w.append(w[keep])
        rows_S.append(S[keep])

    I_U = np.eye(N * n_u)
    zero_S = np.zeros((N * n_u, n_theta))
    add(I_U, np.tile(spec.u_max, N), zero_S)
    add(-I_U, -np.tile(spec.u_min, N), zero_S)
    if u_prev_map is not None:
        D = I_U - np.eye(N * n_u, k=-n_u)
        S_up = np.zeros((N * n_u, n_theta))
        S_up[:n_u] = u_prev_map
        add(D, np.tile(spec.du_max, N), S_up)
        add(-D, -np.tile(spec.du_min, N), -S_up)
    J = spec.bounded_states
    if J.size:
        sel = np.kron(np.eye(N), np.eye(n_x)[J])
        SG, S_free = sel @ Gamma, sel @ free_response
        add(SG, np.tile(spec.x_max[J], N), -S_free)
        add(-SG, -np.tile(spec.x_min[J], N), S_free)
    return np.vstack(rows_G), np.concatenate(rows_w), np.vstack(rows_S)


def condense(spec: MPCSpec) -> CondensedQP:
    """Condense ``spec`` into a :class:`CondensedQP`.

    Raises
    ------
    InvalidParameter
        If ``spec`` has soft state constraints (with finite bounds) or an input target gain.
    """
    if spec.uses_slacks:
        raise InvalidParameter(
            "state_constraints",
            "'hard' (or no state bounds) for the condensed / explicit form",
            spec.state_constraints,
        )
    if spec.has_input_target_gain:
        raise InvalidParameter(
            "input_target_gain",
            "zero for the explicit (mp-QP) form; the online MPC accepts it",
            spec.input_target_gain.tolist(),
        )
    N, n_x, n_u, n_r = spec.horizon, spec.n_x, spec.n_u, spec.n_r
    has_u_prev = spec.has_rate_bounds
    n_theta = n_x + (n_u if has_u_prev else 0) + n_r
    Phi, Gamma = prediction_matrices(spec.A, spec.B, N)
    Qbar = np.kron(np.eye(N), spec.Q)
    Qbar[-n_x:, -n_x:] = spec.P_N
    Rbar = np.kron(np.eye(N), spec.R)
    # Target as a linear map of r: [x_s; u_s] = T⁺ [0; r].
    T_pinv = TargetCalculator(spec).T_pinv[:, n_x:]
    Mx, Mu = T_pinv[:n_x], T_pinv[n_x:]
    # Selectors of x, u_prev and r inside θ.
    Ex = np.zeros((n_x, n_theta))
    Ex[:, :n_x] = np.eye(n_x)
    Er = np.zeros((n_r, n_theta))
    if n_r:
        Er[:, n_theta - n_r :] = np.eye(n_r)
    Eup = np.zeros((n_u, n_theta))
    if has_u_prev:
        Eup[:, n_x : n_x + n_u] = np.eye(n_u)
    Xs = np.kron(np.ones((N, 1)), Mx) @ Er  # stacked x_s as a map of θ
    Us = np.kron(np.ones((N, 1)), Mu) @ Er
    x0_err = Ex - Mx @ Er  # x_0 − x_s
    Xdev = Phi @ Ex - Xs  # X − X_s = Xdev θ + Γ U
    H = 2.0 * (Gamma.T @ Qbar @ Gamma + Rbar)
    H = 0.5 * (H + H.T)
    F = 2.0 * (Gamma.T @ Qbar @ Xdev - Rbar @ Us)
    Y = Xdev.T @ Qbar @ Xdev + Us.T @ Rbar @ Us + x0_err.T @ spec.Q @ x0_err
    G, w, S = hard_constraint_rows(spec, Gamma, Phi @ Ex, Eup if has_u_prev else None)
    return CondensedQP(
        H=H,
        F=F,
        Y=0.5 * (Y + Y.T),
        G=G,
        w=w,
        S=S,
        n_x=n_x,
        n_u=n_u,
        n_r=n_r,
        horizon=N,
        has_u_prev=has_u_prev,
    )
