"""Adaptive Stribeck friction estimate (the MACHA paper's regressor law).

The friction magnitude is linear in ``P = (f_s, f_c, f_v)``: ``φ(v) = S(v)ᵀ P`` with the
Stribeck regressor ``S(v)`` of :func:`plants.friction.stribeck_regressor`. The estimate follows

.. math::  \\dot{\\hat P} = Γ · S(v) · r,

with ``r`` a tracking-error signal that is positive when the body lags its reference in the
positive direction (e.g. ``r = ė + λ e``, ``e = x_ref − x``). It is integrated with forward
Euler at the controller sample time and projected onto ``[P_min, P_max]`` (default: ``P ≥ 0``)
so that the estimate cannot drift to a physically meaningless sign. The force on the body is
``F̂(v) = −S(v)ᵀ P̂``, so an estimator can be handed to :class:`mpc.FrictionFeedforward` as its
friction model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mpc.errors import InvalidParameter, NonFiniteInput
from mpc.validation import FloatArray, as_vector, symmetric_psd
from plants.friction import stribeck_regressor


@dataclass(frozen=True)
class EstimateHistory:
    """The logged estimates.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Times of the updates [s].
    P : ndarray, shape (n, 3)
        ``(f_s, f_c, f_v)`` after each update [N, N, N·s/m].
    """

    t: FloatArray
    P: FloatArray


class AdaptiveFrictionEstimator:
    """``P̂̇ = Γ S(v) r`` with projection and a logged history.

    Parameters
    ----------
    v_s : float
        Stribeck velocity [m/s] (or [rad/s]), > 0.
    delta : float
        Stribeck shape exponent, > 0.
    gain : array_like
        Γ (3 × 3, diagonal vector or scalar), positive semidefinite [N²/(m/s) units per r].
    initial : array_like, shape (3,)
        ``P̂(0)``.
    p_min, p_max : array_like, shape (3,)
        Projection bounds (default ``0`` and ``+inf``).

    Examples
    --------
    >>> est = AdaptiveFrictionEstimator(0.01, 2.0, gain=[0.1, 0.1, 0.1], initial=[0, 0, 0])
    >>> est.update(0.0, v=0.5, r=1.0, dt=0.01)   # S(0.5) ≈ (0, 1, 0.5)
    >>> np.round(est.parameters, 6).tolist()
    [0.0, 0.001, 0.0005]
    """

    def __init__(
        self,
        v_s: float,
        delta: float,
        *,
        gain: object,
        initial: object = (0.0, 0.0, 0.0),
        p_min: object = 0.0,
        p_max: object = np.inf,
    ) -> None:
        if not (np.isfinite(v_s) and v_s > 0):
            raise InvalidParameter("v_s", "a finite velocity > 0", v_s)
        if not (np.isfinite(delta) and delta > 0):
            raise InvalidParameter("delta", "a finite exponent > 0", delta)
        self.v_s, self.delta = float(v_s), float(delta)
        self.gain = symmetric_psd(gain, 3, "gain", definite=False)
        self.p_min = as_vector(p_min, 3, "p_min", allow_inf=True)
        self.p_max = as_vector(p_max, 3, "p_max", allow_inf=True)
        self._initial = np.clip(as_vector(initial, 3, "initial"), self.p_min, self.p_max)
        self.reset()

    def reset(self) -> None:
        """Back to ``P̂(0)``; clear the history."""
        self._P = self._initial.copy()
        self._t: list[float] = []
        self._history: list[FloatArray] = []

    @property
    def parameters(self) -> FloatArray:
        """Current ``P̂ = (f_s, f_c, f_v)``."""
        return self._P.copy()

    def regressor(self, v: float) -> FloatArray:
        """``S(v)``, shape (3,)."""
        return stribeck_regressor(v, self.v_s, self.delta)

    def update(self, t: float, *, v: float, r: float, dt: float) -> None:
        """One Euler step of the adaptation law at time ``t`` [s] over ``dt`` [s]."""
        for name, value in (("v", v), ("r", r), ("dt", dt), ("t", t)):
            if not np.isfinite(value):
                raise NonFiniteInput(name, value)
        if dt <= 0:
            raise InvalidParameter("dt", "a step > 0 [s]", dt)
        step = dt * (self.gain @ self.regressor(v)) * r
        self._P = np.clip(self._P + step, self.p_min, self.p_max)
        self._t.append(float(t))
        self._history.append(self._P.copy())

    def force(self, v: float) -> float:
        """Estimated friction force on the body ``F̂(v) = −S(v)ᵀ P̂`` [N]."""
        return -float(self.regressor(v) @ self._P)

    def history(self) -> EstimateHistory:
        """Every logged estimate."""
        if not self._t:
            return EstimateHistory(t=np.zeros(0), P=np.zeros((0, 3)))
        return EstimateHistory(t=np.asarray(self._t), P=np.vstack(self._history))
