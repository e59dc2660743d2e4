"""Scaling transforms preserve the plant; the Riccati building blocks against scipy."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg

from lmi_design.partition import partition
from lmi_design.riccati import optimal_level, stabilizing_solution
from lmi_design.scaling import (
    balancing_scaling,
    pair_balancing,
    scale_performance,
    scale_states,
    transform_states,
)
from tests.lmi_design.problems import random_plant, sgc_example7


def _response(b, s: complex) -> np.ndarray:
    return b.to_statespace()(s)


def test_state_balancing_is_exact_and_keeps_the_transfer_function() -> None:
    P = sgc_example7("hinf")
    b = partition(P, 1, 1)
    t = balancing_scaling(b)
    assert np.all(np.log2(t) == np.round(np.log2(t)))  # powers of two: exact in floating point
    bs = scale_states(b, t)
    for s in (0.3j, 2.0j, 1.0 + 1.0j):
        assert np.allclose(_response(bs, s), _response(b, s), rtol=1e-12, atol=1e-12)
    T = np.array([[1.0, 2.0, 0.0], [0.0, 1.0, 0.0], [0.5, 0.0, 3.0]])
    bt = transform_states(b, T)
    assert np.allclose(_response(bt, 1.5j), _response(b, 1.5j), rtol=1e-12)
    assert np.allclose(scale_performance(b, 4.0).C1, b.C1 / 4.0)
    with pytest.raises(ValueError, match="level"):
        scale_performance(b, 0.0)


def test_pair_balancing_makes_x_and_y_equal_and_diagonal() -> None:
    rng = np.random.default_rng(0)
    M = rng.standard_normal((4, 4))
    X = M @ M.T + 0.1 * np.eye(4)
    N = rng.standard_normal((4, 4))
    Y = 100.0 * (N @ N.T + 0.1 * np.eye(4))
    T, sigma = pair_balancing(X, Y)
    Ti = np.linalg.inv(T)
    assert np.allclose(Ti @ X @ Ti.T, np.diag(sigma), atol=1e-9)
    assert np.allclose(T.T @ Y @ T, np.diag(sigma), atol=1e-9)
    assert np.allclose(np.sort(sigma**2), np.sort(np.linalg.eigvals(X @ Y).real), rtol=1e-9)


def test_stabilizing_solution_matches_scipy_care() -> None:
    """``AᵀX + XA − XBBᵀX + Q = 0``: Hamiltonian ``[[A, −BBᵀ], [−Q, −Aᵀ]]``."""
    rng = np.random.default_rng(3)
    A = rng.standard_normal((5, 5))
    B = rng.standard_normal((5, 2))
    Q = np.eye(5)
    H = np.block([[A, -B @ B.T], [-Q, -A.T]])
    X = stabilizing_solution(H)
    assert X is not None
    assert np.allclose(X, scipy.linalg.solve_continuous_are(A, B, Q, np.eye(2)), rtol=1e-9)
    # Imaginary-axis eigenvalues: no stabilising solution.
    assert stabilizing_solution(np.array([[0.0, 1.0], [-1.0, 0.0]])) is None


def test_riccati_optimal_level_matches_slicot_on_a_random_plant() -> None:
    pytest.importorskip("slycot", reason="SLICOT peer (python-control hinfsyn) not installed")
    P = random_plant(5, 7)
    _, _, gamma_slicot, _ = control.hinfsyn(P, 1, 1)
    assert optimal_level(partition(P, 1, 1)) == pytest.approx(gamma_slicot, rel=1e-6)
