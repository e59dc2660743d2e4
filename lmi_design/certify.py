"""Closed-loop certificates: a controller is believed only after its loop is rebuilt and measured.

Nothing a solver or a Riccati code reports is taken at its word (SLICOT's SB10AD misreports γ
near the optimum; interior-point solutions are feasible only to tolerance): :func:`certify_hinf`
closes ``lft(P, K)``, checks stability and recomputes ``‖·‖∞`` by :func:`lmi_design.hinfnorm`.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from lmi_design.norms import h2norm, hinfnorm, is_stable

CERTIFICATE_RTOL: float = 1e-3
"""A controller certifies level ``γ`` when ``‖lft(P, K)‖∞ ≤ γ·(1 + CERTIFICATE_RTOL)``."""


@dataclass(frozen=True)
class Certificate:
    """Outcome of a closed-loop check.

    Attributes
    ----------
    passed : bool
        Stable and within the level.
    stable : bool
    norm : float
        Recomputed closed-loop norm (``inf`` if unstable).
    target : float
        Level that was to be certified.
    closed_loop : control.StateSpace
    """

    passed: bool
    stable: bool
    norm: float
    target: float
    closed_loop: control.StateSpace


def close_loop(P: control.StateSpace, K: control.StateSpace) -> control.StateSpace:
    """``lft(P, K)`` with ``u = K y`` (python-control's ``StateSpace.lft``)."""
    return P.lft(K)


def _finite(sys: control.StateSpace) -> bool:
    """Whether every matrix of ``sys`` is finite (a near-singular rebuild can give NaN)."""
    return all(
        np.all(np.isfinite(np.asarray(m, dtype=float))) for m in (sys.A, sys.B, sys.C, sys.D)
    )


def certify_hinf(
    P: control.StateSpace, K: control.StateSpace, target: float, *, rtol: float = CERTIFICATE_RTOL
) -> Certificate:
    """Check that ``K`` stabilises ``P`` with ``‖lft(P, K)‖∞ ≤ target·(1 + rtol)``."""
    cl = close_loop(P, K)
    if not _finite(cl):
        return Certificate(False, False, np.inf, target, cl)
    stable = is_stable(cl)
    norm = hinfnorm(cl).norm if stable else np.inf
    return Certificate(stable and norm <= target * (1 + rtol), stable, norm, target, cl)


def certify_h2(
    P: control.StateSpace, K: control.StateSpace, target: float, *, rtol: float = CERTIFICATE_RTOL
) -> Certificate:
    """Check that ``K`` stabilises ``P`` with ``‖lft(P, K)‖₂ ≤ target·(1 + rtol)``."""
    cl = close_loop(P, K)
    if not _finite(cl):
        return Certificate(False, False, np.inf, target, cl)
    stable = is_stable(cl)
    norm = h2norm(cl) if stable else np.inf
    return Certificate(stable and norm <= target * (1 + rtol), stable, norm, target, cl)
