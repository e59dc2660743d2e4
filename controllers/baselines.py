"""The classic baselines the pendulum paper compares its H∞ design against.

van der Linden & Lambrechts (1993) report that "dither and velocity-sign compensation only
resulted in a factor of 2 improvement" of the friction limit cycle. This module provides those
two fixes as wrappers that compose with any :class:`~controllers.Controller`, plus a sampled PID
with a filtered derivative and anti-windup:

- :class:`PIDController` — ``u = kp·e + ki·∫e + kd·ė_f`` on one measured output.
- :class:`Dither` — adds ``a·w(2π·f·t + φ)`` (sine, square or triangle) to the inner command.
- :class:`CoulombCompensation` — adds ``k_u·F_c·sat(v̂/v_band)`` to the inner command, where
  ``v̂`` is a measured velocity and ``k_u`` converts newtons to actuator units.

Wrappers delegate ``sample_time`` and ``reset()`` to the controller they wrap, so
``CoulombCompensation(Dither(pid, ...), ...)`` is again a controller.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from enum import Enum

import numpy as np

from controllers._checks import (
    finite_float,
    index_in_range,
    nonnegative_float,
    positive_float,
)
from controllers.errors import NonFiniteCommand
from controllers.law_errors import InvalidParameter
from controllers.protocol import Controller, FloatArray, check_measurement

_log = logging.getLogger(__name__)

Reference = float | Callable[[float], float]


class DerivativeOn(Enum):
    """What the PID differentiates."""

    #: ``ė`` with ``e = r − y``: a reference step gives a derivative kick.
    ERROR = "error"
    #: ``−ẏ``: same response to disturbances, no kick on reference steps.
    MEASUREMENT = "measurement"


class PIDController:
    r"""Sampled PID on one measured output, with a filtered derivative and clamping anti-windup.

    With ``e_k = r(t_k) − y_k[output_index]`` and sample time ``T_s``:

    .. math::

        P_k &= k_p e_k \\
        D_k &= \frac{T_f}{T_f + T_s} D_{k-1} + \frac{k_d}{T_f + T_s}(s_k - s_{k-1})
               \quad (s = e \text{ or } s = -y) \\
        v_k &= P_k + I_k + D_k, \qquad u_k = \mathrm{clip}(v_k, u_{min}, u_{max}) \\
        I_{k+1} &= I_k + k_i T_s e_k \quad\text{unless } v_k \text{ is saturated and }
                   k_i e_k \text{ pushes further into the limit.}

    The derivative is the backward-Euler discretisation of ``k_d·s/(T_f·s + 1)``; the integral is
    forward Euler, so ``u_0 = k_p·e_0`` after :meth:`reset` (the first sample also has
    ``s_{-1} = s_0``, i.e. no derivative kick at start).

    Parameters
    ----------
    kp, ki, kd : float
        Proportional [u/unit(y)], integral [u/(unit(y)·s)] and derivative [u·s/unit(y)] gains.
    sample_time : float
        Sampling period T_s [s], > 0.
    n_outputs : int
        Length of the measurement vector ``y`` the controller receives.
    output_index : int
        Which entry of ``y`` is controlled.
    reference : float or callable
        Set-point r, constant or a function of time ``r(t)`` in the units of ``y``.
    derivative_filter_time_s : float
        T_f [s] >= 0; 0 gives a pure backward difference.
    u_min, u_max : float
        Command limits (``-inf``/``inf`` for none); ``u_min < u_max``.
    derivative_on : DerivativeOn or str
        ``"measurement"`` (default) or ``"error"``.
    name : str
        Used in logs and errors.

    Examples
    --------
    >>> pid = PIDController(2.0, 1.0, 0.0, sample_time=0.1, reference=1.0)
    >>> [round(float(pid.step(0.1 * k, [0.0])[0]), 6) for k in range(3)]
    [2.0, 2.1, 2.2]
    """

    def __init__(
        self,
        kp: float,
        ki: float = 0.0,
        kd: float = 0.0,
        *,
        sample_time: float,
        n_outputs: int = 1,
        output_index: int = 0,
        reference: Reference = 0.0,
        derivative_filter_time_s: float = 0.0,
        u_min: float = -math.inf,
        u_max: float = math.inf,
        derivative_on: DerivativeOn | str = DerivativeOn.MEASUREMENT,
        name: str = "PIDController",
    ) -> None:
        self.kp = finite_float(kp, "kp")
        self.ki = finite_float(ki, "ki")
        self.kd = finite_float(kd, "kd")
        self.sample_time = positive_float(sample_time, "sample_time")
        if isinstance(n_outputs, bool) or not isinstance(n_outputs, int) or n_outputs < 1:
            raise InvalidParameter("n_outputs", "an int >= 1", n_outputs)
        self.n_outputs = n_outputs
        self.n_inputs = 1
        self.output_index = index_in_range(output_index, n_outputs, "output_index")
        if not callable(reference):
            reference = finite_float(reference, "reference")
        self.reference = reference
        self.derivative_filter_time_s = nonnegative_float(
            derivative_filter_time_s, "derivative_filter_time_s"
        )
        lo = float(u_min)
        hi = float(u_max)
        if math.isnan(lo) or math.isnan(hi) or not lo < hi:
            raise InvalidParameter("u_min, u_max", "u_min < u_max (no NaN)", (u_min, u_max))
        self.u_min, self.u_max = lo, hi
        try:
            self.derivative_on = DerivativeOn(derivative_on)
        except ValueError:
            raise InvalidParameter(
                "derivative_on", "'error' or 'measurement'", derivative_on
            ) from None
        self.name = name
        tf, ts = self.derivative_filter_time_s, self.sample_time
        self._d_pole = tf / (tf + ts)
        self._d_gain = self.kd / (tf + ts)
        self.reset()

    def reset(self) -> None:
        """Zero the integral and the derivative filter."""
        self._integral = 0.0
        self._derivative = 0.0
        self._previous_s: float | None = None

    @property
    def integral(self) -> float:
        """The integral term I_k that the next sample will use [units of u]."""
        return self._integral

    def _reference_at(self, t: float) -> float:
        r = self.reference(t) if callable(self.reference) else self.reference
        r = float(r)
        if not math.isfinite(r):
            raise InvalidParameter("reference", "a finite value at every t", r)
        return r

    def step(self, t: float, y: FloatArray) -> FloatArray:
        """Return the clipped PID command, shape (1,), and advance the integral and filter."""
        meas = check_measurement(y, self.n_outputs)[self.output_index]
        e = self._reference_at(t) - meas
        s = e if self.derivative_on is DerivativeOn.ERROR else -meas
        previous = s if self._previous_s is None else self._previous_s
        self._derivative = self._d_pole * self._derivative + self._d_gain * (s - previous)
        self._previous_s = s
        v = self.kp * e + self._integral + self._derivative
        u = min(max(v, self.u_min), self.u_max)
        increment = self.ki * self.sample_time * e
        winding_up = (v > self.u_max and increment > 0) or (v < self.u_min and increment < 0)
        if not winding_up:
            self._integral += increment
        return np.array([u])


class Waveform(Enum):
    """Shape of a periodic dither signal, each with unit peak amplitude."""

    SINE = "sine"
    SQUARE = "square"
    TRIANGLE = "triangle"


def _unit_wave(waveform: Waveform, phase_rad: float) -> float:
    """Unit-amplitude periodic signal of period 2π at ``phase_rad``."""
    if waveform is Waveform.SINE:
        return math.sin(phase_rad)
    cycles = phase_rad / (2.0 * math.pi)
    frac = cycles - math.floor(cycles)
    if waveform is Waveform.SQUARE:
        return 1.0 if frac < 0.5 else -1.0
    # Triangle in phase with the sine: 0 at 0, +1 at a quarter period, −1 at three quarters.
    return 4.0 * frac if frac < 0.25 else (2.0 - 4.0 * frac if frac < 0.75 else 4.0 * frac - 4.0)


def _inner_command(inner: Controller, t: float, y: FloatArray) -> FloatArray:
    """The wrapped controller's command as a float vector; a wrapper never forwards NaN/inf."""
    u = np.array(inner.step(t, y), dtype=float).reshape(-1)
    if not np.all(np.isfinite(u)):
        raise NonFiniteCommand(getattr(inner, "name", type(inner).__name__), u)
    return u


