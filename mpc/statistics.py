"""Per-step solve statistics of an MPC controller: preallocated recorder, frozen summary.

The recorder writes into preallocated arrays, so recording costs a few array stores per step
and no allocation in the loop. Past its capacity it adds a block of :data:`GROWTH_RECORDS`
records; nothing already recorded is copied, so a long run pays a few fresh pages at every
block boundary instead of a copy (and the page faults of a doubled buffer) at 2ᵏ records. A
caller that knows the run's length (``duration × rate``) sets the capacity and never grows.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mpc.status import CommandSource, SolveStatus

_STATUSES = tuple(SolveStatus)
_SOURCES = tuple(CommandSource)
_STATUS_CODE = {s: i for i, s in enumerate(_STATUSES)}
_SOURCE_CODE = {s: i for i, s in enumerate(_SOURCES)}

#: Records added per block once the initial capacity is full (26 KiB: seven 4 KiB pages).
GROWTH_RECORDS = 1024

_FIELDS = (
    ("step_s", np.float64),
    ("solver_s", np.float64),
    ("iters", np.float64),
    ("status", np.int8),
    ("source", np.int8),
)


@dataclass(frozen=True)
class FallbackEvent:
    """One step on which the solve was not used.

    Attributes
    ----------
    step_index : int
        Index of the step (0 = first call of ``step`` after construction or reset).
    status : SolveStatus
        The solve's status.
    source : CommandSource
        What was applied instead.
    """

    step_index: int
    status: SolveStatus
    source: CommandSource


@dataclass(frozen=True)
class SolveStatistics:
    """Summary of the steps recorded so far.

    Times are wall-clock seconds of the whole ``step`` call (``step_*``) and the solver's own
    reported time (``solver_*``). Percentiles use linear interpolation.

    Attributes
    ----------
    n_steps : int
    step_median_s, step_p99_s, step_max_s : float
    solver_median_s, solver_p99_s, solver_max_s : float
    iterations_median, iterations_max : float
    iterations_p99 : float
        99th percentile of the iterations (NaN before any step).
    status_counts : dict[str, int]
        Number of steps per :class:`SolveStatus` value (zero counts omitted).
    source_counts : dict[str, int]
        Number of steps per :class:`CommandSource` value.
    n_inaccurate : int
        Steps that used an ``OPTIMAL_INACCURATE`` solution.
    events : tuple of FallbackEvent
        Every step that fell back.
    """

    n_steps: int
    step_median_s: float
    step_p99_s: float
    step_max_s: float
    solver_median_s: float
    solver_p99_s: float
    solver_max_s: float
    iterations_median: float
    iterations_max: float
    status_counts: dict[str, int] = field(default_factory=dict)
    source_counts: dict[str, int] = field(default_factory=dict)
    n_inaccurate: int = 0
    events: tuple[FallbackEvent, ...] = ()
    iterations_p99: float = float("nan")

    @property
    def n_fallbacks(self) -> int:
        """Number of steps whose command did not come from the current solve."""
        return len(self.events)


class StatisticsRecorder:
    """Collect step records; :meth:`summary` gives a :class:`SolveStatistics`.

    Parameters
    ----------
    capacity : int
        Records preallocated (at least 16); beyond them, blocks of :data:`GROWTH_RECORDS` are
        added without copying. Set it to the run's number of steps to never grow.

    Examples
    --------
    >>> from mpc.status import CommandSource, SolveStatus
    >>> rec = StatisticsRecorder(capacity=5000)  # 10 s at 500 Hz
    >>> for k in range(3):
    ...     rec.record((k + 1) * 1e-5, 5e-6, 4, SolveStatus.OPTIMAL, CommandSource.QP)
    >>> round(rec.summary().step_max_s * 1e6, 6), len(rec), rec.capacity
    (30.0, 3, 5000)
    """

    def __init__(self, capacity: int = 4096) -> None:
        if isinstance(capacity, bool) or not isinstance(capacity, (int, np.integer)):
            raise TypeError(f"capacity must be an int (records); got {capacity!r}")
        self._capacity = max(16, int(capacity))
        self.reset()

    @property
    def capacity(self) -> int:
        """Records that fit before the next block is added."""
        return self._limit

    def reset(self) -> None:
        """Forget every record (and the blocks added past the initial capacity)."""
        self._blocks: list[tuple[np.ndarray, ...]] = []
        self._limit = 0  # records that fit in the blocks so far
        self._add_block(self._capacity)
        self._events: list[FallbackEvent] = []
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def _add_block(self, n: int) -> None:
        block = tuple(np.empty(n, dtype=dtype) for _, dtype in _FIELDS)
        self._blocks.append(block)
        self._step_s, self._solver_s, self._iters, self._status, self._source = block
        self._base = self._limit  # index of the block's first record
        self._limit += n

    def record(
        self,
        step_s: float,
        solver_s: float,
        iterations: int,
        status: SolveStatus,
        source: CommandSource,
    ) -> None:
        """Store one step."""
        i = self._n
        if i == self._limit:
            self._add_block(GROWTH_RECORDS)
        j = i - self._base
        self._step_s[j] = step_s
        self._solver_s[j] = solver_s
        self._iters[j] = iterations
        self._status[j] = _STATUS_CODE[status]
        self._source[j] = _SOURCE_CODE[source]
        if source is not CommandSource.QP:
            self._events.append(FallbackEvent(i, status, source))
        self._n = i + 1

    def _column(self, k: int) -> np.ndarray:
        """Field ``k`` of :data:`_FIELDS` over the records so far (a new array)."""
        used = self._n - self._base  # records in the last block
        parts = [b[k] for b in self._blocks[:-1]] + [self._blocks[-1][k][:used]]
        return parts[0].copy() if len(parts) == 1 else np.concatenate(parts)

    def step_times_s(self) -> np.ndarray:
        """Copy of the recorded wall-clock step times [s]."""
        return self._column(0)

    def iterations(self) -> np.ndarray:
        """Copy of the recorded iteration counts."""
        return self._column(2)

    def summary(self) -> SolveStatistics:
        """The frozen summary of everything recorded."""
        n = self._n
        if n == 0:
            nan = float("nan")
            return SolveStatistics(0, nan, nan, nan, nan, nan, nan, nan, nan)
        st, sv, it, status, source = (self._column(k) for k in range(len(_FIELDS)))
        status_hist = np.bincount(status, minlength=len(_STATUSES))
        source_hist = np.bincount(source, minlength=len(_SOURCES))
        status_counts = {s.value: int(c) for s, c in zip(_STATUSES, status_hist, strict=True) if c}
        source_counts = {s.value: int(c) for s, c in zip(_SOURCES, source_hist, strict=True) if c}
        inaccurate = int(
            np.sum(
                (status == _STATUS_CODE[SolveStatus.OPTIMAL_INACCURATE])
                & (source == _SOURCE_CODE[CommandSource.QP])
            )
        )
        return SolveStatistics(
            n_steps=n,
            step_median_s=float(np.median(st)),
            step_p99_s=float(np.percentile(st, 99)),
            step_max_s=float(st.max()),
            solver_median_s=float(np.median(sv)),
            solver_p99_s=float(np.percentile(sv, 99)),
            solver_max_s=float(sv.max()),
            iterations_median=float(np.median(it)),
            iterations_max=float(it.max()),
            iterations_p99=float(np.percentile(it, 99)),
            status_counts=status_counts,
            source_counts=source_counts,
            n_inaccurate=inaccurate,
            events=tuple(self._events),
        )
