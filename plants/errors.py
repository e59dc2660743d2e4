"""Exceptions raised by :mod:`plants`.

Every error derives from :class:`PlantError`. The ones caused by bad input also derive from
:class:`ValueError` (or :class:`KeyError`), so callers that only know the builtin types still
catch them, and carry the offending data as attributes.
"""

from __future__ import annotations

from collections.abc import Sequence


class PlantError(Exception):
    """Base class of every error raised by :mod:`plants`."""


class InvalidParameter(PlantError, ValueError):
    """A physical parameter is outside its admissible range.

    Attributes
    ----------
    field : str
        Name of the parameter (the dataclass field).
    value : object
        The value received.
    expected : str
        What was expected, e.g. ``"> 0"``.
    """

    def __init__(self, owner: str, field: str, value: object, expected: str) -> None:
        self.owner = owner
        self.field = field
        self.value = value
        self.expected = expected
        super().__init__(f"{owner}.{field} must be {expected}; got {value!r}")


class InvalidSignal(PlantError, ValueError):
    """A state, input, disturbance or measurement vector has the wrong shape or is not finite.

    Attributes
    ----------
    argument : str
        Name of the argument (``"x0"``, ``"u"``, ...).
    expected : str
        The expected shape or property.
    received : str
        What was received (shape or values).
    """

    def __init__(self, argument: str, expected: str, received: str) -> None:
        self.argument = argument
        self.expected = expected
        self.received = received
        super().__init__(f"{argument} must be {expected}; got {received}")


class UnknownRig(PlantError, ValueError):
    """:func:`plants.get_rig` was asked for a rig that does not exist.

    Attributes
    ----------
    name : str
        The requested name.
    valid : tuple of str
        The names that exist.
    """

    def __init__(self, name: str, valid: Sequence[str]) -> None:
        self.name = name
        self.valid = tuple(valid)
        super().__init__(f"unknown rig {name!r}; valid names are {', '.join(self.valid)}")


class SampleTimeMismatch(PlantError, ValueError):
    """A controller's sample time is not an integer multiple of the physics step.

    Attributes
    ----------
    sample_time_s : float
        The controller's sample time [s].
    dt_s : float
        The physics step [s].
    """

    def __init__(self, sample_time_s: float, dt_s: float) -> None:
        self.sample_time_s = sample_time_s
        self.dt_s = dt_s
        ratio = sample_time_s / dt_s
        super().__init__(
            f"controller sample_time must be an integer multiple of dt={dt_s:g} s; got "
            f"sample_time={sample_time_s:g} s (ratio {ratio:.6g})"
        )


class StepperFailure(PlantError, RuntimeError):
    """The fixed-step integrator produced a non-finite state.

    Attributes
    ----------
    t : float
        Simulation time at the start of the failing step [s].
    x : tuple of float
        The state at the start of that step.
    """

    def __init__(self, t: float, x: Sequence[float]) -> None:
        self.t = t
        self.x = tuple(float(v) for v in x)
        super().__init__(
            f"integration produced a non-finite state at t={t:.6g} s starting from x={self.x}; "
            "reduce dt or check the inputs"
        )
