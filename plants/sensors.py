"""Sensor models: gain, offset, seeded Gaussian noise and quantisation per output channel.

A channel maps the true value :math:`y` to :math:`\\tilde y = q\\,\\mathrm{round}
\\big((g y + o + n)/q\\big)` with gain :math:`g`, offset :math:`o`, noise
:math:`n \\sim \\mathcal N(0, \\sigma^2)` drawn from a :class:`numpy.random.Generator`, and
quantisation step :math:`q` (no quantisation when ``q = 0``). The rigs' realistic sensor sets
are :func:`default_sensors`; the numbers are our assumptions, written next to each channel.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from plants._validation import FloatArray, check_fields
from plants.errors import InvalidSignal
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
    """Realistic sensor models of a rig (our assumptions; the papers give no noise figures).

    - pendulum: RVDT angle through a 12-bit ADC over ±0.3 rad and 1 mrad noise; magnetostrictive
      position with 10 µm resolution and 0.1 mm noise; tacho 5 mm/s noise (the paper: all < 1 %
      error, bandwidth > 100 Hz);
    - MACHA: magnetostrictive cart and beam-end positions (0.1 mm noise; the angle from the B
      position over d = 1.44 m), velocities by differentiation (noisier);
    - TORA: incremental encoders (1 µm linear scale; 500-count motor encoder ×4 ×113 gear at the
      arm), velocities from encoder differences.

    Parameters
    ----------
    rig : Rig
        The rig.

    Returns
    -------
    SensorSuite
    """
    channels: tuple[SensorChannel, ...]
    if rig.name == "pendulum":
        channels = (
            SensorChannel(1e-3, 0.6 / 4096, note="RVDT + 12-bit ADC over +-0.3 rad"),
            SensorChannel(1e-4, 1e-5, note="magnetostrictive position"),
            SensorChannel(5e-3, 0.0, note="tacho on the motor"),
        )
    elif rig.name == "macha":
        channels = (
            SensorChannel(1e-4, 1e-5, note="magnetostrictive cart position"),
            SensorChannel(1e-4 / 1.44, 1e-5 / 1.44, note="angle from the B position / d"),
            SensorChannel(2e-3, 0.0, note="differentiated position"),
            SensorChannel(2e-3 / 1.44, 0.0, note="differentiated angle"),
        )
    elif rig.name == "tora":
        arm_count = 2.0 * math.pi / (500 * 4 * 113)
        channels = (
            SensorChannel(0.0, 1e-6, note="linear encoder 1 um"),
            SensorChannel(1e-3, 0.0, note="encoder difference"),
            SensorChannel(0.0, arm_count, note="motor encoder 500 cpt x4 x113"),
            SensorChannel(5e-3, 0.0, note="encoder difference"),
        )
    else:
        return ideal_sensors(rig.n_outputs)
    return SensorSuite(channels)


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
