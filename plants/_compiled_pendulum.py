"""Optional numba-compiled fast path of the cart-pendulum's exact stick–slip physics.

:class:`CompiledPendulumStepper` (one trajectory, used by :class:`plants.RigSimulation`) and
:class:`CompiledPendulumBatch` (``B`` trajectories with their own parameters, used by
:func:`plants.simulate_batch`) run the stick–slip algorithm of the pure-Python reference
(:class:`plants.stick_slip.StickSlipStepper` with :meth:`plants.CartPendulum._fused_rk4`):
without end stops the step of :mod:`plants._fast_pendulum_kernels` (fast trigonometry and
reduced stuck-mode equations: the reference's trajectories to rounding, tested to 1e-10 with
the same events), with end stops the operation-for-operation mirror in
:mod:`plants._pendulum_kernels` / :mod:`plants._end_stop_kernels`.

numba is optional. It is imported on first use, not with :mod:`plants`; without it
:func:`kernels` returns None, a debug message is logged and the callers use the reference path.
``compiled=False`` on :func:`plants.simulate`, :func:`plants.simulate_batch` and
:class:`plants.RigSimulation` (or :data:`ENABLED` = False) forces the reference path.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plants._validation import FloatArray
from plants.errors import StepperFailure
from plants.events import EventKind, StickSlipEvent
from plants.rig import Rig
from plants.stick_slip import _MAX_EVENTS_PER_STEP

_log = logging.getLogger(__name__)

#: Set to False to make the automatic choice (``compiled=None``) use the reference path.
ENABLED = True

#: The constants the kernels read, in order (float64 vector of shape (10,) per trajectory):
#: rod inertia about the pivot [kg m²], total mass [kg], m l_c [kg m], m l_c g [N m],
#: J Mt [kg² m²], cart damping [N s/m], pivot damping [N m s/rad], input gain [N per input
#: unit], Coulomb force [N], break-away force [N].
CONSTANT_NAMES = ("J", "Mt", "mlc", "mlcg", "JMt", "bx", "ba", "ku", "fc", "fs")

_KINDS = (EventKind.STICK, EventKind.SLIP, EventKind.REVERSAL, EventKind.IMPACT)
_IMPACT = 3  # plants._end_stop_kernels.IMPACT (that module imports numba)
_UNLOADED: Any = object()
_kernels: Any = _UNLOADED


def kernels() -> ModuleType | None:
    """The compiled kernel module, or None when numba cannot be imported (logged at debug).

    The first call imports numba (about a second); compilation happens on the first kernel
    call, or is loaded from numba's on-disk cache (``cache=True``). See :func:`warm_up`.
    """
    global _kernels
    if _kernels is _UNLOADED:
        try:
            from plants import _pendulum_kernels
        except ImportError as exc:  # numba missing or broken: the reference path serves
            _log.debug("numba unavailable (%s): using the pure-Python stick-slip stepper", exc)
            _kernels = None
        else:
            _kernels = _pendulum_kernels
    return _kernels


def supports(rig: Rig) -> bool:
    """True if the compiled path models ``rig`` (exactly the :class:`CartPendulum` class).

    Subclasses may change the equations, so they keep the generic reference path.
    """
    from plants.pendulum import CartPendulum

    return type(rig) is CartPendulum


def resolve(compiled: bool | None, rig: Rig) -> ModuleType | None:
    """The kernels to use for ``rig``, or None for the reference path.

    Parameters
    ----------
    compiled : bool or None
        None: compiled when numba is available and the rig is supported (and :data:`ENABLED`);
        True: compiled, or raise; False: the reference path.
    rig : Rig
        The rig to simulate.

    Raises
    ------
    ValueError
        ``compiled=True`` for a rig the compiled path does not model.
    ImportError
        ``compiled=True`` without numba.
    """
    if compiled is False or (compiled is None and not ENABLED):
        return None
    if not supports(rig):
        if compiled:
            raise ValueError(
                f"compiled=True: the compiled path models only the CartPendulum, not "
                f"{type(rig).__name__}; use compiled=None or False"
            )
        return None
    module = kernels()
    if module is None and compiled:
        raise ImportError(
            "compiled=True needs numba: pip install 'numba>=0.60' (or frictionlab[fast])"
        )
    return module


def pendulum_constants(rig: Rig) -> FloatArray:
    """The kernel constants of a pendulum (shape (10,), order :data:`CONSTANT_NAMES`).

    Products are formed here as ``_fused_rk4`` forms them (``mlc * g``, ``J * Mt``), so the
    compiled arithmetic is the reference's operation for operation.
    """
    c = rig._c
    return np.array(
        [c.J, c.Mt, c.mlc, c.mlc * c.g, c.J * c.Mt, c.bx, c.ba, c.ku, c.fc, c.fs], dtype=float
    )


def pendulum_constants_batch(rigs: Sequence[Rig]) -> FloatArray:
    """:func:`pendulum_constants` of every rig, shape (B, 10), built with one array call."""
    rows = []
    for rig in rigs:
        c = rig._c
        rows.append([c.J, c.Mt, c.mlc, c.mlc * c.g, c.J * c.Mt, c.bx, c.ba, c.ku, c.fc, c.fs])
    return np.array(rows, dtype=float).reshape(len(rows), len(CONSTANT_NAMES))


_WARM = False


def _warm_once() -> None:
    """:func:`warm_up` the first time it is called in this process."""
    global _WARM
    if not _WARM:
        warm_up()
        _WARM = True


def warm_up() -> float | None:
    """Import numba and compile (or load from cache) the kernels; the wall time it took [s].

    None if numba is unavailable. Call it before timing the compiled path.
    """
    t0 = time.perf_counter()
    module = kernels()
    if module is None:
        return None
    from plants import _fast_pendulum_kernels
    from plants.pendulum import CartPendulum

    _fast_pendulum_kernels.advance_batch(
        pendulum_constants(CartPendulum())[None, :],
        np.zeros((1, 4)),
        np.zeros(1),
        np.zeros(1),
        0.0,
        0,
        1,
        1e-3,
        np.full(1, -1, dtype=np.int64),
        np.zeros((1, 3)),
    )
    return time.perf_counter() - t0


def compile_cache_hits() -> int:
    """How many kernel signatures were loaded from numba's disk cache (0 without numba)."""
    module = kernels()
    if module is None:
        return 0
    from plants import _fast_pendulum_kernels

    return int(sum(_fast_pendulum_kernels.advance_batch.stats.cache_hits.values()))


