"""The compiled closed loop: a linear controller and the pendulum physics in one numba kernel.

:func:`plants.simulate` and :func:`plants.simulate_batch` use it instead of stepping the
controller from Python when all of these hold (:func:`linear_law_of`):

- the compiled pendulum physics is selected (``compiled`` None or True and numba importable,
  :func:`plants._compiled_pendulum.resolve`);
- the controller describes itself as a :class:`plants.linear_law.LinearLaw`
  (``controller.linear_law()`` returns one, e.g. :class:`controllers.LTIController`,
  :class:`controllers.state_feedback.StateFeedbackController`);
- the disturbance is constant (a callable ``d(t, x)`` needs Python at every step), and no
  sensor channel has a lag.

The result is the Python path's trajectory to rounding (tested to 1e-12 noise-free, and bit
for bit in the noise: the standard normals are drawn beforehand from the run's generator in the
order the Python path draws them — per sample, per noisy channel, per trajectory). The
controller object is ``reset()`` but not stepped. A non-finite command stops the run inside the
kernel before it is integrated and raises :class:`controllers.NonFiniteCommand`, as
:func:`controllers.checked_command` does on the Python path.

Batches run over threads (numba ``prange``): without end stops in blocks of up to
:data:`LANE_WIDTH` trajectories stepped as vectorised lanes
(:func:`plants._closed_loop_kernels.closed_loop_lanes`; the bits of each trajectory run alone),
with end stops one trajectory per iteration; each trajectory keeps its events in its own fixed
slice, and the rare trajectory that fills it is re-run serially.
"""

from __future__ import annotations

import functools
import logging
import operator
import os
import threading
from collections.abc import Callable, Iterator, Sequence
from types import ModuleType
from typing import Any, cast, overload

import numpy as np
from numpy.typing import NDArray

from plants import _compiled_pendulum, _thread_pinning
from plants._validation import FloatArray
from plants.errors import InvalidSignal, StepperFailure
from plants.events import StickSlipEvent
from plants.linear_law import LinearLaw
from plants.rig import Rig
from plants.sensors import SensorSuite

_log = logging.getLogger(__name__)

_UNLOADED: Any = object()
_kernels: Any = _UNLOADED
#: Event rows each trajectory of a parallel batch may keep before it is re-run serially.
EVENTS_PER_TRAJECTORY = 128
#: Largest number of trajectories per lane block of the parallel batch without end stops:
#: :data:`plants._fast_pendulum_kernels.LANE_WIDTH` (a block always steps that many lanes,
#: the ones beyond its trajectories being padding at rest).
LANE_WIDTH = 64


