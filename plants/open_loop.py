"""An open-loop command source with the Controller protocol (for ``simulate`` without feedback)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from plants._validation import FloatArray, check_step


class OpenLoop:
    """Play a constant command or a command profile ``u(t)``, ignoring the measurements.

    Parameters
    ----------
    u : array_like or callable
        The command (n_inputs,), or ``u(t) -> array`` evaluated at every sample.
    sample_time : float
        Sample time [s].

    Examples
    --------
    >>> OpenLoop([2.0], 0.01).step(0.0, [0.0, 0.0, 0.0]).tolist()
    [2.0]
    """

    def __init__(self, u: object | Callable[[float], object], sample_time: float = 0.01) -> None:
        self.sample_time = check_step(sample_time, "sample_time")
        self._u = u
        self.name = "OpenLoop"

    def reset(self) -> None:
        """Nothing to reset."""

    def step(self, t: float, y: FloatArray) -> FloatArray:
        """Return ``u`` (or ``u(t)``)."""
        value = self._u(t) if callable(self._u) else self._u
        return np.asarray(value, dtype=float).reshape(-1).copy()

    def __repr__(self) -> str:
        return f"OpenLoop(sample_time={self.sample_time})"
