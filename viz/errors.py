"""Exceptions raised by :mod:`viz`: one base class, specific subclasses that carry their data."""

from __future__ import annotations


class VizError(Exception):
    """Base class of every error raised by the :mod:`viz` package."""


class UnknownRig(VizError, ValueError):
    """A rig name (or a trajectory's state names) matches none of the drawable rigs.

    Parameters
    ----------
    given : str
        What was received (a name, or a description of the state names).
    known : tuple of str
        The rig names :mod:`viz` can draw.
    """

    def __init__(self, given: str, known: tuple[str, ...]) -> None:
        self.given = given
        self.known = known
        super().__init__(f"rig: expected one of {', '.join(known)}; got {given!r}")


class StateShapeError(VizError, ValueError):
    """A state vector or state history has the wrong shape or non-finite entries.

    Parameters
    ----------
    argument : str
        Name of the offending argument.
    expected : str
        The expected shape, e.g. ``"(4,) or (N, 4)"``.
    received : str
        What came in (shape, or a note on non-finite entries).
    """

    def __init__(self, argument: str, expected: str, received: str) -> None:
        self.argument = argument
        self.expected = expected
        self.received = received
        super().__init__(f"{argument}: expected {expected}; got {received}")


class BadArgument(VizError, ValueError):
    """A scalar or option argument is out of its allowed range.

    Parameters
    ----------
    argument : str
        Name of the offending argument.
    expected : str
        The allowed values.
    received : object
        The value that came in.
    """

    def __init__(self, argument: str, expected: str, received: object) -> None:
        self.argument = argument
        self.expected = expected
        self.received = received
        super().__init__(f"{argument}: expected {expected}; got {received!r}")


class MeshcatServerError(VizError, RuntimeError):
    """The meshcat server process did not start, or stopped answering.

    Parameters
    ----------
    message : str
        What went wrong.
    pid : int or None
        Process id of the server involved, when there is one.
    stderr : str
        The tail of the server's standard error, for diagnosis.
    """

    def __init__(self, message: str, *, pid: int | None = None, stderr: str = "") -> None:
        self.pid = pid
        self.stderr = stderr
        detail = f" (pid {pid})" if pid is not None else ""
        tail = f"; server stderr: {stderr.strip()[-400:]}" if stderr.strip() else ""
        super().__init__(f"{message}{detail}{tail}")


class MeshcatTimeout(MeshcatServerError):
    """A request to the meshcat server got no answer within its timeout.

    Parameters
    ----------
    request : str
        The request type (``"set_transform"``, ``"get_scene"``, ...).
    timeout_s : float
        The timeout that expired [s].
    """

    def __init__(self, request: str, timeout_s: float) -> None:
        self.request = request
        self.timeout_s = timeout_s
        super().__init__(f"meshcat server did not answer {request!r} within {timeout_s:g} s")


class RunLogError(VizError, ValueError):
    """A run log cannot be read or does not hold a drawable trajectory.

    Parameters
    ----------
    path : str
        The log that was read.
    reason : str
        Why it cannot be used.
    """

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"run log {path}: {reason}")