def _event(
    t: float, joint: str, kind: EventKind, position: float, holding: float, velocity: float
) -> StickSlipEvent:
    """A :class:`StickSlipEvent` without the frozen dataclass's ``__init__``.

    That ``__init__`` sets each field through ``object.__setattr__`` (~1.6 µs an event; a
    batch of a thousand trajectories converts a thousand or more of them after the kernel).
    The fields are written straight into the instance ``__dict__`` (equal, hashable and
    picklable as if constructed; a test compares them with constructed ones).
    """
    ev = _NEW(StickSlipEvent)
    ev.__dict__.update(
        t=t, joint=joint, kind=kind, position=position, holding_force=holding,
        impact_velocity=velocity,
    )  # fmt: skip
    return ev


_NEW = object.__new__


def _events(rows: FloatArray, joint: str, stop_state: str = "x") -> list[StickSlipEvent]:
    """Event rows ``(trajectory, t, kind, x, holding force)`` as StickSlipEvents.

    An impact row (kind 3) holds the impact velocity in its last column and names the stopped
    state ``stop_state`` as its joint (as :mod:`plants.end_stops` does).
    """
    out = []
    for _, t, code, position, last in rows.tolist():  # Python floats, one conversion
        kind = int(code)
        if kind == _IMPACT:
            out.append(_event(t, stop_state, EventKind.IMPACT, position, 0.0, last))
        else:
            out.append(_event(t, joint, _KINDS[kind], position, last, 0.0))
    return out


