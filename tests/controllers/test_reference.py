"""The filtered step reference: closed form and its derivatives by finite differences."""

from __future__ import annotations

import math

import pytest

from controllers import InvalidParameter
from controllers.reference import FilteredStep


def test_filtered_step_values_and_limits() -> None:
    ref = FilteredStep(start=0.2, target=1.0, time_constant_s=1.5, step_time_s=1.0)
    assert ref(0.5).position == 0.2 and ref(0.5).velocity == 0.0
    # One time constant after the step: 63.2 % of the way (1 − e⁻¹).
    assert ref(2.5).position == pytest.approx(0.2 + 0.8 * (1 - math.exp(-1)), rel=1e-12)
    assert ref(1.0).velocity == pytest.approx(0.8 / 1.5)
    assert ref(60.0).position == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("t", [0.3, 1.7, 4.0, 9.0])
def test_filtered_step_derivatives_match_central_differences(t: float) -> None:
    ref = FilteredStep(start=0.0, target=0.8, time_constant_s=1.5)
    h = 1e-5
    v_fd = (ref(t + h).position - ref(t - h).position) / (2 * h)
    a_fd = (ref(t + h).velocity - ref(t - h).velocity) / (2 * h)
    assert ref(t).velocity == pytest.approx(v_fd, rel=1e-7)
    assert ref(t).acceleration == pytest.approx(a_fd, rel=1e-7)


def test_filtered_step_rejects_bad_time_constant() -> None:
    with pytest.raises(InvalidParameter, match="time_constant_s"):
        FilteredStep(start=0.0, target=1.0, time_constant_s=0.0)
