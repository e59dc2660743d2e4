"""BatchEvents: the compiled batch's events kept as rows, built into StickSlipEvents on access.

Checked against events constructed by hand from the same rows (the row layout is
:func:`plants._pendulum_kernels._record`'s: trajectory, t, kind, position, holding force or
impact velocity), and against the tuples a batch used to return.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from plants._compiled_closed_loop import BatchEvents
from plants.events import EventKind, StickSlipEvent


def _pieces():
    # Trajectory 0 from the parallel slices, 2 from the serial re-run (given after 3's rows),
    # 1 and 4 without events.
    parallel = np.array([[0, 0.25, 1, 0.01, 2.5], [0, 0.5, 0, 0.02, -1.0], [3, 0.1, 2, 0.3, 0.7]])
    serial = np.array([[2, 0.75, 3, 0.5, -0.3], [2, 0.8, 1, 0.5, 4.0]])
    return [parallel, serial]


def _want():
    return (
        (
            StickSlipEvent(0.25, "cart", EventKind.SLIP, 0.01, 2.5),
            StickSlipEvent(0.5, "cart", EventKind.STICK, 0.02, -1.0),
        ),
        (),
        (
            StickSlipEvent(0.75, "x", EventKind.IMPACT, 0.5, 0.0, -0.3),
            StickSlipEvent(0.8, "cart", EventKind.SLIP, 0.5, 4.0),
        ),
        (StickSlipEvent(0.1, "cart", EventKind.REVERSAL, 0.3, 0.7),),
        (),
    )


def test_rows_from_pieces_are_grouped_by_trajectory_in_time_order():
    ev = BatchEvents.from_rows(_pieces(), 5, "cart")
    assert ev.counts.tolist() == [2, 0, 2, 1, 0]
    assert ev.rows[:, 0].tolist() == [0, 0, 2, 2, 3]
    assert ev.rows[:, 1].tolist() == [0.25, 0.5, 0.75, 0.8, 0.1]


def test_indexing_iteration_and_equality_match_the_tuple_of_tuples():
    want = _want()
    ev = BatchEvents.from_rows(_pieces(), 5, "cart")
    assert len(ev) == 5
    assert ev[2] == want[2] and ev[-1] == () and ev[-5] == want[0]
    first = ev[0]
    assert tuple(ev) == want and ev == want and ev == [list(w) for w in want]
    assert ev[0] is first  # built once, then kept
    assert ev[1:4] == want[1:4] and ev[::-2] == want[::-2]
    assert ev != want[:4] and ev != "cart"
    with pytest.raises(IndexError, match="trajectory index 5 out of range for 5"):
        ev[5]
    with pytest.raises(IndexError):
        ev[-6]
    assert [hash(e) for row in ev for e in row] == [hash(e) for row in want for e in row]


def test_no_events_and_pickle_round_trip():
    empty = BatchEvents.from_rows([np.empty((0, 5))], 3, "cart")
    assert tuple(empty) == ((), (), ()) and empty.counts.tolist() == [0, 0, 0]
    ev = BatchEvents.from_rows(_pieces(), 5, "cart")
    ev[3]
    assert pickle.loads(pickle.dumps(ev)) == _want()
