"""Sensor models: gain, offset, seeded Gaussian noise and quantisation per output channel.

A channel maps the true value :math:`y` to :math:`\\tilde y = q\\,\\mathrm{round}
\\big((g y + o + n)/q\\big)` with gain :math:`g`, offset :math:`o`, noise
:math:`n \\sim \\mathcal N(0, \\sigma^2)` drawn from a :class:`numpy.random.Generator`, and
quantisation step :math:`q` (no quantisation when ``q = 0``). The rigs' realistic sensor sets
are :func:`default_sensors` (``rig.default_sensors()``, in each rig's module).

A channel may also lag (opt-in, ``lag_time_constant_s`` :math:`\\tau > 0`, e.g. the pendulum's
tacho): the value the channel then sees is :math:`y_f` with
:math:`\\tau \\dot y_f = y - y_f`, integrated at the physics rate by :class:`SensorLags`
(exact for the true value interpolated linearly over each physics step), started at the
first true value (a sensor settled at switch-on).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from plants._validation import FloatArray, check_fields
from plants.errors import InvalidSignal

if TYPE_CHECKING:
    from plants.rig import Rig


@dataclass(frozen=True)
class SensorChannel:
    """One measured signal.

    Attributes
    ----------
    noise_std : float
        Standard deviation of the additive Gaussian noise (unit of the signal).
    quantum : float
        Quantisation step (encoder count, ADC LSB); 0 for none.
    gain : float
        Scale error (1 for a calibrated sensor).
    offset : float
        Additive bias.
    note : str
        Where the numbers come from.
    lag_time_constant_s : float
        Time constant [s] of a first-order lag before gain, noise and quantisation
        (0: none). See :class:`SensorLags`.
    """

    noise_std: float = 0.0
    quantum: float = 0.0
    gain: float = 1.0
    offset: float = 0.0
    note: str = ""
    lag_time_constant_s: float = 0.0

    def __post_init__(self) -> None:
        check_fields(self, positive=(), nonnegative=("noise_std", "quantum", "lag_time_constant_s"))
        if not (math.isfinite(self.gain) and math.isfinite(self.offset)):
            raise InvalidSignal(
                "SensorChannel gain/offset", "finite", f"{self.gain}, {self.offset}"
            )


@dataclass(frozen=True)
class SensorSuite:
    """The sensors of a rig, one channel per output (in ``output_names`` order)."""

    channels: tuple[SensorChannel, ...]

    @property
    def has_lag(self) -> bool:
        """True when a channel has a first-order lag (``lag_time_constant_s > 0``)."""
        return any(c.lag_time_constant_s > 0 for c in self.channels)

    @property
    def is_ideal(self) -> bool:
        """True when every channel passes the value through unchanged."""
        return all(
            c.noise_std == 0
            and c.quantum == 0
            and c.gain == 1
            and c.offset == 0
            and c.lag_time_constant_s == 0
            for c in self.channels
        )

    def with_lag(self, channel: int, time_constant_s: float) -> SensorSuite:
        """A copy with a first-order lag of ``time_constant_s`` [s] on channel ``channel``."""
        if not 0 <= channel < len(self.channels):
            raise InvalidSignal("channel", f"an index in [0, {len(self.channels)})", repr(channel))
        chans = list(self.channels)
        chans[channel] = dataclasses.replace(chans[channel], lag_time_constant_s=time_constant_s)
        return SensorSuite(tuple(chans))

    def measure(self, y_true: FloatArray, rng: np.random.Generator) -> FloatArray:
        """Apply the channels to the true outputs ``y_true`` (n_outputs,) or (batch, n_outputs).

        Noise is drawn from ``rng`` only for channels with ``noise_std > 0``, in channel order,
        so a given seed reproduces the same measurements.
        """
        y = np.array(y_true, dtype=float, copy=True)
        if y.shape[-1] != len(self.channels):
            raise InvalidSignal(
                "y_true", f"last axis of length {len(self.channels)}", f"shape {y.shape}"
            )
        for i, c in enumerate(self.channels):
            v = c.gain * y[..., i] + c.offset
            if c.noise_std > 0:
                v = v + c.noise_std * rng.standard_normal(np.shape(v))
            if c.quantum > 0:
                v = c.quantum * np.round(v / c.quantum)
            y[..., i] = v
        return y


class SensorLags:
    """State of a suite's first-order sensor lags, integrated at the physics rate.

    For a lagged channel with time constant :math:`\\tau`, over a physics step of length
    :math:`h` with the true value going from :math:`y_0` to :math:`y_1` (taken linear in
    between, slope :math:`s = (y_1 - y_0)/h`), the exact solution of
    :math:`\\tau \\dot y_f = y - y_f` is

    .. math::

        y_f(h) = y_1 - s\\tau + (y_f(0) - y_0 + s\\tau)\\, e^{-h/\\tau}.

    For a true value constant at 1 from a filter at 0 this is the step response
    :math:`1 - e^{-t/\\tau}` exactly, at any step length.

    Parameters
    ----------
    suite : SensorSuite
        The channels (only those with ``lag_time_constant_s > 0`` are filtered).
    y_true : ndarray, shape (p,) or (batch, p)
        True outputs at the start; the filters start there.

    Attributes
    ----------
    channels : list of int
        The lagged channels.
    value : ndarray, shape (..., n_lagged)
        The filters' outputs.

    Examples
    --------
    >>> import numpy as np
    >>> suite = SensorSuite((SensorChannel(lag_time_constant_s=0.01),))
    >>> lags = SensorLags(suite, np.array([0.0]))
    >>> for _ in range(10):
    ...     lags.update(np.array([1.0]), np.array([1.0]), 1e-3)
    >>> bool(abs(lags.value[0] - (1 - np.exp(-1.0))) < 1e-12)
    True
    """

    def __init__(self, suite: SensorSuite, y_true: FloatArray) -> None:
        self.channels = [i for i, c in enumerate(suite.channels) if c.lag_time_constant_s > 0]
        self._tau = np.array([suite.channels[i].lag_time_constant_s for i in self.channels])
        self.value = np.array(np.asarray(y_true, dtype=float)[..., self.channels])
        self._h = math.nan
        self._e = np.zeros_like(self._tau)

    def update(self, y0: FloatArray, y1: FloatArray, h: float) -> None:
        """Advance the filters over one step of ``h`` [s]; ``y0``, ``y1``: true outputs (all p)."""
        if h != self._h:
            self._h, self._e = h, np.exp(-h / self._tau)
        a = np.asarray(y0, dtype=float)[..., self.channels]
        b = np.asarray(y1, dtype=float)[..., self.channels]
        st = (b - a) / h * self._tau
        self.value = b - st + (self.value - a + st) * self._e

    def apply(self, y_true: FloatArray) -> FloatArray:
        """``y_true`` with the lagged channels replaced by the filters' outputs (a copy)."""
        y = np.array(y_true, dtype=float)
        y[..., self.channels] = self.value
        return y


