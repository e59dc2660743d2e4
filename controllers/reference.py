"""Reference trajectories with consistent derivatives, for the laws that need x_d, ẋ_d, ẍ_d.

The MACHA paper applies "a step function filtered by a first order filter of time-constant
1.5 s"; :class:`FilteredStep` is that signal in closed form, so position, velocity and
acceleration are exact derivatives of one another (no numerical differentiation).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

from controllers._checks import finite_float, positive_float
from controllers.law_errors import InvalidParameter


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


@dataclass(frozen=True)
class FilteredStepSequence:
    r"""Steps to successive levels, each through the same first-order lag (superposition).

    With levels :math:`x_1, x_2, \dots` reached at the step times :math:`t_1 < t_2 < \dots`,
    :math:`\Delta_k = x_k - x_{k-1}` (:math:`x_0` = ``start``):

    .. math::

        x_d(t) = x_0 + \sum_{t_k \le t} \Delta_k\big(1 - e^{-(t - t_k)/τ}\big),

    the response of the lag to the staircase, so x_d, ẋ_d, ẍ_d stay consistent across steps
    even when a step comes before the previous one has settled. The MACHA paper ran its adaptive
    controller with such "varying commands" (it modified the input every 5–10 s).

    Parameters
    ----------
    start : float
        Value before the first step [m].
    levels : tuple of float
        The successive targets [m].
    step_times_s : tuple of float
        When each step is applied [s], strictly increasing, one per level.
    time_constant_s : float
        τ [s] > 0.

    Examples
    --------
    >>> ref = FilteredStepSequence(1.1, (1.4, 0.8), (0.0, 15.0), 1.5)
    >>> round(ref(15.0).position, 6), round(ref(60.0).position, 6)
    (1.399986, 0.8)
    """

    start: float
    levels: tuple[float, ...]
    step_times_s: tuple[float, ...]
    time_constant_s: float

    def __post_init__(self) -> None:
        finite_float(self.start, "start")
        positive_float(self.time_constant_s, "time_constant_s")
        if len(self.levels) != len(self.step_times_s) or not self.levels:
            raise InvalidParameter(
                "levels, step_times_s",
                "two non-empty sequences of the same length",
                (self.levels, self.step_times_s),
            )
        for k, (level, t_k) in enumerate(zip(self.levels, self.step_times_s, strict=True)):
            finite_float(level, f"levels[{k}]")
            finite_float(t_k, f"step_times_s[{k}]")
        if any(b <= a for a, b in itertools.pairwise(self.step_times_s)):
            raise InvalidParameter("step_times_s", "strictly increasing", self.step_times_s)

    def __call__(self, t: float) -> ReferenceSample:
        """The reference at time ``t`` [s]."""
        tau = self.time_constant_s
        position, velocity, acceleration = float(self.start), 0.0, 0.0
        previous = float(self.start)
        for level, t_k in zip(self.levels, self.step_times_s, strict=True):
            if t < t_k:
                break
            delta = level - previous
            decay = math.exp(-(t - t_k) / tau)
            position += delta * (1.0 - decay)
            velocity += delta / tau * decay
            acceleration -= delta / tau**2 * decay
            previous = level
        return ReferenceSample(position, velocity, acceleration)
