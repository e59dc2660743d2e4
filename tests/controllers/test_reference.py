"""The filtered step reference: closed form and its derivatives by finite differences."""

from __future__ import annotations

import math

import pytest

from controllers import InvalidParameter
from controllers.reference import FilteredStep, FilteredStepSequence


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


def test_step_sequence_with_one_level_is_the_filtered_step() -> None:
    one = FilteredStepSequence(0.2, (1.0,), (1.0,), 1.5)
    ref = FilteredStep(start=0.2, target=1.0, time_constant_s=1.5, step_time_s=1.0)
    for t in (0.0, 1.0, 2.3, 7.0):
        assert one(t).position == pytest.approx(ref(t).position, abs=1e-15)
        assert one(t).velocity == pytest.approx(ref(t).velocity, abs=1e-15)
        assert one(t).acceleration == pytest.approx(ref(t).acceleration, abs=1e-15)


def test_step_sequence_superposes_unsettled_steps() -> None:
    seq = FilteredStepSequence(1.1, (1.4, 0.8, 1.4), (0.0, 2.0, 4.0), 1.5)
    # At t = 3 s: 1.1 + 0.3(1 − e^{−2}) − 0.6(1 − e^{−2/3}).
    expected = 1.1 + 0.3 * (1 - math.exp(-2.0)) - 0.6 * (1 - math.exp(-1.0 / 1.5))
    assert seq(3.0).position == pytest.approx(expected, rel=1e-12)
    assert seq(80.0).position == pytest.approx(1.4, abs=1e-12)
    h = 1e-5
    for t in (1.0, 2.5, 5.0):
        v_fd = (seq(t + h).position - seq(t - h).position) / (2 * h)
        a_fd = (seq(t + h).velocity - seq(t - h).velocity) / (2 * h)
        assert seq(t).velocity == pytest.approx(v_fd, rel=1e-7)
        assert seq(t).acceleration == pytest.approx(a_fd, rel=1e-7)


def test_step_sequence_rejects_bad_times() -> None:
    with pytest.raises(InvalidParameter, match="strictly increasing"):
        FilteredStepSequence(0.0, (1.0, 2.0), (3.0, 3.0), 1.5)
    with pytest.raises(InvalidParameter, match="same length"):
        FilteredStepSequence(0.0, (1.0, 2.0), (3.0,), 1.5)
