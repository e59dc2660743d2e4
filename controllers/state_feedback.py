"""Static state feedback ``u = u_ref − K (x̂ − x_ref)`` with dirty-derivative velocity estimates,
and the LQR stabiliser of the cart-pendulum.

States that no sensor measures but whose position is measured (the pendulum's ``alpha_dot``)
are estimated by a discrete *dirty derivative*: the continuous filter
:math:`V(s) = \\frac{\\omega_c s}{s + \\omega_c} Y(s)` with :math:`\\omega_c = 2\\pi f_c`,
discretised with the Tustin map :math:`s \\to \\frac{2}{T}\\frac{z-1}{z+1}`:

.. math::

    v_k = \\frac{(2 - \\omega_c T)\\, v_{k-1} + 2\\omega_c (y_k - y_{k-1})}{2 + \\omega_c T},

started at :math:`v_0 = 0`, :math:`y_{-1} = y_0` (no derivative kick at switch-on). It is a
differentiator below :math:`f_c` and a gain :math:`\\omega_c` above it, which bounds the noise
gain.
"""

from __future__ import annotations

import enum
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from controllers.law_errors import InvalidParameter
from controllers.protocol import FloatArray

if TYPE_CHECKING:
    from plants import Rig
    from plants.linear_law import LinearLaw

_log = logging.getLogger(__name__)


def _matrix(value: object, name: str, ndim: tuple[int, ...]) -> FloatArray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameter(name, "a real array", value) from None
    if arr.ndim not in ndim:
        raise InvalidParameter(name, f"an array with {' or '.join(map(str, ndim))} dims", arr.shape)
    if not np.all(np.isfinite(arr)):
        raise InvalidParameter(name, "finite entries", arr.tolist())
    return arr


