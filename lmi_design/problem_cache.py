"""A small, bounded, thread-safe LRU cache of compiled (DPP) cvxpy problems, keyed by shape.

Compiling an LMI problem with cvxpy costs far more than solving a small one (100–135 ms per
H∞ synthesis before this cache, against 15–50 ms of solver time up to order 8).  The level and
rebuild problems of :mod:`lmi_design.hinf_level` and :mod:`lmi_design.reconstruct` take the
plant data as ``cp.Parameter`` values (DPP), so one compiled problem serves every plant of the
same *shape*; a repeated synthesis then costs a parameter update and a solve.

Concurrency: a cached problem is mutable (parameter and variable values), so it is never
shared.  :meth:`ProblemCache.checkout` takes an idle instance out of the cache for the duration
of a ``with`` block (building a new one when none is idle, e.g. when two threads design plants
of one shape at once) and puts it back afterwards.  The lock only guards the bookkeeping; builds
and solves run outside it.  At most ``maxsize`` idle problems are kept; the least recently
returned ones are dropped first.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import threading
from collections.abc import Callable, Hashable, Iterator
from dataclasses import dataclass
from typing import Any, TypeVar

_log = logging.getLogger(__name__)

T = TypeVar("T")


@dataclass(frozen=True)
class CacheStats:
    """Counters of a :class:`ProblemCache`.

    Attributes
    ----------
    hits, misses : int
        Check-outs served from the cache / that had to build a problem.
    size : int
        Idle problems held now.
    maxsize : int
        Bound on ``size`` (0 disables caching).
    """

    hits: int
    misses: int
    size: int
    maxsize: int


class ProblemCache:
    """Bounded LRU cache of built problems; see the module doc for the concurrency rules.

    Parameters
    ----------
    maxsize : int
        Largest number of idle problems kept (≥ 0; 0 disables caching).

    Examples
    --------
    >>> cache = ProblemCache(maxsize=2)
    >>> with cache.checkout(("demo", 3), lambda: [0]) as (item, hit):
    ...     item[0] += 1
    >>> with cache.checkout(("demo", 3), lambda: [0]) as (item, hit):
    ...     (item, hit)
    ([1], True)
    """

    def __init__(self, maxsize: int = 16) -> None:
        self._lock = threading.Lock()
        self._idle: collections.OrderedDict[tuple[Hashable, int], Any] = collections.OrderedDict()
        self._serial = 0
        self._hits = 0
        self._misses = 0
        self._maxsize = 0
        self.maxsize = maxsize

    @property
    def maxsize(self) -> int:
        """Bound on the number of idle problems (setting it evicts the oldest beyond it)."""
        return self._maxsize

    @maxsize.setter
    def maxsize(self, value: int) -> None:
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ValueError(f"maxsize: expected an integer >= 0; got {value!r}")
        with self._lock:
            self._maxsize = value
            self._evict()

    def _evict(self) -> None:
        while len(self._idle) > self._maxsize:
            (key, _), _ = self._idle.popitem(last=False)
            _log.debug("problem cache: evicted %s", key)

    @contextlib.contextmanager
    def checkout(self, key: Hashable, build: Callable[[], T]) -> Iterator[tuple[T, bool]]:
        """Use a problem of ``key`` exclusively inside the ``with`` block.

        Parameters
        ----------
        key : hashable
            The problem's shape (sizes, continuous/discrete, structure flags, solver).
        build : callable
            Builds a new problem of that shape when none is idle.

        Yields
        ------
        (problem, hit)
            The problem and whether it came from the cache.
        """
        item: Any = None
        with self._lock:
            for slot in reversed(self._idle):
                if slot[0] == key:
                    item = self._idle.pop(slot)
                    break
            hit = item is not None
            if hit:
                self._hits += 1
            else:
                self._misses += 1
        if item is None:
            item = build()
        try:
            yield item, hit
        finally:
            with self._lock:
                if self._maxsize > 0:
                    self._serial += 1
                    self._idle[(key, self._serial)] = item
                    self._evict()

    def clear(self) -> None:
        """Drop every idle problem and reset the counters."""
        with self._lock:
            self._idle.clear()
            self._hits = self._misses = 0

    def stats(self) -> CacheStats:
        """Current counters."""
        with self._lock:
            return CacheStats(self._hits, self._misses, len(self._idle), self._maxsize)


PROBLEM_CACHE = ProblemCache(maxsize=16)
"""The process-wide cache used by :func:`lmi_design.lmi_synthesis.hinfsyn_lmi`."""
