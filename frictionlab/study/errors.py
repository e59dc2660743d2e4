"""Exceptions of the study runner."""

from __future__ import annotations


class StudyError(Exception):
    """Base class of every error raised by :mod:`frictionlab.study`."""


class SpecError(StudyError, ValueError):
    """The study spec is invalid: raised before any task starts.

    Attributes
    ----------
    key : str
        Dotted path of the offending entry in the spec (``"parameters.coulomb_force_n"``).
    """

    def __init__(self, key: str, message: str) -> None:
        self.key = key
        super().__init__(f"study spec [{key}]: {message}")


class SchedulerUnreachable(StudyError):
    """The Dask scheduler named by ``--scheduler`` did not answer."""

    def __init__(self, address: str, timeout_s: float, reason: str) -> None:
        self.address = address
        self.timeout_s = timeout_s
        super().__init__(
            f"cannot reach the Dask scheduler at {address!r} within {timeout_s:g} s: {reason}"
        )


class ResumeMismatch(StudyError):
    """The results folder holds a different study than the spec being run."""