class StateFeedbackController:
    """Sampled state feedback :math:`u = u_{ref} - K(\\hat x - x_{ref})`.

    Parameters
    ----------
    K : array_like, shape (m, n) or (batch, m, n)
        Feedback gain (a batch of gains is allowed for :meth:`step_batch` only).
    sample_time : float
        Sample time [s].
    x_ref : array_like, shape (n,), optional
        State reference (default 0).
    u_ref : array_like, shape (m,), optional
        Feedforward command (default 0).
    derivative_filter_hz : float
        Corner frequency :math:`f_c` [Hz] of the dirty derivative (below the Nyquist frequency).
    state_names, output_names : sequence of str, optional
        How ``y`` maps to ``x̂``: a state that is an output is read from ``y``; a state named
        ``<output>_dot`` is the dirty derivative of that output. If omitted, ``y`` is the state.
    name : str
        Name used in logs and errors.

    Examples
    --------
    >>> c = StateFeedbackController([[1.0, 0.5]], 0.01, state_names=("p", "p_dot"),
    ...                             output_names=("p",))
    >>> c.step(0.0, [0.2]).tolist()   # no derivative kick at the first sample
    [-0.2]
    """

    def __init__(
        self,
        K: object,
        sample_time: float,
        *,
        x_ref: object | None = None,
        u_ref: object | None = None,
        derivative_filter_hz: float = 20.0,
        state_names: Sequence[str] | None = None,
        output_names: Sequence[str] | None = None,
        name: str = "StateFeedbackController",
    ) -> None:
        K_arr = _matrix(K, "K", (2, 3))
        self.K = K_arr
        self.m, self.n = K_arr.shape[-2:]
        self.sample_time = float(sample_time)
        if not np.isfinite(self.sample_time) or self.sample_time <= 0:
            raise InvalidParameter("sample_time", "a finite float > 0", sample_time)
        self.x_ref = self._vector(x_ref, self.n, "x_ref")
        self.u_ref = self._vector(u_ref, self.m, "u_ref")
        fc = float(derivative_filter_hz)
        if not np.isfinite(fc) or fc <= 0 or fc >= 0.5 / self.sample_time:
            raise InvalidParameter(
                "derivative_filter_hz", f"in (0, {0.5 / self.sample_time:g}) Hz (Nyquist)", fc
            )
        self.derivative_filter_hz = fc
        wT = 2.0 * np.pi * fc * self.sample_time
        self._a = (2.0 - wT) / (2.0 + wT)
        self._b = 2.0 * (2.0 * np.pi * fc) / (2.0 + wT)
        self._direct, self._derived = self._state_map(state_names, output_names)
        self._direct_states = [i for i, _ in self._direct]
        self._direct_outputs = [j for _, j in self._direct]
        self._derived_states = [i for i, _ in self._derived]
        self._derived_outputs = [j for _, j in self._derived]
        self.n_outputs = len(output_names) if output_names is not None else self.n
        self.name = name
        self.reset()

    @staticmethod
    def _vector(value: object | None, n: int, name: str) -> FloatArray:
        if value is None:
            return np.zeros(n)
        arr = _matrix(value, name, (1,))
        if arr.shape != (n,):
            raise InvalidParameter(name, f"shape ({n},)", arr.shape)
        return arr

    def _state_map(
        self, state_names: Sequence[str] | None, output_names: Sequence[str] | None
    ) -> tuple[list[tuple[int, int]], list[tuple[int, int]]]:
        """(state, output) pairs read directly and estimated by dirty derivative."""
        if state_names is None and output_names is None:
            return [(i, i) for i in range(self.n)], []
        if state_names is None or output_names is None:
            raise InvalidParameter("state_names/output_names", "both given or both omitted", None)
        states, outputs = list(state_names), list(output_names)
        if len(states) != self.n:
            raise InvalidParameter(
                "state_names", f"{self.n} names (K has {self.n} columns)", states
            )
        direct, derived = [], []
        for i, s in enumerate(states):
            if s in outputs:
                direct.append((i, outputs.index(s)))
            elif s.endswith("_dot") and s[: -len("_dot")] in outputs:
                derived.append((i, outputs.index(s[: -len("_dot")])))
            else:
                raise InvalidParameter(
                    "state_names", f"each state an output or '<output>_dot' of {outputs}", s
                )
        return direct, derived

    # ----------------------------------------------------------------- single
    def reset(self) -> None:
        """Forget the derivative filters' memory."""
        self._prev: FloatArray | None = None
        self._rates = np.zeros((1, len(self._derived)))

    def step(self, t: float, y: FloatArray) -> FloatArray:
        """Command for the measurement ``y`` (n_outputs,); see the class docstring."""
        if self.K.ndim == 3:
            raise InvalidParameter("K", "shape (m, n) for step(); use step_batch()", self.K.shape)
        yv = np.asarray(y, dtype=float).reshape(-1)
        if yv.shape != (self.n_outputs,):
            raise InvalidParameter("y", f"shape ({self.n_outputs},)", yv.shape)
        if not np.isfinite(yv).all():
            raise InvalidParameter("y", "finite measurements", yv.tolist())
        # The same formulas as step_batch() on one row, without the batch bookkeeping.
        x = np.empty(self.n)
        x[self._direct_states] = yv[self._direct_outputs]
        if self._derived:
            now = yv[self._derived_outputs]
            prev = now if self._prev is None else self._prev[0]
            rates = self._a * self._rates[0] + self._b * (now - prev)
            self._rates = rates[None, :]
            self._prev = now[None, :].copy()
            x[self._derived_states] = rates
        return self.u_ref - self.K @ (x - self.x_ref)

    # ------------------------------------------------------------ matrices
    def linear_law(self) -> LinearLaw | None:
        r"""The law as discrete matrices for the compiled closed loop (:class:`plants.LinearLaw`).

        The controller state is :math:`x_c = (v, y^-)`: the dirty-derivative rates and the
        previous values of the differentiated outputs. With :math:`K_i` the column of ``K``
        of a directly measured state and :math:`K_j` that of a differentiated one,

        .. math::

            v^+ = a v - b y^- + b y_j,\quad (y^-)^+ = y_j,\quad
            u = u_{ref} + K x_{ref} - \sum_i K_i y_i - \sum_j K_j (a v_j - b y^-_j + b y_j),

        started at :math:`v = 0`, :math:`y^- = y_0` (``E``). A batch of gains (``K`` of shape
        (batch, m, n)) gives a batch of laws. None for a subclass that overrides
        :meth:`step`, :meth:`step_batch` or :meth:`reset`.
        """
        cls = type(self)
        base = StateFeedbackController
        if cls.step is not base.step or cls.step_batch is not base.step_batch:
            return None
        if cls.reset is not base.reset:
            return None
        from plants.linear_law import LinearLaw  # runtime import: plants is optional here

        K = self.K
        lead = K.shape[:-2]
        nd = len(self._derived)
        p = self.n_outputs
        A = np.zeros((*lead, 2 * nd, 2 * nd))
        Bm = np.zeros((*lead, 2 * nd, p))
        C = np.zeros((*lead, self.m, 2 * nd))
        D = np.zeros((*lead, self.m, p))
        E = np.zeros((*lead, 2 * nd, p))
        for i, j in self._direct:
            D[..., :, j] -= K[..., :, i]
        for k, (i, j) in enumerate(self._derived):
            A[..., k, k] = self._a
            A[..., k, nd + k] = -self._b
            Bm[..., k, j] = self._b
            Bm[..., nd + k, j] = 1.0
            E[..., nd + k, j] = 1.0
            C[..., :, k] = -K[..., :, i] * self._a
            C[..., :, nd + k] = K[..., :, i] * self._b
            D[..., :, j] -= K[..., :, i] * self._b
        u_offset = self.u_ref + np.einsum("...mn,n->...m", K, self.x_ref)
        return LinearLaw(
            A=A,
            B=Bm,
            C=C,
            D=D,
            u_offset=u_offset,
            y_offset=np.zeros((*lead, p)),
            x_init=np.zeros((*lead, 2 * nd)),
            E=E,
            sample_time=self.sample_time,
        )

    # ------------------------------------------------------------------ batch
    def reset_batch(self, batch_size: int) -> None:
        """Prepare filter memory for ``batch_size`` parallel copies (:meth:`step_batch`)."""
        self._prev = None
        self._rates = np.zeros((int(batch_size), len(self._derived)))

    def step_batch(self, t: float, Y: FloatArray) -> FloatArray:
        """Commands ``(batch, m)`` for measurements ``Y`` of shape ``(batch, n_outputs)``."""
        Y = np.asarray(Y, dtype=float)
        if Y.ndim != 2 or Y.shape[1] != self.n_outputs:
            raise InvalidParameter("y", f"shape (batch, {self.n_outputs})", Y.shape)
        if not np.all(np.isfinite(Y)):
            raise InvalidParameter("y", "finite measurements", Y.tolist())
        B = Y.shape[0]
        if self._rates.shape[0] != B:
            self.reset_batch(B)
        X = np.empty((B, self.n))
        for i, j in self._direct:
            X[:, i] = Y[:, j]
        if self._derived:
            cols = [j for _, j in self._derived]
            now = Y[:, cols]
            prev = now if self._prev is None else self._prev
            self._rates = self._a * self._rates + self._b * (now - prev)
            self._prev = now.copy()
            for k, (i, _) in enumerate(self._derived):
                X[:, i] = self._rates[:, k]
        E = X - self.x_ref
        if self.K.ndim == 3:
            if self.K.shape[0] != B:
                raise InvalidParameter("y", f"batch of {self.K.shape[0]} (as K)", Y.shape)
            U = self.u_ref - np.einsum("bmn,bn->bm", self.K, E)
        else:
            U = self.u_ref - E @ self.K.T
        return U

    def __repr__(self) -> str:
        return f"{self.name}(K shape {self.K.shape}, sample_time={self.sample_time})"


