"""The Riccati AssumptionViolation says each fact once (review: the rank text appeared twice)."""

from __future__ import annotations

import control
import pytest

from lmi_design import AssumptionViolation, hinfsyn

# x' = x + w + u, z = [x; u], y = x + v, with D12 = 0 (and then D21 = 0 as well).
A, B, C = [[1.0]], [[1.0, 0.0, 1.0]], [[1.0], [0.0], [1.0]]


def test_one_violation_is_named_once_with_its_rank() -> None:
    P = control.ss(A, B, C, [[0, 0, 0], [0, 0, 0], [0, 1, 0]])
    with pytest.raises(AssumptionViolation) as e:
        hinfsyn(P, 1, 1, method="riccati")
    assert (e.value.assumption, e.value.detail) == ("D12 full column rank", "rank 0 < 1")
    msg = str(e.value)
    assert msg.count("D12 full column rank") == 1 and msg.count("rank 0 < 1") == 1
    assert msg.startswith("Riccati H∞/H2 assumption violated: D12 full column rank (rank 0 < 1);")


def test_further_violations_are_listed_in_the_detail() -> None:
    P = control.ss(A, B, C, [[0, 0, 0], [0, 0, 0], [0, 0, 0]])
    with pytest.raises(AssumptionViolation) as e:
        hinfsyn(P, 1, 1, method="riccati")
    assert e.value.assumption == "D12 full column rank"
    assert e.value.detail.startswith("rank 0 < 1; also violated: D21 full row rank (rank 0 < 1)")
    assert str(e.value).count("D12 full column rank") == 1
