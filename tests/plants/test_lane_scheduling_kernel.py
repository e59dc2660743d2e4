"""The lane batch's block hand-out: the atomic counter of plants._closed_loop_kernels gives
every ticket exactly once across threads, and the blocks' results do not depend on which
thread ran them (the lane = serial = alone tests in test_fast_kernels.py check the bits)."""

from __future__ import annotations

import numpy as np
import pytest

from plants import _compiled_closed_loop, _compiled_pendulum

pytestmark = pytest.mark.skipif(
    _compiled_pendulum.kernels() is None,
    reason="numba is not installed: the fast kernels are optional",
)


def test_fetch_add_hands_out_every_ticket_once():
    import numba

    fetch_add = _compiled_closed_loop.kernels()._fetch_add

    @numba.njit(parallel=True)
    def tickets(n, step, counter):
        got = np.full(n, -1, dtype=np.int64)
        for i in numba.prange(n):
            got[i] = fetch_add(counter, step)
        return got

    counter = np.array([5], dtype=np.int64)
    got = tickets(10_000, 3, counter)
    assert counter[0] == 5 + 30_000
    assert np.array_equal(np.sort(got), 5 + 3 * np.arange(10_000))


def test_lane_outputs_start_on_cache_lines():
    # Blocks of 64 lanes write 512-byte runs of every row: on whole cache lines only if the
    # buffer does (no line shared by two threads' blocks).
    for n in (1, 7, 1000, 123_457):
        buf = _compiled_closed_loop._empty_aligned(n)
        assert buf.shape == (n,) and buf.ctypes.data % _compiled_closed_loop.CACHE_LINE == 0
    x, y, u, ur = _compiled_closed_loop._outputs(1000, 101, 3, 1, time_major=True)
    for a in (x, y, u, ur):
        rows_first = a.transpose(1, 2, 0)  # (rows, channels, B) as the kernel writes it
        assert rows_first.flags.c_contiguous
        assert rows_first.ctypes.data % 64 == 0 and rows_first.strides[1] % 64 == 0