def _lane_width(B: int) -> int:
    """Trajectories per block for ``B``: as few blocks as cover ``B``, filled equally.

    A block always steps :data:`LANE_WIDTH` lanes (the rest padding), so splitting fewer
    than ``2 * LANE_WIDTH`` trajectories into more blocks to give every thread one would
    cost CPU and gain no wall time. A multiple of the 4 doubles of an AVX2 register.
    """
    n_blocks = -(-B // LANE_WIDTH)
    per_block = -(-B // n_blocks)
    return min(LANE_WIDTH, 4 * -(-per_block // 4))


#: One parallel kernel launch at a time: the fork-safe "workqueue" threading layer is not
#: safe for concurrent launches from several Python threads.
_PARALLEL_LOCK = threading.Lock()
#: Layers safe to fork from (an "omp" layer may be GNU OpenMP, which is not).
_FORK_SAFE_LAYERS = frozenset({"tbb", "workqueue"})
_layer_checked = False


def _renew_lock_in_child() -> None:
    """A forked child gets a fresh lock: the parent's may have been held by another thread.

    And its new workers are checked (and pinned, unless turned off) after its first launch.
    """
    global _PARALLEL_LOCK, _layer_checked
    _PARALLEL_LOCK = threading.Lock()
    _layer_checked = False


if hasattr(os, "register_at_fork"):  # POSIX
    os.register_at_fork(after_in_child=_renew_lock_in_child)


def _check_threading_layer() -> None:
    """After a parallel launch: pin numba's workers one to a CPU once per process (and again
    in a forked child; :func:`plants._thread_pinning.pin_by_default`, off with
    ``FRICTIONLAB_PIN_THREADS=0``; from the next launch on); the first time, warn if numba's
    layer is not fork-safe.

    Someone may have started another layer before :func:`kernels` asked for "forksafe".
    """
    global _layer_checked
    _thread_pinning.pin_by_default()
    if _layer_checked:
        return
    _layer_checked = True
    import numba

    layer = numba.threading_layer()
    if layer not in _FORK_SAFE_LAYERS:
        _log.warning(
            "numba threading layer is %r, not a fork-safe one (%s): forking worker processes "
            "after a parallel batch may fail; set NUMBA_THREADING_LAYER=forksafe before the "
            "first parallel numba call",
            layer,
            ", ".join(sorted(_FORK_SAFE_LAYERS)),
        )


def kernels() -> ModuleType | None:
    """The closed-loop kernel module, or None without numba.

    Unless the user chose a threading layer (``NUMBA_THREADING_LAYER``), the parallel batch
    asks numba for a fork-safe one (``"forksafe"``: TBB, a non-GNU OpenMP, or numba's own
    workqueue): a process that ran a parallel batch may then fork workers (the study's process
    pool), which GNU OpenMP forbids ("fork() called from a process already using GNU OpenMP").
    """
    global _kernels
    if _kernels is _UNLOADED:
        if _compiled_pendulum.kernels() is None:
            _kernels = None
        else:
            import numba

            config: Any = numba.config  # numba ships no type stubs for its config
            if config.THREADING_LAYER == "default":
                config.THREADING_LAYER = "forksafe"
            from plants import _closed_loop_kernels

            _kernels = _closed_loop_kernels
    return _kernels


def linear_law_of(
    controller: Any,
    plant: Rig,
    compiled: bool | None,
    disturbance: object,
    sensors: SensorSuite,
    *,
    batch_size: int | None = None,
) -> LinearLaw | None:
    """The controller's :class:`LinearLaw` if the compiled closed loop can run it, else None."""
    if compiled is False or callable(disturbance) or sensors.has_lag:
        return None
    getter = getattr(controller, "linear_law", None)
    if not callable(getter):
        return None
    if _compiled_pendulum.resolve(compiled, plant) is None or kernels() is None:
        return None
    law = getter()
    if law is None:
        return None
    if not isinstance(law, LinearLaw):
        raise TypeError(
            f"{type(controller).__name__}.linear_law() must return a plants.LinearLaw or None; "
            f"got {type(law).__name__}"
        )
    if law.batch_size is not None and law.batch_size != batch_size:
        if batch_size is None:
            return None  # a batch of laws cannot run one trajectory: the Python path says why
        raise InvalidSignal("controller", f"a batch of {batch_size} laws", f"{law.batch_size}")
    if (law.n_inputs, law.n_outputs) != (plant.n_inputs, plant.n_outputs):
        raise InvalidSignal(
            f"{type(controller).__name__}.linear_law()",
            f"{plant.n_inputs} command(s) from {plant.n_outputs} measurement(s)",
            f"{law.n_inputs} from {law.n_outputs}",
        )
    return law


def _channels(suite: SensorSuite) -> tuple[FloatArray, ...]:
    ch = suite.channels
    return (
        np.array([c.gain for c in ch]),
        np.array([c.offset for c in ch]),
        np.array([c.noise_std for c in ch]),
        np.array([c.quantum for c in ch]),
    )


#: The noise argument of a run without noisy channels: the kernels read ``Z`` only for a
#: channel with ``noise_std > 0``, so one shared (1, 1, 1) array of zeros stands in for the
#: (B, rows, p) one (at B = 1000 x 1 s ~2.4 MB zero-filled a call). Never written; left
#: writeable because numba compiles a read-only array as another type.
_NO_NOISE = np.zeros((1, 1, 1))


def _noise(suite: SensorSuite, rng: np.random.Generator, B: int, rows: int) -> FloatArray:
    """Standard normals (B, rows, p) in the Python path's draw order (zero where no noise),
    or :data:`_NO_NOISE` when no channel is noisy (nothing is drawn, as on the Python path).
    """
    noisy = [i for i, c in enumerate(suite.channels) if c.noise_std > 0]
    if not noisy:
        return _NO_NOISE
    Z = np.zeros((B, rows, len(suite.channels)))
    # Python draws per sample, per noisy channel, a vector over the batch.
    draws = rng.standard_normal((rows, len(noisy), B))
    Z[:, :, noisy] = draws.transpose(2, 0, 1)
    return Z


#: Bytes of a cache line (x86-64, most AArch64).
CACHE_LINE = 64


def _empty_aligned(n: int) -> FloatArray:
    """``np.empty(n)`` starting on a cache-line boundary.

    Why: the lane kernel's blocks write neighbouring runs of the time-major outputs and event
    slices (a block's 64 lanes are 512 bytes of a row), and any thread may run any block;
    numpy's large buffers start 16 bytes past a page boundary, so every boundary between two
    blocks' runs shared a cache line that two cores wrote at every sample (false sharing:
    B = 1000 x 1 s on 2 threads ~1.2 ms slower with blocks handed out one by one). Aligned,
    a block's runs are whole lines wherever a row of ``B`` doubles is (B a multiple of 8).
    """
    raw = np.empty(n + CACHE_LINE // 8)
    skip = (-raw.ctypes.data % CACHE_LINE) // 8
    return raw[skip : skip + n]


def _outputs(
    B: int, rows: int, p: int, m: int, *, time_major: bool = False
) -> tuple[FloatArray, ...]:
    """Fresh ``x`` (B, rows, 4), ``y`` (B, rows, p), ``u``, ``u_requested`` (B, rows, m).

    Contiguous views of one buffer: at B = 1000 the arrays are ~7 MB that the kernel
    touches for the first time, and separately each was below the 4 MiB from which numpy
    asks the kernel for transparent huge pages, so ~1,800 page faults (4 KiB each) landed
    in the timed kernel; one buffer gets huge pages where the OS allows them.

    ``time_major``: the arrays laid out (rows, w, B) in memory and returned as (B, rows, w)
    views of it (not C-contiguous), as the lane kernel writes them
    (:func:`plants._closed_loop_kernels.closed_loop_lanes`). The buffer starts on a cache
    line (:func:`_empty_aligned`).
    """
    widths = (4, p, m, m)
    buf = _empty_aligned(B * rows * sum(widths))
    out = []
    at = 0
    for w in widths:
        part = buf[at : at + B * rows * w]
        if time_major:
            out.append(part.reshape(rows, w, B).transpose(2, 0, 1))
        else:
            out.append(part.reshape(B, rows, w))
        at += B * rows * w
    return tuple(out)


def _held_disturbance(disturbance: FloatArray, rows: int) -> FloatArray:
    """The constant disturbance (B, q) at every sample: a read-only (B, rows, q) view of a
    copy (no kernel reads it; filled, it was a 0.8 MB write a call at B = 1000 x 1 s)."""
    d = np.array(disturbance, dtype=float)
    return np.broadcast_to(d[:, None, :], (d.shape[0], rows, d.shape[1]))


class BatchEvents(Sequence[tuple[StickSlipEvent, ...]]):
    """The stick–slip events of ``B`` trajectories, kept as rows until they are read.

    ``events[i]`` is trajectory ``i``'s tuple of :class:`~plants.events.StickSlipEvent`
    (built on first access, then kept); ``len(events)`` is ``B``; iteration, slicing and
    ``==`` (with any sequence of sequences) behave as for a tuple of tuples. Building the
    event objects costs ~1 µs each, more than the compiled batch's physics of a typical
    trajectory-second, and many studies read only statistics: :attr:`counts` and
    :attr:`rows` give those without building objects.

    Parameters
    ----------
    rows : ndarray, shape (N, 5)
        Event rows ``(trajectory, t [s], kind, position [m], holding force [N] or impact
        velocity [m/s])`` grouped by trajectory, in time order within each.
    counts : ndarray of int, shape (B,)
        Rows per trajectory.
    joint : str
        The friction joint's name.
    """

    def __init__(self, rows: FloatArray, counts: NDArray[np.int64], joint: str) -> None:
        self._rows: FloatArray | None = rows
        self._gather: Callable[[], FloatArray] | None = None
        self.counts = counts
        self._offset_list: list[int] | None = None
        self._joint = joint
        self._built: list[tuple[StickSlipEvent, ...] | None] = [None] * len(counts)

    @classmethod
    def lazy(
        cls, gather: Callable[[], FloatArray], counts: NDArray[np.int64], joint: str
    ) -> BatchEvents:
        """Events whose rows ``gather()`` returns when first needed (grouped by trajectory,
        ``counts[i]`` rows for trajectory ``i``).

        Why: gathering the rows out of the kernel's per-trajectory slices was ~0.1-0.25 ms
        of a B = 1000 x 1 s batch whose events a study may never read. Until then ``gather``
        (and what it holds: the used rows of the slices) is kept.
        """
        events = cls(np.empty((0, 5)), counts, joint)
        events._rows, events._gather = None, gather
        return events

    @classmethod
    def from_rows(cls, pieces: Sequence[FloatArray], B: int, joint: str) -> BatchEvents:
        """From blocks of event rows, each grouped by trajectory (column 0, float)."""
        rows = _merged(pieces)
        if rows is None:
            return cls(np.empty((0, 5)), np.zeros(B, dtype=np.int64), joint)
        return cls(rows, np.bincount(rows[:, 0].astype(np.int64), minlength=B), joint)

    @property
    def rows(self) -> FloatArray:
        """Event rows, shape (N, 5), grouped by trajectory (see the class docstring)."""
        if self._rows is None:
            assert self._gather is not None
            self._rows, self._gather = self._gather(), None
        return self._rows

    @property
    def _offsets(self) -> list[int]:
        if self._offset_list is None:
            self._offset_list = np.concatenate(([0], np.cumsum(self.counts))).tolist()
        return self._offset_list

    def __reduce__(self) -> tuple[Any, ...]:
        # By value: the gathering closure (and its kernel slices) is not kept.
        return (type(self), (self.rows, self.counts, self._joint))

    def __len__(self) -> int:
        return len(self._built)

    @overload
    def __getitem__(self, index: int) -> tuple[StickSlipEvent, ...]: ...

    @overload
    def __getitem__(self, index: slice) -> tuple[tuple[StickSlipEvent, ...], ...]: ...

    def __getitem__(self, index: int | slice) -> Any:
        if isinstance(index, slice):
            return tuple(self[i] for i in range(*index.indices(len(self))))
        i = operator.index(index)
        if i < 0:
            i += len(self)
        if not 0 <= i < len(self):
            raise IndexError(f"trajectory index {index} out of range for {len(self)}")
        built = self._built[i]
        if built is None:
            a, b = self._offsets[i], self._offsets[i + 1]
            built = self._built[i] = tuple(_compiled_pendulum._events(self.rows[a:b], self._joint))
        return built

    def __iter__(self) -> Iterator[tuple[StickSlipEvent, ...]]:
        if any(built is None for built in self._built):
            # All at once: one conversion of every row instead of one per trajectory.
            every = _compiled_pendulum._events(self.rows, self._joint)
            offsets = self._offsets
            for i, built in enumerate(self._built):
                if built is None:
                    self._built[i] = tuple(every[offsets[i] : offsets[i + 1]])
        return iter(cast("list[tuple[StickSlipEvent, ...]]", self._built))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Sequence) or isinstance(other, str | bytes):
            return NotImplemented
        return len(self) == len(other) and all(
            mine == tuple(theirs) for mine, theirs in zip(self, other, strict=True)
        )

    __hash__ = None  # type: ignore[assignment]  # mutable cache, compared by value

    def __repr__(self) -> str:
        return f"BatchEvents({len(self)} trajectories, {int(self.counts.sum())} events)"


def _merged(pieces: Sequence[FloatArray]) -> FloatArray | None:
    """Blocks of event rows, each grouped by trajectory (column 0), as one block grouped by
    trajectory (stable: time order kept within each); None if there are no rows."""
    pieces = [piece for piece in pieces if piece.shape[0]]
    if not pieces:
        return None
    if len(pieces) == 1:
        return pieces[0]
    rows = np.concatenate(pieces)
    return rows[np.argsort(rows[:, 0].astype(np.int64), kind="stable")]


def run(
    models: Sequence[Rig],
    law: LinearLaw,
    X0: FloatArray,
    *,
    n_samples: int,
    per_sample: int,
    dt: float,
    sensors: SensorSuite,
    rng: np.random.Generator,
    disturbance: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    saturate: bool,
    source: str,
    parallel: bool,
    stop: FloatArray | None = None,
    constants: FloatArray | None = None,
) -> dict[str, Any]:
    """Run ``B`` closed-loop trajectories; arrays with a leading batch axis and the events.

    Parameters
    ----------
    models : sequence of CartPendulum, length B (or 1 with ``constants``)
        The physics of each trajectory (friction already removed if so requested); with
        ``constants`` only the first is read (output map, joint name).
    law : LinearLaw
        One law, or a batch of ``B``.
    X0 : ndarray, shape (B, 4)
        Initial states [rad, rad/s, m, m/s].
    n_samples, per_sample : int
        Samples after the first, physics steps per sample.
    dt : float
        Physics step [s].
    sensors : SensorSuite
        Without lags.
    rng : numpy.random.Generator
        Noise source (advanced as the Python path advances it).
    disturbance : ndarray, shape (B, q)
        Constant disturbance (column 0: the cart force [N]).
    lo, hi : ndarray, shape (B, m)
        Actuator limits.
    saturate : bool
        Clip commands to the limits.
    source : str
        Controller name for errors.
    parallel : bool
        Spread the trajectories over threads.
    stop : ndarray, shape (3,), optional
        The cart's end stops ``(lower [m], upper [m], restitution)``
        (:mod:`plants._end_stop_kernels`); None for none.
    constants : ndarray, shape (B, 10), optional
        The kernel constants of every trajectory
        (:func:`plants._pendulum_variants.pendulum_variants`) instead of one model per
        trajectory.

    Returns
    -------
    dict
        ``x`` (B, rows, 4), ``y`` (B, rows, p), ``u``, ``u_requested`` (B, rows, m)
        ``d`` (B, rows, q) the constant disturbance (views of one buffer, :func:`_outputs`;
        from the lane kernel ``x``, ``y``, ``u``, ``u_requested`` are time-major in memory),
        ``events`` (:class:`BatchEvents`).

    Raises
    ------
    controllers.NonFiniteCommand
        A trajectory's law produced a non-finite command (the earliest one is reported).
    StepperFailure
        The physics stopped being finite.
    """
    module = kernels()
    if module is None:
        raise ImportError("the compiled closed loop needs numba: pip install 'numba>=0.60'")
    if constants is None:
        P = _compiled_pendulum.pendulum_constants_batch(models)
    else:
        P = np.ascontiguousarray(constants, dtype=float)
    B = P.shape[0]
    rows = n_samples + 1
    p = len(sensors.channels)
    m = law.n_inputs
    mats = law.broadcast(B)
    gain, offset, std, quantum = _channels(sensors)
    Z = _noise(sensors, rng, B, rows)
    out_idx = np.asarray(models[0].output_state_index, dtype=np.int64)
    X0c = np.ascontiguousarray(X0, dtype=float)
    dist = np.ascontiguousarray(disturbance[:, 0], dtype=float)
    loc, hic = np.ascontiguousarray(lo, dtype=float), np.ascontiguousarray(hi, dtype=float)
    lanes = parallel and B > 1 and stop is None
    Xo, Yo, Uo, Uro = _outputs(B, rows, p, m, time_major=lanes)
    Do = _held_disturbance(disturbance, rows)
    status = np.zeros((B, module.STATUS_COLUMNS))
    bad = np.zeros((B, max(4, m)))
    args = (
        mats["A"], mats["B"], mats["C"], mats["D"], mats["u_offset"], mats["y_offset"],
        mats["x_init"], mats["E"], loc, hic, bool(saturate), out_idx, gain, offset, std,
        quantum,
    )  # fmt: skip
    joint = models[0].friction_joint_names[0]
    stop_arg = np.empty(0) if stop is None else np.ascontiguousarray(stop, dtype=float)
    # Event rows gathered only when first read (BatchEvents.lazy): blocks grouped by
    # trajectory, merged then.
    pieces: list[Callable[[], FloatArray]] = []
    if parallel and B > 1:
        room = EVENTS_PER_TRAJECTORY + (0 if stop is None else module.EVENTS_PER_STOP_STEP_BOUND)
        with _PARALLEL_LOCK:
            if stop is None:
                # Row r of every trajectory side by side, on cache lines as the outputs.
                EV = _empty_aligned(room * B * 5).reshape(room, B, 5)
                module.closed_loop_lanes(
                    P, X0c, n_samples, per_sample, dt, *args, Z, dist, _lane_width(B),
                    *(a.transpose(1, 2, 0) for a in (Xo, Yo, Uo, Uro)), EV, status, bad,
                )  # fmt: skip
                by_trajectory = EV.transpose(1, 0, 2)
            else:
                by_trajectory = np.empty((B, room, 5))
                module.closed_loop_parallel(
                    P, X0c, n_samples, per_sample, dt, *args, Z, dist, stop_arg,
                    Xo, Yo, Uo, Uro, by_trajectory, status, bad,
                )  # fmt: skip
            _check_threading_layer()  # may launch the pin kernel: inside the lock
        codes = status[:, 0]
        redo = np.flatnonzero(codes == module.RUN_OVERFLOW) if codes.any() else _NONE
        counts = status[:, 4].astype(np.int64)
        counts[redo] = 0  # re-run below
        used = int(counts.max())  # gather from the first rows only, not all `room`
        if used:
            # Only the first `used` rows of the slices are kept for the gathering (copied in
            # their memory order: for the lanes a few contiguous rows), not the whole
            # (room x B x 5) buffer: a result held unread keeps ~40 kB a row, not ~5 MB.
            head = by_trajectory[:, :used].copy(order="K")
            pieces.append(functools.partial(_slice_rows, head, used, counts.copy()))
    else:
        redo = np.arange(B)
        counts = np.zeros(B, dtype=np.int64)
    if redo.size:
        sub = (
            [np.ascontiguousarray(a[redo]) for a in args[:8]]
            + [loc[redo], hic[redo]]
            + list(args[10:])
        )
        Xs, Ys = np.empty((redo.size, rows, 4)), np.empty((redo.size, rows, p))
        Us, Urs = np.empty((redo.size, rows, m)), np.empty((redo.size, rows, m))
        st, bd = np.zeros((redo.size, module.STATUS_COLUMNS)), np.zeros((redo.size, max(4, m)))
        Zs = Z if Z is _NO_NOISE else Z[redo]
        ev = module.closed_loop_serial(
            P[redo], X0c[redo], n_samples, per_sample, dt, *sub, Zs, dist[redo], stop_arg,
            Xs, Ys, Us, Urs, st, bd,
        )  # fmt: skip
        Xo[redo], Yo[redo], Uo[redo], Uro[redo] = Xs, Ys, Us, Urs
        status[redo], bad[redo] = st, bd
        if ev.shape[0]:
            owner = ev[:, 0].astype(np.int64)
            counts[redo] = np.bincount(owner, minlength=redo.size)
            ev[:, 0] = redo[owner]  # sub-batch index -> batch index
            pieces.append(functools.partial(np.asarray, ev))
    _check(module, status, bad, m, source)
    events = BatchEvents.lazy(functools.partial(_gather, pieces), counts, joint)
    return {"x": Xo, "y": Yo, "u": Uo, "u_requested": Uro, "d": Do, "events": events}


#: No trajectories (an empty index array).
_NONE = np.empty(0, dtype=np.int64)


def _slice_rows(slices: FloatArray, used: int, counts: NDArray[np.int64]) -> FloatArray:
    """The first ``counts[i]`` rows of every trajectory's event slice ``slices[i]`` (shape
    (B, room, 5), ``used`` = ``counts.max()``), grouped by trajectory."""
    return slices[:, :used][np.arange(used) < counts[:, None]]


def _gather(pieces: Sequence[Callable[[], FloatArray]]) -> FloatArray:
    """The event rows of the pieces (each grouped by trajectory), grouped by trajectory."""
    rows = _merged([piece() for piece in pieces])
    return np.empty((0, 5)) if rows is None else rows


def _check(module: ModuleType, status: FloatArray, bad: FloatArray, m: int, source: str) -> None:
    """Warn about crowded steps; raise for the earliest failed trajectory."""
    from controllers.errors import NonFiniteCommand  # runtime import: controllers use plants

    for i in np.flatnonzero(status[:, 3] > 0).tolist():
        _log.warning(
            "more than %d stick-slip events in one step at t=%.6f s (%d such steps)",
            _compiled_pendulum._MAX_EVENTS_PER_STEP,
            status[i, 2],
            int(status[i, 3]),
        )
    failed = np.flatnonzero(status[:, 0] != module.RUN_OK)
    if not failed.size:
        return
    i = int(failed[np.argmin(status[failed, 2])])
    if status[i, 0] == module.RUN_NONFINITE_COMMAND:
        _log.error("%s: non-finite command at t=%.6f s; run stopped", source, status[i, 2])
        raise NonFiniteCommand(source, bad[i, :m])
    raise StepperFailure(float(status[i, 2]), bad[i, :4].tolist())