class Dither:
    r"""Add a periodic dither to any controller's command.

    .. math:: u(t) = u_{inner}(t) + a \, w(2\pi f t + \varphi)

    with ``w`` a unit sine, square or triangle wave. Dither keeps the friction interface moving
    (it "smooths" the stick–slip discontinuity); the pendulum paper found it gives about a factor
    2 on the limit cycle.

    Parameters
    ----------
    inner : Controller
        The controller whose command is dithered.
    amplitude : float or array_like, shape (n_inputs,)
        Peak amplitude ``a`` in actuator units (V, N, ...), >= 0 per input.
    frequency_hz : float
        Dither frequency f [Hz], 0 < f < 1/(2·T_s) (below the Nyquist frequency of the inner
        controller's sample time).
    waveform : Waveform or str
        ``"sine"`` (default), ``"square"`` or ``"triangle"``.
    phase_rad : float
        Phase φ [rad].

    Examples
    --------
    >>> pid = PIDController(0.0, sample_time=0.01)
    >>> dithered = Dither(pid, 0.5, 5.0)
    >>> round(float(dithered.step(0.05, [0.0])[0]), 6)   # a quarter period of 5 Hz
    0.5
    """

    def __init__(
        self,
        inner: Controller,
        amplitude: float | FloatArray,
        frequency_hz: float,
        *,
        waveform: Waveform | str = Waveform.SINE,
        phase_rad: float = 0.0,
    ) -> None:
        self.inner = inner
        self.sample_time = positive_float(getattr(inner, "sample_time", None), "inner.sample_time")
        nyquist_hz = 0.5 / self.sample_time
        self.frequency_hz = positive_float(frequency_hz, "frequency_hz")
        if self.frequency_hz >= nyquist_hz:
            raise InvalidParameter(
                "frequency_hz",
                f"below the Nyquist frequency 1/(2·T_s) = {nyquist_hz:g} Hz",
                frequency_hz,
            )
        amp = np.asarray(amplitude, dtype=float)
        if amp.ndim > 1 or not np.all(np.isfinite(amp)) or np.any(amp < 0):
            raise InvalidParameter(
                "amplitude", "a finite float >= 0 or a vector of them", amplitude
            )
        self.amplitude = amp.reshape(-1) if amp.ndim == 1 else amp
        try:
            self.waveform = Waveform(waveform)
        except ValueError:
            raise InvalidParameter("waveform", "'sine', 'square' or 'triangle'", waveform) from None
        self.phase_rad = finite_float(phase_rad, "phase_rad")

    @property
    def n_outputs(self) -> int | None:
        """Measurement length of the wrapped controller, if it says."""
        return getattr(self.inner, "n_outputs", None)

    def reset(self) -> None:
        """Reset the wrapped controller (the dither itself is a function of time only)."""
        self.inner.reset()

    def dither_at(self, t: float) -> float:
        """The unit-free wave ``w(2π·f·t + φ)`` at time ``t`` [s]."""
        return _unit_wave(self.waveform, 2.0 * math.pi * self.frequency_hz * t + self.phase_rad)

    def step(self, t: float, y: FloatArray) -> FloatArray:
        """Inner command plus ``amplitude · w(2π f t + φ)``."""
        u = _inner_command(self.inner, t, y)
        if self.amplitude.ndim == 1 and self.amplitude.shape != u.shape:
            raise InvalidParameter("amplitude", f"shape {u.shape} (the command's)", self.amplitude)
        return u + self.amplitude * self.dither_at(t)


