"""The condensed QP of the online MPC: inputs only, parameters updated by matrix products.

For ``formulation="condensed"`` of :class:`mpc.OnlineMPC`. Eliminating the states with
``X = Φ x + Γ U + Λ e`` (``Λ_k = Σ_{j<k} A^j``, ``e`` the affine term) leaves

.. math::

    \\min_U ½ Uᵀ H U + (F θ)ᵀ U \\quad \\text{s.t.} \\quad G U ≤ w + S θ,
    \\qquad θ = (x, u_prev, x_s, u_s, e),

with ``H = 2(ΓᵀQ̄Γ + R̄)`` dense (``N n_u`` square) and only the hard constraint rows (inputs,
rates, hard state bounds). Every sample costs two small matrix-vector products (``Fθ``, ``Sθ``)
instead of the sparse form's slice writes, and OSQP then factorises an ``N n_u + n_c`` KKT
system instead of one of size ``(N + 1) n_x + N n_u + n_c``: for the pendulum at N = 50 (254
vs 50 variables) it runs several times faster. Soft state bounds are not offered here (they
need slack variables, i.e. the sparse form).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from mpc.condensed import hard_constraint_rows, prediction_matrices
from mpc.errors import InvalidParameter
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
    def n_variables(self) -> int:
        """``N n_u``."""
        return self.horizon * self.n_u

    def u(self, k: int) -> slice:
        """Entries of ``u_k``."""
        return slice(k * self.n_u, (k + 1) * self.n_u)

    @property
    def inputs(self) -> slice:
        """All inputs (the whole decision vector)."""
        return slice(0, self.n_variables)


@dataclass(frozen=True)
class CondensedMaps:
    """The matrices of the condensed problem.

    Attributes
    ----------
    H : ndarray, shape (N n_u, N n_u)
    F : ndarray, shape (N n_u, n_θ)
    G : ndarray, shape (n_c, N n_u)
    w : ndarray, shape (n_c,)
    S : ndarray, shape (n_c, n_θ)
    Phi, Gamma, Lam : ndarray
        Prediction matrices of ``X = Φ x + Γ U + Λ e``.
    """

    H: FloatArray
    F: FloatArray
    G: FloatArray
    w: FloatArray
    S: FloatArray
    Phi: FloatArray
    Gamma: FloatArray
    Lam: FloatArray


def condensed_maps(spec: MPCSpec) -> CondensedMaps:
    """Condense ``spec`` with the parameter ``θ = (x, u_prev, x_s, u_s, e)``.

    Raises
    ------
    InvalidParameter
        For soft state bounds.
    """
    if spec.uses_slacks:
        raise InvalidParameter(
            "formulation",
            "'sparse' for soft state constraints ('condensed' needs hard ones)",
            "condensed",
        )
    N, n_x, n_u = spec.horizon, spec.n_x, spec.n_u
    Phi, Gamma = prediction_matrices(spec.A, spec.B, N)
    Lam = np.zeros((N * n_x, n_x))
    acc = np.zeros((n_x, n_x))
    Ak = np.eye(n_x)
    for k in range(N):
        acc = acc + Ak
        Ak = spec.A @ Ak
        Lam[k * n_x : (k + 1) * n_x] = acc
    Qbar = np.kron(np.eye(N), spec.Q)
    Qbar[-n_x:, -n_x:] = spec.P_N
    Rbar = np.kron(np.eye(N), spec.R)
    ones_x = np.kron(np.ones((N, 1)), np.eye(n_x))
    ones_u = np.kron(np.ones((N, 1)), np.eye(n_u))
    GQ = Gamma.T @ Qbar
    F = np.hstack(
        [
            2.0 * GQ @ Phi,
            np.zeros((N * n_u, n_u)),
            -2.0 * GQ @ ones_x,
            -2.0 * Rbar @ ones_u,
            2.0 * GQ @ Lam,
        ]
    )
    H = 2.0 * (GQ @ Gamma + Rbar)
    n_theta = 3 * n_x + 2 * n_u
    free_response = np.zeros((N * n_x, n_theta))
    free_response[:, :n_x] = Phi
    free_response[:, n_theta - n_x :] = Lam
    u_prev_map = None
    if spec.has_rate_bounds:
        u_prev_map = np.zeros((n_u, n_theta))
        u_prev_map[:, n_x : n_x + n_u] = np.eye(n_u)
    G, w, S = hard_constraint_rows(spec, Gamma, free_response, u_prev_map)
    return CondensedMaps(
        H=0.5 * (H + H.T),
        F=F,
        G=G,
        w=w,
        S=S,
        Phi=Phi,
        Gamma=Gamma,
        Lam=Lam,
    )


def build_condensed(
    spec: MPCSpec,
) -> tuple[sp.csc_matrix, sp.csc_matrix, CondensedLayout, CondensedMaps]:
    """``P`` (dense upper triangle as CSC), ``A = G`` (CSC), the layout and the maps."""
    maps = condensed_maps(spec)
    n = maps.H.shape[0]
    P = sp.csc_matrix(np.triu(maps.H))
    # Keep the full dense upper-triangular pattern (explicit zeros) for Px updates.
    rows, cols = np.triu_indices(n)
    order = np.lexsort((rows, cols))
    P = sp.csc_matrix((maps.H[rows[order], cols[order]], (rows[order], cols[order])), shape=(n, n))
    A = sp.csc_matrix(maps.G)
    layout = CondensedLayout(n_u=spec.n_u, horizon=spec.horizon, n_constraints=maps.G.shape[0])
    return P, A, layout, maps


def condensed_hessian_data(maps: CondensedMaps) -> FloatArray:
    """Data of ``P`` in the pattern of :func:`build_condensed` (column-major upper triangle)."""
    return maps.H.T[np.tril_indices(maps.H.shape[0])]


class CondensedVectors:
    """``q = F θ``, ``u = w + S θ`` (``l = −∞``) with ``θ`` written part by part.

    Same setter names as :class:`mpc.qp_builder.QPVectors`; :meth:`refresh` computes the
    vectors from the current ``θ``.
    """

    def __init__(self, spec: MPCSpec, maps: CondensedMaps) -> None:
        self._spec, self.maps = spec, maps
        n_x, n_u = spec.n_x, spec.n_u
        self._sl = {
            "x": slice(0, n_x),
            "u_prev": slice(n_x, n_x + n_u),
            "x_s": slice(n_x + n_u, 2 * n_x + n_u),
            "u_s": slice(2 * n_x + n_u, 2 * n_x + 2 * n_u),
            "e": slice(2 * n_x + 2 * n_u, 3 * n_x + 2 * n_u),
        }
        self.theta = np.zeros(3 * n_x + 2 * n_u)
        self.q = np.zeros(maps.H.shape[0])
        self.l = np.full(maps.G.shape[0], -np.inf)
        self.u = maps.w.copy()

    def set_bounds(self, spec: MPCSpec) -> None:
        """Bounds live in ``w``: rebuild the maps (same rows required)."""
        self.maps = condensed_maps(spec)
        self._spec = spec

    refresh_weights = set_bounds

    def set_state(self, x: FloatArray) -> None:
        """``θ_x = x``."""
        self.theta[self._sl["x"]] = x

    def set_u_prev(self, u_prev: FloatArray) -> None:
        """``θ_u_prev``."""
        self.theta[self._sl["u_prev"]] = u_prev

    def set_target(self, x_s: FloatArray, u_s: FloatArray) -> None:
        """``θ_x_s``, ``θ_u_s``."""
        self.theta[self._sl["x_s"]] = x_s
        self.theta[self._sl["u_s"]] = u_s

    def set_affine(self, e: FloatArray) -> None:
        """``θ_e``."""
        self.theta[self._sl["e"]] = e

    def refresh(self) -> None:
        """Recompute ``q`` and ``u`` from ``θ``."""
        np.dot(self.maps.F, self.theta, out=self.q)
        np.dot(self.maps.S, self.theta, out=self.u)
        self.u += self.maps.w

    def states(self, U: FloatArray) -> FloatArray:
        """Predicted ``x_0..x_N`` for the plan ``U`` (flattened), shape (N + 1, n_x)."""
        spec, th = self._spec, self.theta
        x0 = th[self._sl["x"]]
        X = self.maps.Phi @ x0 + self.maps.Gamma @ U + self.maps.Lam @ th[self._sl["e"]]
        return np.vstack([x0, X.reshape(spec.horizon, spec.n_x)])

    def constant(self) -> float:
        """Cost terms independent of ``U`` (so that objective + constant = MPC cost)."""
        spec, th = self._spec, self.theta
        N = spec.horizon
        x0, x_s, u_s = th[self._sl["x"]], th[self._sl["x_s"]], th[self._sl["u_s"]]
        Xd = (self.maps.Phi @ x0 + self.maps.Lam @ th[self._sl["e"]]).reshape(N, -1) - x_s
        stage = sum(float(d @ spec.Q @ d) for d in Xd[:-1]) + float(Xd[-1] @ spec.P_N @ Xd[-1])
        d0 = x0 - x_s
        return float(d0 @ spec.Q @ d0 + stage + N * u_s @ spec.R @ u_s)
