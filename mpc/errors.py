"""Exceptions raised by the :mod:`mpc` package.

Every error derives from :class:`MPCError`; the subclasses carry the data needed to debug
(the argument name, what was expected and what came in, solver statuses, residuals).
Input-validation errors also derive from :class:`ValueError` so that generic callers that
catch ``ValueError`` keep working.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class MPCError(Exception):
    """Base class of every error raised by :mod:`mpc`."""


class DimensionMismatch(MPCError, ValueError):
    """An array argument has the wrong shape.

    Attributes
    ----------
    argument : str
        Name of the argument.
    expected : tuple of int
        The expected shape.
    received : tuple of int
        The shape that came in.
    """

    def __init__(self, argument: str, expected: tuple[int, ...], received: tuple[int, ...]) -> None:
        self.argument = argument
        self.expected = tuple(expected)
        self.received = tuple(received)
        super().__init__(f"{argument} must have shape {self.expected}; got shape {self.received}")


class NonFiniteInput(MPCError, ValueError):
    """An argument that must be finite contains NaN or infinity.

    Attributes
    ----------
    argument : str
        Name of the argument.
    value : ndarray
        The offending value.
    """

    def __init__(self, argument: str, value: Any) -> None:
        self.argument = argument
        self.value = np.array(value, dtype=float)
        super().__init__(f"{argument} must be finite; got {self.value.tolist()}")


class InvalidParameter(MPCError, ValueError):
    """A scalar or option argument is out of its admissible range.

    Attributes
    ----------
    argument : str
        Name of the argument.
    expected : str
        What would have been accepted.
    received : object
        What came in.
    """

    def __init__(self, argument: str, expected: str, received: Any) -> None:
        self.argument = argument
        self.expected = expected
        self.received = received
        super().__init__(f"{argument} must be {expected}; got {received!r}")


class NotDiscreteTime(MPCError, ValueError):
    """A continuous-time (or untimed) model was passed where a discrete one is needed.

    Attributes
    ----------
    argument : str
        Name of the argument.
    dt : object
        The model's ``dt`` attribute.
    """

    def __init__(self, argument: str, dt: Any) -> None:
        self.argument = argument
        self.dt = dt
        super().__init__(
            f"{argument} must be a discrete-time control.StateSpace with a numeric sample time "
            f"dt > 0; got dt={dt!r}. Discretise it first, e.g. control.c2d(sys, Ts)."
        )


class NotStabilizable(MPCError):
    """The pair (A, B) has an uncontrollable mode on or outside the unit circle.

    Attributes
    ----------
    eigenvalues : ndarray
        The uncontrollable eigenvalues with ``|λ| ≥ 1``.
    """

    def __init__(self, eigenvalues: np.ndarray) -> None:
        self.eigenvalues = np.asarray(eigenvalues)
        super().__init__(
            "(A, B) is not stabilisable: uncontrollable modes with |λ| ≥ 1 at "
            f"{np.round(self.eigenvalues, 6).tolist()}; no terminal cost from the DARE exists"
        )


class NotDetectable(MPCError):
    """The pair (A, C) of an (augmented) observer model has an unobservable unstable mode.

    Attributes
    ----------
    eigenvalues : ndarray
        The unobservable eigenvalues with ``|λ| ≥ 1``.
    detail : str
        Which model was checked (e.g. "input-disturbance augmented model").
    """

    def __init__(self, eigenvalues: np.ndarray, detail: str) -> None:
        self.eigenvalues = np.asarray(eigenvalues)
        self.detail = detail
        super().__init__(
            f"{detail} is not detectable: unobservable modes with |λ| ≥ 1 at "
            f"{np.round(self.eigenvalues, 6).tolist()}"
        )


class InfeasibleTarget(MPCError):
    """No admissible steady state (x_s, u_s) exists for the requested reference.

    Attributes
    ----------
    reference : ndarray
        The requested reference.
    reason : str
        Why: no steady-state solution of the target equations, or the target violates bounds.
    residual : float
        Norm of the residual of the target equations (0 when the reason is a bound).
    """

    def __init__(self, reference: np.ndarray, reason: str, residual: float = 0.0) -> None:
        self.reference = np.array(reference, dtype=float)
        self.reason = reason
        self.residual = float(residual)
        super().__init__(
            f"no admissible steady state for reference {self.reference.tolist()}: {reason}"
            + (f" (residual {self.residual:.3g})" if self.residual else "")
        )


class InfeasibleConstraints(MPCError, ValueError):
    """Hard constraints given at setup admit no point (e.g. a lower bound above an upper one).

    Attributes
    ----------
    argument : str
        Name of the bound argument.
    lower, upper : ndarray
        The bounds.
    """

    def __init__(self, argument: str, lower: np.ndarray, upper: np.ndarray) -> None:
        self.argument = argument
        self.lower = np.array(lower, dtype=float)
        self.upper = np.array(upper, dtype=float)
        super().__init__(
            f"{argument}: lower bound {self.lower.tolist()} exceeds upper bound "
            f"{self.upper.tolist()} in some entry; the constraint set is empty"
        )


class InfeasibleState(MPCError):
    """A hard-constrained MPC problem has no feasible plan from the given state.

    Attributes
    ----------
    x : ndarray
        The state.
    solver_status : str
        The raw solver status.
    """

    def __init__(self, x: np.ndarray, solver_status: str) -> None:
        self.x = np.array(x, dtype=float)
        self.solver_status = solver_status
        super().__init__(
            f"no feasible plan from x = {self.x.tolist()} (solver status {solver_status!r})"
        )


class RegionTableError(MPCError):
    """An explicit-MPC region table cannot be built, saved or loaded.

    Attributes
    ----------
    detail : str
        What went wrong.
    """

    def __init__(self, detail: str) -> None:
        self.detail = detail
        super().__init__(detail)
