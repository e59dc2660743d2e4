"""Discrete-time linear controllers behind the Controller protocol."""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING

import control
import numpy as np

from controllers.errors import NonFiniteCommand
from controllers.protocol import FloatArray, check_measurement

if TYPE_CHECKING:
    from plants.linear_law import LinearLaw

_log = logging.getLogger(__name__)


#: Vectors up to this length are checked on their Python floats (``math.isfinite``), cheaper
#: per tick than a NumPy ufunc call on a tiny array.
_SMALL = 32


def _all_finite(v: FloatArray) -> bool:
    """Whether every entry of the vector ``v`` is finite."""
    if v.size <= _SMALL:
        return all(map(math.isfinite, v.tolist()))
    return bool(np.isfinite(v).all())


class NonFiniteControllerState(NonFiniteCommand):
    """An :class:`LTIController`'s command or state went non-finite (an unstable ``K`` overflowed).

    Raised instead of emitting the command; the controller keeps its last finite state.

    Attributes
    ----------
    source : str
        The controller's name.
    sample : int
        Index of the sample (``step`` calls since the last reset, from 0).
    command : ndarray, shape (n_inputs,)
        The command that would have been emitted.
    state_entries : tuple of int
        Indices of the non-finite entries of the next state (or, for a batch, of the
        flattened ``(B, n_states)`` state).
    rows : tuple of int
        For :meth:`LTIController.step_batch`: the batch rows with a non-finite command or state.
    """

    def __init__(
        self,
        source: str,
        sample: int,
        command: FloatArray,
        state: FloatArray,
        *,
        rows: tuple[int, ...] = (),
    ) -> None:
        bad_u = np.flatnonzero(~np.isfinite(command))
        bad_x = np.flatnonzero(~np.isfinite(state))
        self.sample = int(sample)
        self.state_entries = tuple(int(i) for i in bad_x)
        self.rows = rows
        NonFiniteCommand.__init__(self, source, command)
        shown = ", ".join(f"x[{i}]={np.ravel(state)[i]}" for i in bad_x[:6])
        if bad_x.size > 6:
            shown += f", ... ({bad_x.size} in all)"
        where = f" in batch rows {list(rows)}" if rows else ""
        message = (
            f"{source}: command or state non-finite at sample {self.sample}{where} (the "
            f"controller is unstable or its state overflowed); non-finite command entries "
            f"{bad_u.tolist()}, non-finite state entries: {shown or 'none'}"
        )
        self.args = (message,)


