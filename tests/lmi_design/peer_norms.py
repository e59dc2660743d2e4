"""Independent closed-loop checks for the lmi_design tests: nothing here calls ``hinfnorm``.

The certificate inside the library recomputes ``‖lft(P, K)‖∞`` with :func:`lmi_design.hinfnorm`;
a test that checked it with the same function would only repeat it.  The peer here is a
**lower bound** on the true norm from two unrelated methods: python-control's ``linfnorm``
(SLICOT AB13DD, tol 1e-10) and a dense frequency sweep (log-spaced for continuous systems,
uniform in angle for discrete ones).  Both are needed: AB13DD itself misses peaks of biproper
systems (19 of 1200 random systems with ``D ≠ 0`` measured, by up to 33 %; lmi_design.norms).
"""

from __future__ import annotations

import control
import numpy as np

SWEEP_POINTS = 4000
"""Sweep density: log-spaced over 1e-4 … 1e5 rad/s (continuous) or uniform in [0, π] (discrete)."""


PEER_RTOL = 1e-5
"""How far a reported norm may lie below the peer's lower bound (rounding of σ̄ on stiff loops)."""


def _sweep_sigma_max(sys: control.StateSpace) -> float:
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    if sys.dt:
        s = np.exp(1j * np.linspace(0.0, np.pi, SWEEP_POINTS))
    else:
        s = 1j * np.concatenate([[0.0], np.logspace(-4, 5, SWEEP_POINTS)])
    n = A.shape[0]
    G = D[None] + C[None] @ np.linalg.solve(
        s[:, None, None] * np.eye(n)[None] - A[None], np.broadcast_to(B, (s.size, *B.shape))
    )
    sweep = float(np.linalg.svd(G, compute_uv=False)[:, 0].max())
    return max(sweep, float(np.linalg.svd(D, compute_uv=False)[0]) if D.size else 0.0)


def is_stable_peer(sys: control.StateSpace) -> bool:
    """Poles in ``Re s < 0`` (continuous) or ``|z| < 1`` (discrete), from numpy directly."""
    poles = np.linalg.eigvals(np.asarray(sys.A, dtype=float))
    return bool(np.max(np.abs(poles)) < 1.0) if sys.dt else bool(np.max(poles.real) < 0.0)


def peer_hinf_lower_bound(sys: control.StateSpace) -> float:
    """``max(control.linfnorm(sys), dense sweep)``: a lower bound on ``‖sys‖∞`` (stable ``sys``)."""
    assert is_stable_peer(sys), "peer_hinf_lower_bound needs a stable system"
    if np.asarray(sys.A).size == 0:
        return float(np.linalg.svd(np.asarray(sys.D, dtype=float), compute_uv=False)[0])
    slicot = float(control.linfnorm(sys)[0])
    return max(slicot, _sweep_sigma_max(sys))


def assert_hinf_certified(
    cl: control.StateSpace, reported: float, level: float, rtol: float
) -> None:
    """``cl`` stable; the reported norm is not below the peer; the peer is within ``level·(1+rtol)``.

    Parameters
    ----------
    cl : control.StateSpace
        Closed loop recomputed by the test.
    reported : float
        The norm the library reported for ``cl`` (its certificate's ``hinfnorm``).
    level : float
        Level that was to be certified.
    rtol : float
        Certificate tolerance (tests/solver_tolerances.py ``certificate_rel``).
    """
    assert is_stable_peer(cl)
    peer = peer_hinf_lower_bound(cl)
    # The true norm is ≥ peer, so a reported norm below it is a missed peak, up to the rounding
    # of σ̄ itself: on stiff loops (S&P 2.11's Riccati loop, poles −1e-3 … −4.4e6) σ̄(G(jω))
    # evaluated near ω = 1e-3 scatters by 2e-6 relative from one frequency to the next.
    assert reported >= peer * (1 - PEER_RTOL), (reported, peer)
    assert peer <= level * (1 + rtol), (peer, level)


RICCATI_BISECTION_RTOL = 1e-9
"""Relative width of our Riccati level bisection (lmi_design.riccati): how far a proven upper
bound may lie below the Riccati level it is compared with."""


def assert_proven_level_near(result, optimum: float, rtol: float) -> None:  # type: ignore[no-untyped-def]
    """The level ``result``'s X, Y prove (``diagnostics.level_proven``, an upper bound on the
    optimum) is within ``rtol`` above ``optimum`` (the Riccati optimum): one-sided."""
    proven = result.diagnostics.level_proven
    assert np.isfinite(proven), "the LMI solution proves no level"
    assert proven >= result.gamma_lmi * (1 - 1e-12)  # the solver's level or above it
    rel = proven / optimum - 1.0
    assert -RICCATI_BISECTION_RTOL <= rel <= rtol, (proven, optimum, rel)