class CoulombCompensation:
    r"""Add velocity-sign Coulomb friction compensation to any controller's command.

    .. math::

        u_j = u_{inner,j} + k_u F_c \,\mathrm{sat}\!\left(\frac{\hat v}{v_{band}}\right),
        \qquad \hat v = y[\text{velocity\_index}]

    ``sat`` clips to [−1, 1]; inside the band ``|v̂| < v_band`` the compensation ramps linearly
    through zero instead of switching, so sensor noise at rest does not chatter the actuator
    (``band_m_s = 0`` gives the pure ``sign(v̂)``, with ``sign(0) = 0``).

    Parameters
    ----------
    inner : Controller
        The controller to compensate.
    coulomb_force_n : float
        Estimated Coulomb friction F_c [N] (>= 0), or [N·m] for a rotary joint.
    velocity_index : int
        Entry of ``y`` holding the measured velocity v̂ [m/s or rad/s].
    n_outputs : int
        Length of ``y``.
    band_m_s : float
        Linear band half-width v_band [m/s] >= 0.
    input_per_newton : float
        k_u: actuator units per newton (e.g. 1/k_F [V/N] for a voltage-driven amplifier with
        force gain k_F); 1 when the input is a force.
    input_index : int
        Which command entry gets the compensation.

    Examples
    --------
    >>> pid = PIDController(0.0, sample_time=0.01, n_outputs=2)
    >>> comp = CoulombCompensation(pid, 3.0, velocity_index=1, n_outputs=2, band_m_s=0.01)
    >>> float(comp.step(0.0, [0.0, 0.5])[0]), float(comp.step(0.0, [0.0, -0.005])[0])
    (3.0, -1.5)
    """

    def __init__(
        self,
        inner: Controller,
        coulomb_force_n: float,
        *,
        velocity_index: int,
        n_outputs: int,
        band_m_s: float = 0.0,
        input_per_newton: float = 1.0,
        input_index: int = 0,
    ) -> None:
        self.inner = inner
        self.sample_time = positive_float(getattr(inner, "sample_time", None), "inner.sample_time")
        self.coulomb_force_n = nonnegative_float(coulomb_force_n, "coulomb_force_n")
        if isinstance(n_outputs, bool) or not isinstance(n_outputs, int) or n_outputs < 1:
            raise InvalidParameter("n_outputs", "an int >= 1", n_outputs)
        self.n_outputs = n_outputs
        self.velocity_index = index_in_range(velocity_index, n_outputs, "velocity_index")
        self.band_m_s = nonnegative_float(band_m_s, "band_m_s")
        self.input_per_newton = finite_float(input_per_newton, "input_per_newton")
        if isinstance(input_index, bool) or not isinstance(input_index, int) or input_index < 0:
            raise InvalidParameter("input_index", "an int >= 0", input_index)
        self.input_index = input_index

    def reset(self) -> None:
        """Reset the wrapped controller."""
        self.inner.reset()

    def compensation_n(self, velocity: float) -> float:
        """The compensating force ``F_c·sat(v/v_band)`` [N] for a velocity [m/s]."""
        if self.band_m_s > 0.0:
            return self.coulomb_force_n * min(max(velocity / self.band_m_s, -1.0), 1.0)
        return self.coulomb_force_n * float(np.sign(velocity))

    def step(self, t: float, y: FloatArray) -> FloatArray:
        """Inner command plus the compensation, converted to actuator units."""
        meas = check_measurement(y, self.n_outputs)
        u = _inner_command(self.inner, t, meas)
        if self.input_index >= u.size:
            raise InvalidParameter(
                "input_index",
                f"an index into the inner command of length {u.size}",
                self.input_index,
            )
        u[self.input_index] += self.input_per_newton * self.compensation_n(
            meas[self.velocity_index]
        )
        return u


__all__ = [
    "CoulombCompensation",
    "DerivativeOn",
    "Dither",
    "PIDController",
    "Waveform",
]