def events_by_trajectory(
    EV: FloatArray, counts: NDArray[np.int64], joint: str
) -> list[list[StickSlipEvent]]:
    """The events of every trajectory from per-trajectory slices.

    Parameters
    ----------
    EV : ndarray, shape (B, room, 5)
        Trajectory ``i``'s event rows are ``EV[i, :counts[i]]``.
    counts : ndarray of int, shape (B,)
        Rows used per trajectory (0 for none).
    joint : str
        Friction joint name.

    Returns
    -------
    list of B lists of StickSlipEvent
        Gathered with one boolean index and one ``tolist`` (per-trajectory slices cost about
        a microsecond each).
    """
    B = EV.shape[0]
    out: list[list[StickSlipEvent]] = [[] for _ in range(B)]
    if not counts.any():
        return out
    rows = EV[np.arange(EV.shape[1]) < counts[:, None]]
    owners = np.repeat(np.arange(B), counts).tolist()
    for i, ev in zip(owners, _events(rows, joint), strict=True):
        out[i].append(ev)
    return out


def _report(status: FloatArray, n_steps: int, X: FloatArray) -> None:
    """Log crowded steps and raise :class:`StepperFailure` as the reference does."""
    failed = np.nonzero(status[:, 0] < n_steps)[0]
    crowded = np.nonzero(status[:, 1] > 0)[0]
    for i in crowded.tolist():
        _log.warning(
            "more than %d stick-slip events in one step at t=%.6f s (%d such steps)",
            _MAX_EVENTS_PER_STEP,
            status[i, 2],
            int(status[i, 1]),
        )
    if failed.size:
        # The reference stops at the earliest failing step (lowest index among equals).
        i = int(failed[np.argmin(status[failed, 0])])  # argmin: the first of equals
        raise StepperFailure(float(status[i, 2]), X[i].tolist())


def _batch_kernel(module: ModuleType, stop: FloatArray | None) -> Any:
    """The batch kernel: ``module.advance_batch``, or with the cart's end stops bound.

    ``stop`` is ``(lower [m], upper [m], restitution)`` for
    :func:`plants._end_stop_kernels.advance_batch_stops`, or None for no stops. The returned
    callable takes :func:`plants._pendulum_kernels.advance_batch`'s arguments.
    """
    if stop is None:
        from plants import _fast_pendulum_kernels

        return _fast_pendulum_kernels.advance_batch
    from plants import _end_stop_kernels

    stop_array = np.asarray(stop, dtype=float)
    kernel: Any = _end_stop_kernels.advance_batch_stops

    def advance(*args: Any) -> Any:
        return kernel(*args, stop_array)

    return advance


class CompiledPendulumStepper:
    """Compiled drop-in for :class:`plants.stick_slip.StickSlipStepper` on a CartPendulum.

    Parameters
    ----------
    rig : CartPendulum
        The pendulum model (its constants are read once).
    dt : float
        Physics step [s].
    module : module
        The kernels (:func:`kernels`).

    Attributes
    ----------
    events : list of StickSlipEvent
        Every stick, slip and reversal so far.
    """

    def __init__(
        self, rig: Rig, dt: float, module: ModuleType, stop: FloatArray | None = None
    ) -> None:
        # Compile (or load from numba's cache) now, at construction: the first advance() must
        # not stall a real-time loop (the rig emulator) for the JIT's 0.7-14 s.
        _warm_once()
        self.rig = rig
        self.dt = dt
        self.events: list[StickSlipEvent] = []
        self._joint = rig.friction_joint_names[0]
        self._advance: Any = _batch_kernel(module, stop)
        if stop is not None:
            # Compile (or load) the stop kernel now too, not inside the first advance().
            self._advance(
                pendulum_constants(rig)[None, :],
                np.zeros((1, 4)),
                np.zeros(1),
                np.zeros(1),
                0.0,
                0,
                1,
                dt,
                np.full(1, -1, dtype=np.int64),
                np.zeros((1, 3)),
            )
        # Persistent one-row buffers: a call costs the kernel's dispatch, not allocations.
        self._P = pendulum_constants(rig)[None, :].copy()
        self._X = np.zeros((1, 4))
        self._U = np.zeros(1)
        self._D = np.zeros(1)
        self._mem = np.full(1, module.UNKNOWN, dtype=np.int64)
        self._status = np.zeros((1, 3))

    def _run(self, t0: float, step0: int, x: Sequence[float], u: float, d: float, n: int) -> Any:
        X = self._X
        X[0] = x
        self._U[0] = u
        self._D[0] = d
        rows = self._advance(
            self._P, X, self._U, self._D, t0, step0, n, self.dt, self._mem, self._status
        )
        if rows.shape[0]:
            self.events.extend(_events(rows, self._joint))
        status = self._status
        if status[0, 0] != n or status[0, 1]:
            _report(status, n, X)
        return X[0].tolist()

    def step(self, t: float, x: Sequence[float], u: Sequence[float], d: Sequence[float]) -> Any:
        """Advance ``x`` (4 floats) from time ``t`` [s] by one physics step; a list of floats."""
        return self._run(t, 0, x, u[0], d[0], 1)

    def advance(
        self,
        step0: int,
        x: Sequence[float],
        u: Sequence[float],
        d: Sequence[float],
        n_steps: int,
    ) -> list[float]:
        """``n_steps`` physics steps from step index ``step0`` (``t = step0 dt``), inputs held.

        Parameters
        ----------
        step0 : int
            Index of the first step.
        x : sequence of float, length 4
            State ``(alpha, alpha_dot, x, x_dot)`` [rad, rad/s, m, m/s].
        u, d : sequence of float, length 1
            Held input and cart disturbance force [N].
        n_steps : int
            Number of steps.

        Returns
        -------
        list of float
            The state after the steps.
        """
        return self._run(0.0, step0, x, u[0], d[0], n_steps)


