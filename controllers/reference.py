"""Reference trajectories with consistent derivatives, for the laws that need x_d, ẋ_d, ẍ_d.

The MACHA paper applies "a step function filtered by a first order filter of time-constant
1.5 s"; :class:`FilteredStep` is that signal in closed form, so position, velocity and
acceleration are exact derivatives of one another (no numerical differentiation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from controllers._checks import finite_float, positive_float


@dataclass(frozen=True)
class ReferenceSample:
    """A reference and its first two time derivatives at one instant.

    Attributes
    ----------
    position : float
        x_d [m] (or [rad]).
    velocity : float
        ẋ_d [m/s].
    acceleration : float
        ẍ_d [m/s²].
    """

    position: float
    velocity: float
    acceleration: float


@dataclass(frozen=True)
class FilteredStep:
    r"""A step from ``start`` to ``target`` at ``step_time_s`` through a first-order lag.

    For ``t ≥ t_0`` with ``Δ = target − start`` and ``τ = time_constant_s``:

    .. math::

        x_d = \text{target} - Δ\,e^{-(t - t_0)/τ}, \quad
        \dot x_d = \frac{Δ}{τ} e^{-(t - t_0)/τ}, \quad
        \ddot x_d = -\frac{Δ}{τ^2} e^{-(t - t_0)/τ},

    and ``(start, 0, 0)`` before ``t_0``. ẋ_d jumps by Δ/τ at t_0 (a lag of a step has a kink);
    that is the paper's signal.

    Parameters
    ----------
    start : float
        Value before the step [m].
    target : float
        Final value [m].
    time_constant_s : float
        τ [s] > 0 (1.5 s in the MACHA paper).
    step_time_s : float
        t_0 [s].

    Examples
    --------
    >>> ref = FilteredStep(start=0.0, target=0.8, time_constant_s=1.5)
    >>> s = ref(1.5)
    >>> round(s.position, 4), round(s.velocity, 4), round(s.acceleration, 4)
    (0.5057, 0.1962, -0.1308)
    """

    start: float
    target: float
    time_constant_s: float
    step_time_s: float = 0.0

    def __post_init__(self) -> None:
        finite_float(self.start, "start")
        finite_float(self.target, "target")
        positive_float(self.time_constant_s, "time_constant_s")
        finite_float(self.step_time_s, "step_time_s")

    def __call__(self, t: float) -> ReferenceSample:
        """The reference at time ``t`` [s]."""
        if t < self.step_time_s:
            return ReferenceSample(float(self.start), 0.0, 0.0)
        delta = self.target - self.start
        tau = self.time_constant_s
        decay = math.exp(-(t - self.step_time_s) / tau)
        return ReferenceSample(
            position=self.target - delta * decay,
            velocity=delta / tau * decay,
            acceleration=-delta / tau**2 * decay,
        )
