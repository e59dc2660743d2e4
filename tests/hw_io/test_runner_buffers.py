"""The runner's preallocated lateness series: the percentiles of every value appended."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hw_io.runner import NsSeries


@pytest.mark.parametrize("capacity", [0, 100, 1000])
def test_percentiles_are_numpys_over_all_values_within_and_past_the_capacity(
    capacity: int,
) -> None:
    rng = np.random.default_rng(5)
    values = rng.integers(0, 2_000_000, 500)  # ns, 0 … 2 ms
    series = NsSeries(capacity)
    for v in values.tolist():
        series.append(v)
    assert len(series) == values.size
    for q in (50, 99, 100):
        assert series.percentile_us(q) == float(np.percentile(values, q) * 1e-3)


def test_empty_series_has_no_percentile() -> None:
    assert math.isnan(NsSeries(10).percentile_us(50))


def _filled(values: np.ndarray, **kw: int) -> NsSeries:
    series = NsSeries(0, **kw)
    for v in values.tolist():
        series.append(v)
    return series


def _on_bin_bounds(rng: np.random.Generator, n: int) -> np.ndarray:
    """Values that binning keeps exactly: any below 1024 ns, else m·2**s with m in [512, 1024)."""
    small = rng.integers(0, 1024, n // 2)
    m, shift = rng.integers(512, 1024, n - n // 2), rng.integers(1, 12, n - n // 2)
    return rng.permutation(np.concatenate([small, m << shift]))  # up to ~2 ms


def test_binned_percentiles_equal_numpys_on_values_at_bin_bounds() -> None:
    # Past the exact store every value is binned; values on bin bounds lose nothing, so
    # numpy's linear-interpolation percentiles come out exactly.
    values = _on_bin_bounds(np.random.default_rng(11), 20_000)
    series = _filled(values, min_exact=64, max_exact=64)
    assert not series.exact
    for q in (0, 1, 25, 50, 90, 99, 99.9, 100):
        assert series.percentile_us(q) == pytest.approx(np.percentile(values, q) * 1e-3, rel=1e-12)
    assert series.max_us == values.max() * 1e-3


@pytest.mark.parametrize("high_ns", [1_000, 2_000_000, 10**12])
def test_binned_percentiles_are_at_most_0p2_percent_below_numpys(high_ns: int) -> None:
    # Sub-µs lateness (a spinning clock) stays exact to the ns; larger values lose < 1/512.
    values = np.random.default_rng(12).integers(0, high_ns, 10_000)
    series = _filled(values, min_exact=100, max_exact=100)
    for q in (50, 99, 100):
        exact = float(np.percentile(values, q) * 1e-3)
        got = series.percentile_us(q)
        assert exact * (1 - 1 / 512) <= got <= exact
        if high_ns <= 1024:
            assert got == pytest.approx(exact, rel=1e-12)


def test_values_past_the_last_bin_count_as_overflow_and_the_max_bounds_their_percentiles() -> None:
    big = 2**44  # 4.9 h, the first value past the last bin
    values = np.array([1_000] * 97 + [big, big + 1, big + 2])
    series = _filled(values, min_exact=2, max_exact=2)
    assert series.overflow == 3
    assert series.percentile_us(50) == 1.0  # numpy: 1.0
    assert series.max_us == (big + 2) * 1e-3 == series.percentile_us(100)
    assert series.percentile_us(99) == (big + 2) * 1e-3  # an upper bound of numpy's big + 1.01


def test_memory_is_bounded_whatever_the_expected_count() -> None:
    # 1e9 s at 1 kHz: a preallocation of duration × rate would be 8 TB.
    huge = NsSeries(10**12)
    assert huge.nbytes == NsSeries(10**6).nbytes <= 2 * 1024 * 1024
    assert NsSeries(5_000).nbytes < huge.nbytes  # short runs keep a small exact store
