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
