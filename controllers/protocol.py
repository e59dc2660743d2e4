"""The Controller protocol: what every control law in frictionlab looks like from outside.

The same object runs in :func:`plants.simulate`, against the rig emulator and on a rig through
:mod:`hw_io`. A controller is sampled: it is called once per ``sample_time`` seconds with the
measured output vector ``y`` (SI units, ordered as the rig's ``output_names``) and returns the
actuator command vector ``u`` (ordered as the rig's ``input_names``), held constant (zero-order
hold) until the next call.

Optional: a controller may also have ``warm_up() -> float``, which builds what it would
otherwise build on first need (e.g. :meth:`mpc.MPCController.warm_up`) and returns the seconds
it took. The rig runner (:mod:`hw_io.runner`) calls it before arming, off the real-time clock;
it is not part of the protocol check.
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from controllers.errors import NonFiniteCommand

FloatArray = NDArray[np.float64]


@runtime_checkable
class Controller(Protocol):
    """A sampled control law.

    Attributes
    ----------
    sample_time : float
        Sampling period in seconds (> 0).
    """

    sample_time: float

    def reset(self) -> None:
        """Return to the initial internal state (filters, integrators, estimates)."""
        ...

    def step(self, t: float, y: FloatArray) -> FloatArray:
        """Compute the command for the measurement ``y`` taken at time ``t`` [s].

        Parameters
        ----------
        t : float
            Time of the sample in seconds.
        y : ndarray, shape (n_outputs,)
            Measured outputs in SI units.

        Returns
        -------
        ndarray, shape (n_inputs,)
            Actuator command; always finite.
        """
        ...


#: Commands up to this length are checked element by element with :func:`math.isfinite` on
#: their Python floats; longer ones (batched commands, ``B·m``) with one ``np.isfinite``.
#: ``np.isfinite`` on a 1–4 element array costs ~5–7 times the loop (its ufunc overhead);
#: the loop grows ~40 ns per element, so the vectorised check wins from a few dozen.
_SCALAR_CHECK_MAX = 32


def checked_command(u: object, n_inputs: int, *, source: str) -> FloatArray:
    """Return ``u`` as a finite float vector of length ``n_inputs`` or raise.

    Every runner (simulator, emulator host, rig runner) passes controller output through this
    function, so a non-finite command never reaches an actuator. Every element is checked; it
    runs every tick, so a float64 vector is not copied and a short one is checked on its Python
    floats (cheaper than a NumPy ufunc call on a tiny array).

    Parameters
    ----------
    u : array_like
        The controller output, ``n_inputs`` values (any shape with that many elements).
    n_inputs : int
        Expected length.
    source : str
        Name of the controller, used in the error message.

    Returns
    -------
    ndarray, shape (n_inputs,)
        ``u`` as float64 (``u`` itself when it already is a float64 vector of that length).

    Raises
    ------
    NonFiniteCommand
        If ``u`` has NaN or infinite entries; the message names the first such element.
    ValueError
        If ``u`` does not have ``n_inputs`` entries.

    Examples
    --------
    >>> checked_command([0.5, -1.0], 2, source="pid").tolist()
    [0.5, -1.0]
    """
    if type(u) is np.ndarray and u.dtype == np.float64 and u.ndim == 1:
        arr: FloatArray = u
    else:
        arr = np.asarray(u, dtype=float).reshape(-1)
    if arr.shape != (n_inputs,):
        raise ValueError(
            f"{source}.step() returned a command of shape {np.asarray(u).shape}; expected ({n_inputs},)"
        )
    if n_inputs <= _SCALAR_CHECK_MAX:
        if not all(map(math.isfinite, arr.tolist())):
            raise _non_finite(source, arr)
    elif not np.isfinite(arr).all():
        raise _non_finite(source, arr)
    return arr


def _non_finite(source: str, arr: FloatArray) -> NonFiniteCommand:
    """A :class:`NonFiniteCommand` whose message also names the first non-finite element."""
    index = int(np.flatnonzero(~np.isfinite(arr))[0])
    err = NonFiniteCommand(source, arr)
    err.args = (f"{err.args[0]}: element {index} is {float(arr[index])!r}",)
    return err


def check_measurement(y: object, n_outputs: int, *, name: str = "y") -> FloatArray:
    """Validate a measurement vector where it enters a controller.

    Raises
    ------
    ValueError
        If ``y`` has the wrong length or non-finite entries.
    """
    arr = np.asarray(y, dtype=float).reshape(-1)
    if arr.shape != (n_outputs,):
        raise ValueError(f"{name} must have shape ({n_outputs},); got shape {np.asarray(y).shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite; got {arr.tolist()}")
    return arr
