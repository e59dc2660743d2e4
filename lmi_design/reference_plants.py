"""Reference generalized plants with published optima, and seeded random plants.

Used by the tests, the golden data and the H∞ benchmark. Each returns a
:class:`control.StateSpace` partitioned as :func:`lmi_design.hinfsyn` expects.
"""

from __future__ import annotations

import control
import numpy as np


def sgc_example7(channel: str) -> control.StateSpace:
    """Scherer, Gahinet & Chilali (IEEE TAC 42(7), 1997), Example 7; one measurement, one control.

    ``channel="hinf"``: the H∞ channel (optimal γ ≈ 9.508); ``"h2"``: the H2 channel (optimal
    H2 norm 7.74835).

    Examples
    --------
    >>> sgc_example7("hinf").nstates
    3
    """
    A = np.array([[0.0, 10.0, 2.0], [-1.0, 1.0, 0.0], [0.0, 2.0, -5.0]])
    B1 = np.array([[1.0], [0.0], [1.0]])
    B2 = np.array([[0.0], [1.0], [0.0]])
    C2 = np.array([[0.0, 1.0, 0.0]])
    D21 = np.array([[2.0]])
    if channel == "hinf":
        C1 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
        D12 = np.array([[0.0], [1.0]])
    elif channel == "h2":
        C1 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
        D12 = np.array([[0.0], [0.0], [1.0]])
    else:
        raise ValueError(f"channel: expected 'hinf' or 'h2'; got {channel!r}")
    D11 = np.zeros((C1.shape[0], 1))
    return control.ss(
        A, np.hstack([B1, B2]), np.vstack([C1, C2]), np.block([[D11, D12], [D21, np.zeros((1, 1))]])
    )


def sp_example_2_11() -> control.StateSpace:
    """Skogestad & Postlethwaite, *Multivariable Feedback Control*, Example 2.11 (S/KS).

    ``G = 200/((10s + 1)(0.05s + 1)²)``, ``W1 = (s/M + ω_b)/(s + ω_b·A)`` with ``M = 1.5``,
    ``ω_b = 10`` rad/s, ``A = 1e-4``, ``W2 = 1``.  Inputs ``(r, u)``, outputs
    ``(W1·e, W2·u, e)`` with ``e = r − G u``; measurement ``e``, control ``u``; optimal γ ≈ 1.37.
    """
    s = control.tf("s")
    G = control.ss(200 / ((10 * s + 1) * (0.05 * s + 1) ** 2))
    M, wb, Aeps = 1.5, 10.0, 1e-4
    W1 = control.ss((s / M + wb) / (s + wb * Aeps))
    pick_r = control.ss([], [], [], [[1.0, 0.0]])
    pick_u = control.ss([], [], [], [[0.0, 1.0]])
    error = pick_r - G * pick_u
    P = control.append(W1 * error, pick_u, error)
    P = P * control.ss([], [], [], np.vstack([np.eye(2)] * 3))
    return control.minreal(P, verbose=False)


def random_plant(order: int, seed: int) -> control.StateSpace:
    """Seeded random generalized plant: 2 w, 2 z, 1 u, 1 y, regular.

    ``D12 = [0; 1]``, ``D21 = [0 1]``, ``D11 = 0``, ``D22 = 0``: the Riccati assumptions hold
    generically. ``A`` is shifted so its rightmost eigenvalue is ``−0.5·ξ`` (ξ standard normal),
    so roughly half the plants are open-loop unstable.
    """
    if order < 1:
        raise ValueError(f"order: expected ≥ 1; got {order!r}")
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((order, order))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.5 * rng.standard_normal()) * np.eye(order)
    B1 = np.hstack([rng.standard_normal((order, 1)), np.zeros((order, 1))])
    B2 = rng.standard_normal((order, 1))
    C1 = np.vstack([rng.standard_normal((1, order)), np.zeros((1, order))])
    C2 = rng.standard_normal((1, order))
    D = np.block([[np.zeros((2, 2)), np.array([[0.0], [1.0]])], [np.array([[0.0, 1.0]]), 0.0]])
    return control.ss(A, np.hstack([B1, B2]), np.vstack([C1, C2]), D)
