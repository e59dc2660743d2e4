"""Per-step solve statistics of an MPC controller: preallocated recorder, frozen summary.

The recorder writes into preallocated arrays (doubling when full), so recording costs a few
array stores per step and no allocation in the loop.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mpc.status import CommandSource, SolveStatus

_STATUSES = tuple(SolveStatus)
_SOURCES = tuple(CommandSource)
_STATUS_CODE = {s: i for i, s in enumerate(_STATUSES)}
_SOURCE_CODE = {s: i for i, s in enumerate(_SOURCES)}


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

    @property
    def n_fallbacks(self) -> int:
        """Number of steps whose command did not come from the current solve."""
        return len(self.events)


class StatisticsRecorder:
    """Collect step records; :meth:`summary` gives a :class:`SolveStatistics`.

    Parameters
    ----------
    capacity : int
        Initial number of preallocated records (grows by doubling).
    """

    def __init__(self, capacity: int = 4096) -> None:
        self._capacity = max(16, int(capacity))
        self.reset()

    def reset(self) -> None:
        """Forget every record."""
        n = self._capacity
        self._step_s = np.empty(n)
        self._solver_s = np.empty(n)
        self._iters = np.empty(n)
        self._status = np.empty(n, dtype=np.int8)
        self._source = np.empty(n, dtype=np.int8)
        self._events: list[FallbackEvent] = []
        self._n = 0

    def __len__(self) -> int:
        return self._n

    def _grow(self) -> None:
        for name in ("_step_s", "_solver_s", "_iters", "_status", "_source"):
            old = getattr(self, name)
            new = np.empty(2 * old.size, dtype=old.dtype)
            new[: old.size] = old
            setattr(self, name, new)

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
        if i == self._step_s.size:
            self._grow()
        self._step_s[i] = step_s
        self._solver_s[i] = solver_s
        self._iters[i] = iterations
        self._status[i] = _STATUS_CODE[status]
        self._source[i] = _SOURCE_CODE[source]
        if source is not CommandSource.QP:
            self._events.append(FallbackEvent(i, status, source))
        self._n = i + 1

    def step_times_s(self) -> np.ndarray:
        """Copy of the recorded wall-clock step times [s]."""
        return self._step_s[: self._n].copy()

    def iterations(self) -> np.ndarray:
        """Copy of the recorded iteration counts."""
        return self._iters[: self._n].copy()

    def summary(self) -> SolveStatistics:
        """The frozen summary of everything recorded."""
        n = self._n
        if n == 0:
            nan = float("nan")
            return SolveStatistics(0, nan, nan, nan, nan, nan, nan, nan, nan)
        st, sv, it = self._step_s[:n], self._solver_s[:n], self._iters[:n]
        status_hist = np.bincount(self._status[:n], minlength=len(_STATUSES))
        source_hist = np.bincount(self._source[:n], minlength=len(_SOURCES))
        status_counts = {s.value: int(c) for s, c in zip(_STATUSES, status_hist, strict=True) if c}
        source_counts = {s.value: int(c) for s, c in zip(_SOURCES, source_hist, strict=True) if c}
        inaccurate = int(
            np.sum(
                (self._status[:n] == _STATUS_CODE[SolveStatus.OPTIMAL_INACCURATE])
                & (self._source[:n] == _SOURCE_CODE[CommandSource.QP])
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
            status_counts=status_counts,
            source_counts=source_counts,
            n_inaccurate=inaccurate,
            events=tuple(self._events),
        )
