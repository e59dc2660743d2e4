"""``controllers.checked_command``: the check every runner applies to a controller's output."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers import NonFiniteCommand, checked_command
from controllers.protocol import _SCALAR_CHECK_MAX


@pytest.mark.parametrize("n", [1, 4, _SCALAR_CHECK_MAX, _SCALAR_CHECK_MAX + 1, 200])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_every_element_is_checked_and_the_error_names_it(n: int, bad: float) -> None:
    """Both paths (Python-float loop up to _SCALAR_CHECK_MAX, np.isfinite beyond) refuse a
    non-finite value at any position, and the message names that element and its value."""
    for index in sorted({0, n // 2, n - 1}):
        u = np.linspace(-1.0, 1.0, n)
        u[index] = bad
        with pytest.raises(NonFiniteCommand, match=rf"element {index} is {bad!r}$") as info:
            checked_command(u, n, source="law")
        assert info.value.source == "law"
        np.testing.assert_array_equal(info.value.command, u)


def test_the_first_of_several_non_finite_elements_is_named() -> None:
    with pytest.raises(NonFiniteCommand, match=r"element 1 is inf$"):
        checked_command([0.0, math.inf, math.nan], 3, source="law")


def test_finite_commands_come_back_as_float_vectors() -> None:
    """A float64 vector is returned as is (no copy); lists, ints, scalars and (n, 1) arrays are
    converted; huge finite values (whose sum would overflow) are accepted."""
    u = np.array([0.25, -3.0])
    assert checked_command(u, 2, source="law") is u
    out = checked_command([[1], [2]], 2, source="law")
    assert out.dtype == np.float64 and out.tolist() == [1.0, 2.0]
    assert checked_command(0.5, 1, source="law").tolist() == [0.5]
    big = np.full(3, np.finfo(float).max)
    np.testing.assert_array_equal(checked_command(big, 3, source="law"), big)
    f32 = np.array([1.5], dtype=np.float32)
    assert checked_command(f32, 1, source="law").dtype == np.float64


def test_a_command_of_the_wrong_length_is_refused() -> None:
    with pytest.raises(
        ValueError, match=r"law.step\(\) returned a command of shape \(3,\); expected \(2,\)"
    ):
        checked_command(np.zeros(3), 2, source="law")
    with pytest.raises(ValueError, match=r"shape \(2, 2\); expected \(2,\)"):
        checked_command(np.zeros((2, 2)), 2, source="law")
