"""The sparse peer of a condensed soft MPC: the same problem in the state-and-input form.

``OnlineMPC(formulation="auto")`` with soft state bounds solves the condensed QP
(:mod:`mpc.condensed_qp`, :mod:`mpc.exact_penalty`, :mod:`mpc.dense_finish`); a step none of
those can use goes to this peer (the sparse QP of :mod:`mpc.qp_builder`) before any fallback
plan. The peer is rarely used, and its OSQP setup costs ~0.15 s, so it is built on first need
(:meth:`SparsePeer.get`, thread-safe) or ahead of a real-time loop (:meth:`SparsePeer.warm_up`,
which :meth:`mpc.OnlineMPC.warm_up` and :meth:`mpc.MPCController.reset` call). Weight, bound
and settings changes made before the build are replayed on it, in order.

The peer's plan is labelled OPTIMAL only if it passes the same exact-penalty KKT check
(:mod:`mpc.penalty_kkt`) as a condensed plan. The sparse QP with slacks is an exact
reformulation of the condensed ℓ1 problem; eliminating the states (equality rows) leaves the
multipliers of the inequality rows unchanged, so the sparse solve's multipliers of its input,
rate and soft state rows are the condensed rows' multipliers, row for row
(:func:`condensed_row_index`). A polish that succeeds on a wrong active set, or an ADMM
iterate within OSQP's eps but not at the optimum, fails that check and is
OPTIMAL_INACCURATE (still applied, as any inaccurate plan).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from mpc.indexing import QPLayout
from mpc.osqp_ import OSQPSettings
from mpc.spec import MPCSpec
from mpc.validation import FloatArray

if TYPE_CHECKING:  # the peer is an OnlineMPC; mpc.online imports this module
    from mpc.online import OnlineMPC

_log = logging.getLogger(__name__)


def condensed_row_index(spec: MPCSpec, layout: QPLayout) -> np.ndarray:
    """Rows of the sparse QP in the order of the condensed soft QP's rows.

    The condensed rows (:func:`mpc.condensed_qp.condensed_maps`) are: input rows and rate
    rows where a bound is finite, the soft rows ``x − s ≤ x_max`` where ``x_max`` is finite,
    ``x + s ≥ x_min`` where ``x_min`` is finite, then ``s ≥ 0``; all step-major.

    Parameters
    ----------
    spec : MPCSpec
        The soft problem (``spec.uses_slacks``).
    layout : QPLayout
        The sparse QP's layout.

    Returns
    -------
    ndarray of int, shape (m_condensed,)
        ``y_condensed = y_sparse[index]``.
    """
    N = spec.horizon
    J = spec.bounded_states

    def rows(block: slice, keep: np.ndarray) -> np.ndarray:
        return np.arange(block.start, block.stop)[keep]

    def finite(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        return np.isfinite(np.tile(lo, N)) | np.isfinite(np.tile(hi, N))

    parts = []
    if layout.has_input_rows:
        parts.append(rows(layout.rows_input, finite(spec.u_min, spec.u_max)))
    if layout.has_rate_rows:
        parts.append(rows(layout.rows_rate, finite(spec.du_min, spec.du_max)))
    parts.append(rows(layout.rows_state_upper, np.isfinite(np.tile(spec.x_max[J], N))))
    parts.append(rows(layout.rows_state_lower, np.isfinite(np.tile(spec.x_min[J], N))))
    slack = layout.rows_slack
    parts.append(np.arange(slack.start, slack.stop))
    return np.concatenate(parts).astype(np.intp)


class SparsePeer:
    """A sparse :class:`mpc.OnlineMPC` of the same problem, built when first needed.

    Parameters
    ----------
    build : callable
        ``build(settings) -> OnlineMPC``: the peer from the original problem arguments.
    settings : OSQPSettings
        The peer's settings at the time of the build (see :meth:`update_settings`).
    name : str
        For the log.
    """

    def __init__(
        self, build: Callable[[OSQPSettings], OnlineMPC], settings: OSQPSettings, name: str
    ) -> None:
        self._build = build
        self._settings = settings
        self._name = name
        self._lock = threading.Lock()
        self._mpc: OnlineMPC | None = None
        self._updates: list[dict[str, Any]] = []  # replayed on the peer when it is built
        self._rows: np.ndarray | None = None
        self.build_time_s: float | None = None  # None: not built

    @property
    def built(self) -> bool:
        """Whether the peer exists (built by :meth:`get` or :meth:`warm_up`)."""
        return self._mpc is not None

    def get(self) -> OnlineMPC:
        """The peer, built now if it is not yet (one build even across threads)."""
        mpc = self._mpc
        if mpc is not None:
            return mpc
        with self._lock:
            if self._mpc is None:
                self._build_locked(in_loop=True)
            assert self._mpc is not None
            return self._mpc

    def warm_up(self) -> float:
        """Build the peer now (off the clock) and return the seconds it took (0 if built)."""
        with self._lock:
            if self._mpc is not None:
                return 0.0
            return self._build_locked(in_loop=False)

    def _build_locked(self, *, in_loop: bool) -> float:
        t0 = time.perf_counter()
        mpc = self._build(self._settings)
        for changes in self._updates:
            mpc.update(**changes)
        self._updates.clear()
        assert isinstance(mpc.layout, QPLayout)
        self._rows = condensed_row_index(mpc.spec, mpc.layout)
        self._mpc = mpc
        elapsed = time.perf_counter() - t0
        self.build_time_s = elapsed
        if in_loop:
            _log.warning(
                "%s: sparse peer built inside a step (%.1f ms); call warm_up() before a "
                "real-time loop",
                self._name,
                1e3 * elapsed,
            )
        else:
            _log.info("%s: sparse peer built in %.1f ms", self._name, 1e3 * elapsed)
        return elapsed

    def reset(self, u_prev: object | None) -> None:
        """Reset the peer if it exists (a later build starts reset)."""
        with self._lock:
            if self._mpc is not None:
                self._mpc.reset(u_prev=u_prev)

    def update(self, changes: dict[str, Any]) -> None:
        """Apply (or, before the build, queue) an :meth:`mpc.OnlineMPC.update`."""
        with self._lock:
            if self._mpc is not None:
                self._mpc.update(**changes)
            else:
                self._updates.append(dict(changes))

    def update_settings(self, settings: OSQPSettings) -> None:
        """The peer's settings from now on (applied now or at the build)."""
        with self._lock:
            self._settings = settings
            if self._mpc is not None:
                self._mpc.update_settings(settings)

    def condensed_multipliers(self, y_sparse: FloatArray) -> FloatArray:
        """The peer's row multipliers (shape (m_sparse,)) as the condensed soft QP's
        (:func:`condensed_row_index`)."""
        assert self._rows is not None, "the peer is not built"
        return y_sparse[self._rows]
