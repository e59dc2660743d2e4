"""Reference plants used by the lmi_design tests, with their sources."""

from __future__ import annotations

import control
import numpy as np


def sgc_example7(channel: str) -> control.StateSpace:
    """Scherer, Gahinet & Chilali (IEEE TAC 42(7), 1997), Example 7, generalized plant.

    ``channel="hinf"`` gives the H∞ channel (optimal γ ≈ 9.508), ``"h2"`` the H2 channel (optimal
    H2 norm 7.74835); data as in ``../shared/reference/README.md``. One measurement, one control.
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
        raise ValueError(f"channel must be 'hinf' or 'h2'; got {channel!r}")
    D11 = np.zeros((C1.shape[0], 1))
    return control.ss(
        A, np.hstack([B1, B2]), np.vstack([C1, C2]), np.block([[D11, D12], [D21, np.zeros((1, 1))]])
    )


def sp_example_2_11() -> control.StateSpace:
    """Skogestad & Postlethwaite, Multivariable Feedback Control, Example 2.11 (S/KS).

    ``G = 200/((10s + 1)(0.05s + 1)²)``, ``W1 = (s/M + ω_b)/(s + ω_b·A)`` with ``M = 1.5``,
    ``ω_b = 10`` rad/s, ``A = 1e-4``, ``W2 = 1``.  Inputs ``(r, u)``, outputs
    ``(W1·e, W2·u, e)`` with ``e = r − G u``; the book's optimal γ ≈ 1.37.  Measurement ``e``,
    control ``u`` (``u = K e``).
    """
    s = control.tf("s")
    G = 200 / ((10 * s + 1) * (0.05 * s + 1) ** 2)
    M, wb, Aeps = 1.5, 10.0, 1e-4
    W1 = (s / M + wb) / (s + wb * Aeps)
    Gss = control.ss(G)
    W1ss = control.ss(W1)
    # e = r - G u; z1 = W1 e; z2 = u; y = e.
    e_from = control.ss([], [], [], [[1.0, 0.0]]) - Gss * control.ss([], [], [], [[0.0, 1.0]])
    z1 = W1ss * e_from
    z2 = control.ss([], [], [], [[0.0, 1.0]])
    P = control.append(z1, z2, e_from)
    # append stacks inputs; tie the three (r, u) input pairs together.
    tie = np.vstack([np.eye(2), np.eye(2), np.eye(2)])
    P = P * control.ss([], [], [], tie)
    return control.minreal(P, verbose=False)


def compleib_plant(data: dict) -> tuple[control.StateSpace, int, int]:
    """``(P, nmeas, ncon)`` of a COMPleib problem (``A, B1, B, C1, C, D11, D12, D21``, D22 = 0)."""
    A = np.array(data["A"], dtype=float)
    B1 = np.array(data["B1"], dtype=float)
    B2 = np.array(data["B"], dtype=float)
    C1 = np.array(data["C1"], dtype=float)
    C2 = np.array(data["C"], dtype=float)
    D11 = np.array(data["D11"], dtype=float)
    D12 = np.array(data["D12"], dtype=float)
    D21 = np.array(data["D21"], dtype=float)
    D22 = np.zeros((C2.shape[0], B2.shape[1]))
    P = control.ss(A, np.hstack([B1, B2]), np.vstack([C1, C2]), np.block([[D11, D12], [D21, D22]]))
    return P, C2.shape[0], B2.shape[1]


def random_plant(order: int, seed: int) -> control.StateSpace:
    """Seeded random generalized plant (2 w, 2 z, 1 u, 1 y) with regular D12, D21.

    ``D12 = [0; 1]``, ``D21 = [0 1]``, ``D11 = 0``: the Riccati assumptions hold generically.
    """
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((order, order))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.5 * rng.standard_normal()) * np.eye(order)
    B1 = np.hstack([rng.standard_normal((order, 1)), np.zeros((order, 1))])
    B2 = rng.standard_normal((order, 1))
    C1 = np.vstack([rng.standard_normal((1, order)), np.zeros((1, order))])
    C2 = rng.standard_normal((1, order))
    D11 = np.zeros((2, 2))
    D12 = np.array([[0.0], [1.0]])
    D21 = np.array([[0.0, 1.0]])
    return control.ss(
        A, np.hstack([B1, B2]), np.vstack([C1, C2]), np.block([[D11, D12], [D21, np.zeros((1, 1))]])
    )
