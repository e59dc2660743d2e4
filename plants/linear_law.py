"""``LinearLaw``: the discrete matrices of a linear sampled controller, for the compiled loop.

A controller that is exactly linear between its measurement and its command can describe
itself as

.. math::

    x_{c,0} = x_{c,\\mathrm{init}} + E\\,(y_0 - y_{off}),\\qquad
    u_k = C x_{c,k} + D (y_k - y_{off}) + u_{off},\\qquad
    x_{c,k+1} = A x_{c,k} + B (y_k - y_{off}),

(``E`` lets a law start from its first measurement, as a dirty derivative does with
:math:`y_{-1} = y_0`). :func:`plants.simulate` and :func:`plants.simulate_batch` then run the
controller, the zero-order hold, the actuator saturation and the sensor models inside the
compiled pendulum kernel (:mod:`plants._compiled_closed_loop`) instead of calling
``controller.step`` from Python at every sample. Controllers offer it through a method
``linear_law() -> LinearLaw | None`` (:class:`controllers.LTIController`,
:class:`controllers.state_feedback.StateFeedbackController`); None means "not linear, use
``step``".

The matrices may carry a leading batch axis (one law per trajectory of a batch).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plants._validation import FloatArray
from plants.errors import InvalidSignal


def _array(value: object, name: str) -> FloatArray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidSignal(name, "a real array", repr(value)) from exc
    if not np.isfinite(arr).all():  # the method: ~1.4 µs less than np.all() a call
        raise InvalidSignal(name, "finite entries", "non-finite entries")
    return arr


#: The array fields of :class:`LinearLaw`.
_ARRAYS = ("A", "B", "C", "D", "u_offset", "y_offset", "x_init", "E")


@dataclass(frozen=True, eq=False)
class LinearLaw:
    """Discrete linear controller ``(A, B, C, D)`` with offsets and an initial state.

    Attributes
    ----------
    A : ndarray, shape (nc, nc) or (batch, nc, nc)
        Controller state transition (per sample).
    B : ndarray, shape (nc, p) or (batch, nc, p)
        Measurement to controller state.
    C : ndarray, shape (m, nc) or (batch, m, nc)
        Controller state to command.
    D : ndarray, shape (m, p) or (batch, m, p)
        Feedthrough.
    u_offset : ndarray, shape (m,) or (batch, m)
        Command added to the output (unit of the rig's input).
    y_offset : ndarray, shape (p,) or (batch, p)
        Measurement subtracted before the law (units of the outputs).
    x_init : ndarray, shape (nc,) or (batch, nc)
        Controller state before the first measurement.
    E : ndarray, shape (nc, p) or (batch, nc, p)
        Initial-state map: :math:`x_{c,0} = x_{init} + E (y_0 - y_{off})`.
    sample_time : float
        [s].
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray
    u_offset: FloatArray
    y_offset: FloatArray
    x_init: FloatArray
    E: FloatArray
    sample_time: float

    def __post_init__(self) -> None:
        for name in _ARRAYS:
            object.__setattr__(self, name, _array(getattr(self, name), name))
        ts = float(self.sample_time)
        if not math.isfinite(ts) or ts <= 0:
            raise InvalidSignal("sample_time", "a positive finite number [s]", repr(ts))
        object.__setattr__(self, "sample_time", ts)
        batched = self.A.ndim == 3
        lead = self.A.shape[:1] if batched else ()
        nc = self.A.shape[-1]
        m, p = self.D.shape[-2:] if self.D.ndim >= 2 else (-1, -1)
        expected = {
            "A": (*lead, nc, nc),
            "B": (*lead, nc, p),
            "C": (*lead, m, nc),
            "D": (*lead, m, p),
            "u_offset": (*lead, m),
            "y_offset": (*lead, p),
            "x_init": (*lead, nc),
            "E": (*lead, nc, p),
        }
        for name, shape in expected.items():
            got = getattr(self, name).shape
            if got != shape:
                raise InvalidSignal(f"LinearLaw.{name}", f"shape {shape}", f"shape {got}")

    @property
    def batch_size(self) -> int | None:
        """Number of laws along the leading batch axis, or None for one law."""
        return int(self.A.shape[0]) if self.A.ndim == 3 else None

    @property
    def n_states(self) -> int:
        """Controller order ``nc``."""
        return int(self.A.shape[-1])

    @property
    def n_inputs(self) -> int:
        """Commands ``m`` (the rig's inputs)."""
        return int(self.D.shape[-2])

    @property
    def n_outputs(self) -> int:
        """Measurements ``p`` (the rig's outputs)."""
        return int(self.D.shape[-1])

    def broadcast(self, batch_size: int) -> dict[str, FloatArray]:
        """Every array with a leading batch axis of ``batch_size``, C-contiguous.

        A batch of laws gives its own arrays (copies only where not contiguous); one law is
        repeated into fresh arrays by ``np.repeat`` (``np.broadcast_to`` then a copy was ~10 µs
        an array at B = 1000, mostly Python overhead; ``np.repeat`` 2-4 µs).
        """
        if self.batch_size is not None and self.batch_size != batch_size:
            raise InvalidSignal("linear law", f"a batch of {batch_size} laws", f"{self.batch_size}")
        out = {}
        for name in _ARRAYS:
            arr = getattr(self, name)
            if self.batch_size is None:
                out[name] = np.repeat(arr[None], batch_size, axis=0)
            else:
                out[name] = np.ascontiguousarray(arr, dtype=float)
        return out
