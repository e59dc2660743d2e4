"""Exceptions raised by the controllers package."""

from __future__ import annotations

import numpy as np


class ControllerError(Exception):
    """Base class of every error raised by :mod:`controllers`."""


class NonFiniteCommand(ControllerError):
    """A controller produced a NaN or infinite command.

    Attributes
    ----------
    source : str
        Which controller produced it.
    command : ndarray
        The offending command vector.
    """

    def __init__(self, source: str, command: np.ndarray) -> None:
        self.source = source
        self.command = np.array(command, dtype=float)
        super().__init__(f"{source} produced a non-finite command {self.command.tolist()}")