def ideal_sensors(n_outputs: int) -> SensorSuite:
    """Noise-free, unquantised sensors for ``n_outputs`` channels."""
    return SensorSuite(tuple(SensorChannel() for _ in range(n_outputs)))


def default_sensors(rig: Rig) -> SensorSuite:
    """Realistic sensor models of a rig: ``rig.default_sensors()``.

    The numbers are assumptions (the papers give no noise figures) and live in each rig's
    module beside its other assumptions.

    Parameters
    ----------
    rig : Rig
        The rig.

    Returns
    -------
    SensorSuite
    """
    return rig.default_sensors()


def resolve_sensors(
    sensors: SensorSuite | str | Sequence[SensorChannel] | None, rig: Rig
) -> SensorSuite:
    """Turn the ``sensors=`` argument into a :class:`SensorSuite`.

    ``None`` or ``"ideal"``: noise-free; ``"default"``: :func:`default_sensors`; a suite or a
    sequence of channels (one per output) as given.
    """
    if sensors is None or (isinstance(sensors, str) and sensors == "ideal"):
        return ideal_sensors(rig.n_outputs)
    if isinstance(sensors, str):
        if sensors == "default":
            return default_sensors(rig)
        raise InvalidSignal("sensors", "None, 'ideal', 'default' or a SensorSuite", repr(sensors))
    suite = sensors if isinstance(sensors, SensorSuite) else SensorSuite(tuple(sensors))
    if len(suite.channels) != rig.n_outputs:
        raise InvalidSignal(
            "sensors", f"{rig.n_outputs} channels (one per output)", f"{len(suite.channels)}"
        )
    return suite