class LqrStatus(enum.Enum):
    """Outcome of an LQR design."""

    #: Every discrete closed-loop eigenvalue lies strictly inside the unit circle.
    STABLE = "stable"
    #: The Riccati solution exists but the closed loop is not stable (should not happen).
    UNSTABLE = "unstable"


@dataclass(frozen=True)
class LqrDesign:
    """A discrete LQR state-feedback design.

    Attributes
    ----------
    K : ndarray, shape (m, n)
        Gain of :math:`u_k = -K x_k` minimising :math:`\\sum x^T Q x + u^T R u`.
    closed_loop_poles : ndarray, shape (n,)
        Eigenvalues of :math:`A_d - B_d K` (discrete time).
    sample_time : float
        [s].
    Q, R : ndarray
        The weights.
    status : LqrStatus
    controller : StateFeedbackController
        Ready to run on the rig (dirty derivative for unmeasured rates).
    """

    K: FloatArray
    closed_loop_poles: Any
    sample_time: float
    Q: FloatArray
    R: FloatArray
    status: LqrStatus
    controller: StateFeedbackController


def pendulum_lqr(
    rig: Rig | None = None,
    *,
    sample_time: float = 0.01,
    Q: object | None = None,
    R: object | None = None,
    derivative_filter_hz: float = 20.0,
) -> LqrDesign:
    """LQR stabiliser of the cart-pendulum about the upright position.

    The rig is linearised at :math:`x = 0, u = 0` (dry friction left out, viscous and back-EMF
    kept), discretised with zero-order hold at ``sample_time``, and the discrete Riccati
    equation is solved by ``control.dlqr``. Default weights (Bryson's rule): 0.05 rad,
    1 rad/s, 0.2 m, 0.5 m/s and half the input range (5 V or 25 N), which leaves headroom for
    the friction and keeps the loop robust to the 20 Hz dirty derivative's lag (with the full
    range as weight the lag drives a saturated oscillation).

    Parameters
    ----------
    rig : plants.CartPendulum, optional
        The rig (default: ``plants.CartPendulum()``, voltage input).
    sample_time : float
        [s].
    Q : array_like, shape (4, 4), optional
        State weight.
    R : array_like, shape (1, 1), optional
        Input weight.
    derivative_filter_hz : float
        Dirty-derivative corner for ``alpha_dot`` [Hz].

    Returns
    -------
    LqrDesign

    Examples
    --------
    >>> design = pendulum_lqr()
    >>> design.status.value, bool(abs(design.closed_loop_poles).max() < 1)
    ('stable', True)
    """
    import control

    import plants

    rig = rig if rig is not None else plants.CartPendulum()
    if not isinstance(rig, plants.CartPendulum):
        raise InvalidParameter("rig", "a plants.CartPendulum", type(rig).__name__)
    try:
        sample_time_s = float(sample_time)
    except (TypeError, ValueError):
        raise InvalidParameter("sample_time", "a finite float > 0 [s]", sample_time) from None
    if not (np.isfinite(sample_time_s) and sample_time_s > 0):
        raise InvalidParameter("sample_time", "a finite float > 0 [s]", sample_time)
    sys = rig.linearize(np.zeros(4), np.zeros(1))
    A, B = np.asarray(sys.A), np.asarray(sys.B)[:, : rig.n_inputs]
    u_max = float(rig.input_limits[1][0])
    Qm = np.diag([1 / 0.05**2, 1.0, 1 / 0.2**2, 1 / 0.5**2]) if Q is None else _matrix(Q, "Q", (2,))
    Rm = np.array([[1 / (0.5 * u_max) ** 2]]) if R is None else _matrix(R, "R", (2,))
    if Qm.shape != (4, 4):
        raise InvalidParameter("Q", "shape (4, 4)", Qm.shape)
    if Rm.shape != (1, 1):
        raise InvalidParameter("R", "shape (1, 1)", Rm.shape)
    disc = control.c2d(control.ss(A, B, np.eye(4), np.zeros((4, 1))), sample_time, method="zoh")
    Ad, Bd = np.asarray(disc.A), np.asarray(disc.B)
    K, _, poles = control.dlqr(Ad, Bd, Qm, Rm)
    K = np.asarray(K, dtype=float)
    status = LqrStatus.STABLE if np.max(np.abs(poles)) < 1.0 else LqrStatus.UNSTABLE
    if status is LqrStatus.UNSTABLE:
        _log.warning("pendulum LQR closed loop is not stable: |poles| = %s", np.abs(poles))
    controller = StateFeedbackController(
        K,
        sample_time,
        derivative_filter_hz=derivative_filter_hz,
        state_names=rig.state_names,
        output_names=rig.output_names,
        name="PendulumLQR",
    )
    return LqrDesign(K, np.asarray(poles), float(sample_time), Qm, Rm, status, controller)
