"""Steady-state target calculation for offset-free setpoint tracking.

For the reference ``r`` (tracked outputs) and the affine model term ``e`` (an estimated input
disturbance ``B d̂``, or zero), the target solves

.. math::

    \\begin{bmatrix} A − I & B \\\\ C_r & D_r \\end{bmatrix}
    \\begin{bmatrix} x_s \\\\ u_s \\end{bmatrix} = \\begin{bmatrix} −e \\\\ r \\end{bmatrix},

i.e. ``x_s`` is an equilibrium with input ``u_s`` whose tracked outputs equal ``r``. When the
system has more unknowns than equations, the minimum-norm solution is taken (documented, not
silent); when it has no exact solution the target is rejected with :class:`InfeasibleTarget`.
The solution is a fixed linear map of ``(−e, r)`` (a pseudo-inverse computed once), so the
per-sample cost is one small matrix-vector product.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from mpc.errors import InfeasibleTarget
from mpc.spec import MPCSpec
from mpc.validation import FloatArray

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SteadyState:
    """A steady-state target.

    Attributes
    ----------
    x_s : ndarray, shape (n_x,)
    u_s : ndarray, shape (n_u,)
    """

    x_s: FloatArray
    u_s: FloatArray


class TargetCalculator:
    """Map references to steady states for one :class:`MPCSpec`.

    Parameters
    ----------
    spec : MPCSpec
    rtol : float
        Relative residual above which the target equations count as unsolvable.

    Raises
    ------
    InfeasibleTarget
        From :meth:`compute`, if no steady state reaches ``r`` or if it violates a hard bound
        (input bounds; state bounds).

    Examples
    --------
    >>> import control, numpy as np
    >>> from mpc.spec import MPCSpec
    >>> sys = control.ss([[1.0, 0.1], [0.0, 1.0]], [[0.0], [0.1]], [[1.0, 0.0]], [[0.0]], 0.1)
    >>> spec = MPCSpec.from_model(sys, 5, 1.0, 1.0, tracked_outputs=[0], u_min=-1, u_max=1)
    >>> TargetCalculator(spec).compute(np.array([0.5])).x_s.tolist()
    [0.5, 0.0]
    """

    def __init__(self, spec: MPCSpec, *, rtol: float = 1e-9) -> None:
        self.spec = spec
        n_x, n_u = spec.n_x, spec.n_u
        self.T = np.block([[spec.A - np.eye(n_x), spec.B], [spec.C_r, spec.D_r]])
        self.T_pinv = np.linalg.pinv(self.T)
        rank = np.linalg.matrix_rank(self.T)
        self.unique = rank == n_x + n_u
        if not self.unique:
            _log.info(
                "target equations have rank %d < %d unknowns: using the minimum-norm steady state",
                rank,
                n_x + n_u,
            )
        self.rtol = rtol
        self._rhs = np.zeros(n_x + spec.n_r)
        # Square and of full rank: T⁺ is the inverse and the residual is rounding only, so the
        # per-sample residual check (two products and norms, ~10 µs) is skipped.
        self._exact = self.unique and self.T.shape[0] == self.T.shape[1]
        eps = 1e-9  # bound tolerance of the steady state
        self._lo = np.concatenate([spec.x_min, spec.u_min]) - eps
        self._hi = np.concatenate([spec.x_max, spec.u_max]) + eps

    def compute(self, reference: FloatArray, affine: FloatArray | None = None) -> SteadyState:
        """Steady state for the reference ``r`` (shape (n_r,)) and affine term ``e`` (n_x,)."""
        spec = self.spec
        n_x = spec.n_x
        rhs = self._rhs
        rhs[:n_x] = 0.0 if affine is None else -affine
        rhs[n_x:] = reference
        sol = self.T_pinv @ rhs
        if not self._exact:
            residual = float(np.linalg.norm(self.T @ sol - rhs))
            if residual > self.rtol * max(1.0, float(np.linalg.norm(rhs))):
                raise InfeasibleTarget(
                    reference, "the model has no steady state with these tracked outputs", residual
                )
        x_s, u_s = sol[:n_x], sol[n_x:]
        # One pass over (x_s, u_s) on the hot path (a NaN fails it too); the messages below.
        if np.count_nonzero((sol >= self._lo) & (sol <= self._hi)) == sol.size:
            return SteadyState(x_s=x_s.copy(), u_s=u_s.copy())
        eps = 1e-9
        if np.any(u_s < spec.u_min - eps) or np.any(u_s > spec.u_max + eps):
            raise InfeasibleTarget(
                reference,
                f"the steady input u_s = {u_s.tolist()} violates the input bounds "
                f"[{spec.u_min.tolist()}, {spec.u_max.tolist()}]",
            )
        if np.any(x_s < spec.x_min - eps) or np.any(x_s > spec.x_max + eps):
            raise InfeasibleTarget(
                reference,
                f"the steady state x_s = {x_s.tolist()} violates the state bounds",
            )
        return SteadyState(x_s=x_s.copy(), u_s=u_s.copy())

    def saturated(self, reference: FloatArray, affine: FloatArray | None = None) -> SteadyState:
        """The closest admissible steady state when :meth:`compute` has none.

        ``u_s`` is the unconstrained target input clipped to the input bounds; ``x_s`` is then
        the least-squares solution of ``(A − I) x_s = −B u_s − e``, ``C_r x_s = r − D_r u_s``
        (the equilibrium equations weighted like the tracking ones), clipped to the state
        bounds. It never raises; the tracked outputs then miss ``r``.
        """
        spec = self.spec
        n_x = spec.n_x
        rhs = self._rhs
        rhs[:n_x] = 0.0 if affine is None else -affine
        rhs[n_x:] = reference
        u_s = np.clip((self.T_pinv @ rhs)[n_x:], spec.u_min, spec.u_max)
        M = np.vstack([spec.A - np.eye(n_x), spec.C_r])
        b = rhs - np.concatenate([spec.B @ u_s, spec.D_r @ u_s])
        x_s = np.linalg.lstsq(M, b, rcond=None)[0]
        return SteadyState(x_s=np.clip(x_s, spec.x_min, spec.x_max), u_s=u_s)