class LTIController:
    """Run a discrete state-space controller ``x⁺ = A x + B y``, ``u = C x + D y``.

    Parameters
    ----------
    K : control.StateSpace
        Discrete-time controller (``K.dt > 0``) mapping measurements to commands, with the sign
        convention ``u = K y`` (as :func:`lmi_design.hinfsyn` returns it).
    u_offset : array_like, shape (n_inputs,), optional
        Command added to the output (e.g. the operating-point input of a linearisation).
    y_offset : array_like, shape (n_outputs,), optional
        Measurement subtracted before the controller (the operating-point output).
    name : str
        Name used in logs and errors.

    Examples
    --------
    >>> import control
    >>> K = control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], 0.01)
    >>> c = LTIController(K)
    >>> c.step(0.0, [1.0]).tolist(), c.step(0.01, [1.0]).tolist()
    ([0.0], [1.0])
    """

    def __init__(
        self,
        K: control.StateSpace,
        *,
        u_offset: object | None = None,
        y_offset: object | None = None,
        name: str = "LTIController",
    ) -> None:
        if not isinstance(K, control.StateSpace):
            raise TypeError(f"K must be a control.StateSpace; got {type(K).__name__}")
        if not K.dt or K.dt is True or float(K.dt) <= 0:
            raise ValueError(
                f"K must be discrete-time with a numeric sample time; got dt={K.dt!r}. "
                "Discretise it first, e.g. with lmi_design.discretize_controller(K, dt)."
            )
        self.A = np.asarray(K.A, dtype=float)
        self.B = np.asarray(K.B, dtype=float)
        self.C = np.asarray(K.C, dtype=float)
        self.D = np.asarray(K.D, dtype=float)
        if not all(np.all(np.isfinite(m)) for m in (self.A, self.B, self.C, self.D)):
            raise ValueError("K has non-finite matrix entries")
        self.sample_time = float(K.dt)
        self.n_inputs = self.C.shape[0]
        self.n_outputs = self.B.shape[1]
        self.u_offset = self._vector(u_offset, self.n_inputs, "u_offset")
        self.y_offset = self._vector(y_offset, self.n_outputs, "y_offset")
        self.name = name
        self._xk = np.zeros(self.A.shape[0])
        self._xb = np.zeros((1, self.A.shape[0]))
        self._sample = 0
        self._sample_batch = 0

    @staticmethod
    def _vector(value: object | None, n: int, name: str) -> FloatArray:
        if value is None:
            return np.zeros(n)
        arr = np.asarray(value, dtype=float).reshape(-1)
        if arr.shape != (n,) or not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be a finite vector of length {n}; got {value!r}")
        return arr

    def linear_law(self) -> LinearLaw | None:
        """The discrete matrices for the compiled closed loop (:class:`plants.LinearLaw`).

        ``x_c+ = A x_c + B (y - y_offset)``, ``u = C x_c + D (y - y_offset) + u_offset``, from
        a zero state. None for a subclass that overrides :meth:`step` or :meth:`reset` (its
        behaviour may no longer be these matrices).
        """
        cls = type(self)
        if cls.step is not LTIController.step or cls.reset is not LTIController.reset:
            return None
        from plants.linear_law import LinearLaw  # runtime import: plants is optional here

        nc = self.A.shape[0]
        return LinearLaw(
            A=self.A,
            B=self.B,
            C=self.C,
            D=self.D,
            u_offset=self.u_offset,
            y_offset=self.y_offset,
            x_init=np.zeros(nc),
            E=np.zeros((nc, self.n_outputs)),
            sample_time=self.sample_time,
        )

    def reset(self) -> None:
        """Zero the controller state (and the sample count)."""
        self._xk = np.zeros(self.A.shape[0])
        self._sample = 0

    def step(self, t: float, y: FloatArray) -> FloatArray:
        """Output ``u = C x + D (y − y_offset) + u_offset`` and advance the state one sample.

        Raises
        ------
        NonFiniteControllerState
            If the command or the next state has a NaN or infinite entry (the state is then
            left at its last finite value and no command is emitted).
        """
        dy = check_measurement(y, self.n_outputs) - self.y_offset
        # A diverging state overflows here; the check below raises NonFiniteControllerState,
        # so numpy's RuntimeWarning (printed before the error) would only be noise.
        with np.errstate(over="ignore", invalid="ignore"):
            u = self.C @ self._xk + self.D @ dy + self.u_offset
            x_next = self.A @ self._xk + self.B @ dy
        if not (_all_finite(u) and _all_finite(x_next)):
            raise NonFiniteControllerState(self.name, self._sample, u, x_next)
        self._xk = x_next
        self._sample += 1
        return u

    def reset_batch(self, batch_size: int) -> None:
        """Prepare ``batch_size`` independent copies of the controller state (all zero)."""
        if int(batch_size) < 1:
            raise ValueError(f"batch_size must be >= 1; got {batch_size}")
        self._xb = np.zeros((int(batch_size), self.A.shape[0]))
        self._sample_batch = 0

    def step_batch(self, t: float, Y: FloatArray) -> FloatArray:
        """:meth:`step` for a batch: ``Y`` shape (B, n_outputs) → ``U`` shape (B, n_inputs).

        Raises :class:`NonFiniteControllerState` (naming the rows) like :meth:`step`.
        """
        Y = np.asarray(Y, dtype=float)
        if Y.ndim != 2 or Y.shape != (self._xb.shape[0], self.n_outputs):
            raise ValueError(
                f"Y must have shape ({self._xb.shape[0]}, {self.n_outputs}); got {Y.shape}"
            )
        if not np.all(np.isfinite(Y)):
            raise ValueError("Y must be finite")
        dY = Y - self.y_offset
        with np.errstate(over="ignore", invalid="ignore"):  # reported below, as in step()
            U = self._xb @ self.C.T + dY @ self.D.T + self.u_offset
            X_next = self._xb @ self.A.T + dY @ self.B.T
            total = float(U.sum()) + float(X_next.sum())
        if not math.isfinite(total):
            bad = ~(np.all(np.isfinite(U), axis=1) & np.all(np.isfinite(X_next), axis=1))
            if bad.any():
                rows = tuple(int(i) for i in np.flatnonzero(bad))
                raise NonFiniteControllerState(
                    self.name, self._sample_batch, U[rows[0]], X_next, rows=rows
                )
        self._xb = X_next
        self._sample_batch += 1
        return U
