"""Errors raised by the papers' control laws and the baselines.

Every class derives from :class:`controllers.errors.ControllerError` (the package's one base) and
from :class:`ValueError`, because each one reports bad input: code that catches ``ValueError``
(the CLI does) still sees them. Each carries the data needed to debug it.
"""

from __future__ import annotations

from controllers.errors import ControllerError


class InvalidParameter(ControllerError, ValueError):
    """A constructor argument (gain, time constant, limit) has the wrong shape, sign or value.

    Attributes
    ----------
    name : str
        The argument's name as the caller spelled it.
    expected : str
        What the argument must be (e.g. ``"a finite float > 0"``, ``"shape (4,)"``).
    received : object
        What came in.
    """

    def __init__(self, name: str, expected: str, received: object) -> None:
        self.name = name
        self.expected = expected
        self.received = received
        super().__init__(f"{name} must be {expected}; got {received!r}")


class ExosystemAmplitudeTooLarge(ControllerError, ValueError):
    """The TORA regulator was asked for a disturbance the arm cannot balance.

    The regulator's steady-state arm angle is π3(w) = −arcsin(w1/(m·l·ω²)); it exists only for
    |w1| < m·l·ω². A disturbance amplitude ``amplitude_n`` at or above that limit has no
    steady state.

    Attributes
    ----------
    amplitude_n : float
        The requested peak disturbance force |w| [N] (the largest |w1| along the exosystem orbit).
    limit_n : float
        m·l·ω² [N], the largest force the swinging arm can produce.
    """

    def __init__(self, amplitude_n: float, limit_n: float) -> None:
        self.amplitude_n = float(amplitude_n)
        self.limit_n = float(limit_n)
        super().__init__(
            f"w0: the exosystem amplitude |w| = {self.amplitude_n:.6g} N must be below "
            f"m·l·ω² = {self.limit_n:.6g} N (π3 = −arcsin(w1/(m·l·ω²)) is undefined beyond it)"
        )
