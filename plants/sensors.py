"""Sensor models: gain, offset, seeded Gaussian noise and quantisation per output channel.

A channel maps the true value :math:`y` to :math:`\\tilde y = q\\,\\mathrm{round}
\\big((g y + o + n)/q\\big)` with gain :math:`g`, offset :math:`o`, noise
:math:`n \\sim \\mathcal N(0, \\sigma^2)` drawn from a :class:`numpy.random.Generator`, and
quantisation step :math:`q` (no quantisation when ``q = 0``). The rigs' realistic sensor sets
are :func:`default_sensors` (``rig.default_sensors()``, in each rig's module).
"""

from __future__ import annotations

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
    """

    noise_std: float = 0.0
    quantum: float = 0.0
    gain: float = 1.0
    offset: float = 0.0
    note: str = ""

    def __post_init__(self) -> None:
        check_fields(self, positive=(), nonnegative=("noise_std", "quantum"))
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
        return any(getattr(c, "lag_time_constant_s", 0.0) > 0 for c in self.channels)

    @property
    def is_ideal(self) -> bool:
        """True when every channel passes the value through unchanged."""
        return all(
            c.noise_std == 0 and c.quantum == 0 and c.gain == 1 and c.offset == 0
            for c in self.channels
        )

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
