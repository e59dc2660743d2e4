"""The cold-step test of OnlineMPC (mpc.cold_step): hand-computed predictions, and the numba
kernel equal to the NumPy test."""

from __future__ import annotations

import numpy as np
import pytest

from mpc.cold_step import ColdStepTest, kernel

INF = np.inf
# Double integrator at dt = 0.1 s: x⁺ = A x + B u (position bounded ±1, velocity unbounded).
A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.005], [0.1]])
X_MIN, X_MAX = np.array([-1.0, -INF]), np.array([1.0, INF])


@pytest.mark.parametrize("compiled", [True, False])
def test_prediction_by_hand(compiled: bool) -> None:
    """From x = 0, u = 1: the prediction is (0.005, 0.1); 10 % of the interval [−1, 1] is 0.2,
    so position 0.2 (off by 0.195) is warm and 0.21 (off by 0.205) is cold; the unbounded
    velocity never makes a step cold; the affine term shifts the prediction."""
    test = ColdStepTest(A, B, X_MIN, X_MAX, 0.1, compiled=compiled)
    zero, u, e0 = np.zeros(2), np.array([1.0]), np.zeros(2)
    assert not test.missed(np.array([0.2, 50.0]), zero, u, e0)
    assert test.missed(np.array([0.21, 0.1]), zero, u, e0)
    assert test.missed(np.array([-0.2, 0.1]), zero, u, e0)  # off by 0.205 below
    e = np.array([0.1, 0.0])  # prediction 0.105: 0.21 is off by 0.105 only
    assert not test.missed(np.array([0.21, 0.1]), zero, u, e)


def test_compiled_equals_numpy() -> None:
    if kernel() is None:
        pytest.skip("numba not importable: only the NumPy test exists")
    rng = np.random.default_rng(11)
    for _ in range(200):
        n_x, n_u = int(rng.integers(1, 6)), int(rng.integers(1, 3))
        A_r, B_r = rng.normal(size=(n_x, n_x)), rng.normal(size=(n_x, n_u))
        x_max = rng.choice([1.0, 2.0, INF], size=n_x)
        x_min = -rng.choice([0.5, 1.0, INF], size=n_x)
        args = (rng.normal(size=n_x), rng.normal(size=n_x), rng.normal(size=n_u))
        e = rng.normal(size=n_x) * 0.1
        fast = ColdStepTest(A_r, B_r, x_min, x_max, 0.3).missed(*args, e)
        slow = ColdStepTest(A_r, B_r, x_min, x_max, 0.3, compiled=False).missed(*args, e)
        assert fast is slow