class CompiledPendulumBatch:
    """Compiled drop-in for :class:`plants.batch_stepper.BatchStickSlipStepper` (pendulums).

    Parameters
    ----------
    rigs : sequence of CartPendulum
        One rig per trajectory (parameters may differ).
    dt : float
        Physics step [s].
    module : module
        The kernels (:func:`kernels`).

    Attributes
    ----------
    events : list of list of StickSlipEvent
        Per trajectory.
    """

    def __init__(
        self,
        rigs: Sequence[Rig],
        dt: float,
        module: ModuleType,
        stop: FloatArray | None = None,
    ) -> None:
        self.rigs = list(rigs)
        self.dt = dt
        self.B = len(self.rigs)
        self._joint = self.rigs[0].friction_joint_names[0]
        self._advance: Any = _batch_kernel(module, stop)
        self._P = pendulum_constants_batch(self.rigs)
        self._mem = np.full(self.B, module.UNKNOWN, dtype=np.int64)
        self._status = np.zeros((self.B, 3))
        self.events: list[list[StickSlipEvent]] = [[] for _ in range(self.B)]

    def _run(
        self, t0: float, step0: int, X: FloatArray, U: FloatArray, D: FloatArray, n: int
    ) -> FloatArray:
        out = np.array(X, dtype=float, order="C")  # the kernel advances it in place
        U1 = np.ascontiguousarray(U[:, 0], dtype=float)
        D1 = np.ascontiguousarray(D[:, 0], dtype=float)
        rows = self._advance(self._P, out, U1, D1, t0, step0, n, self.dt, self._mem, self._status)
        if rows.shape[0]:
            # Rows come grouped by trajectory: split at the changes of the index column.
            index = rows[:, 0].astype(np.int64)
            cuts = np.flatnonzero(np.diff(index)) + 1
            for chunk in np.split(rows, cuts):
                self.events[int(chunk[0, 0])].extend(_events(chunk, self._joint))
        status = self._status
        if (status[:, 0] != n).any() or status[:, 1].any():
            _report(status, n, out)
        return out

    def step(self, t: float, X: FloatArray, U: FloatArray, D: FloatArray) -> FloatArray:
        """Advance ``X`` (B, 4) from ``t`` [s] by one step with ``U`` (B, 1), ``D`` (B, 1)."""
        return self._run(t, 0, X, U, D, 1)

    def advance(
        self, step0: int, X: FloatArray, U: FloatArray, D: FloatArray, n_steps: int
    ) -> FloatArray:
        """``n_steps`` physics steps of every trajectory from step index ``step0``, inputs held.

        Parameters
        ----------
        step0 : int
            Index of the first step (``t = step0 dt``).
        X : ndarray, shape (B, 4)
            States [rad, rad/s, m, m/s] (not modified).
        U : ndarray, shape (B, 1)
            Held inputs.
        D : ndarray, shape (B, 1)
            Held cart disturbance forces [N].
        n_steps : int
            Number of steps.

        Returns
        -------
        ndarray, shape (B, 4)
            The states after the steps.
        """
        return self._run(0.0, step0, X, U, D, n_steps)
