"""The level an LMI solution really proves: the projected LMIs re-checked in floating point.

An interior-point solve near the H∞ optimum stops at ``OPTIMAL_INACCURATE`` with residuals of
~1e-9 that still move its reported ``γ`` by several 1e-4 either way: on a random order-10
plant (``random_plant(10, 1000)``) solves of the same LMIs in different coordinates reported
levels from 7e-4 *below* the Riccati optimum to 2e-3 above it.  A level below the optimum is
not a level at all, and keeping "the lowest of several solves" picks exactly those.

:func:`proven_level` takes the solver's ``(γ, X, Y)`` and returns the smallest level at which
``X, Y`` satisfy the projected LMIs of :func:`lmi_design.hinf_lmi.projected_lmis` and the
coupling ``[[X, I], [I, Y]] ≻ 0`` with eigenvalues computed in double precision (strictly, with
a relative margin :data:`PROOF_RTOL`).  Both LMIs are ``F₀ − γ Q`` with ``Q ⪰ 0``, so
feasibility is monotone in ``γ`` and a bisection finds that level; a coupling violated by the
solver's tolerance is repaired first by scaling ``X`` up (``X Y`` has its eigenvalues
multiplied by the same factor).  By the projection lemma a strictly feasible ``(X, Y)`` at
``γ`` proves a controller with ``‖T‖∞ < γ`` exists: the result is an upper bound on the
optimum computed from the LMI solution alone (no Riccati equation involved).
"""

from __future__ import annotations

import numpy as np

from lmi_design.hinf_lmi import null_space_bases, projected_lmis
from lmi_design.partition import PlantPartition

PROOF_RTOL: float = 1e-12
"""Relative margin of the floating-point check: ``λ_max(F) ≤ −PROOF_RTOL·‖F‖`` and
``λ_min(XY) ≥ 1 + PROOF_RTOL``.  The symmetric eigensolver's error is ~k·eps·‖F‖ ≈ 5e-15·‖F‖ for
the k ≤ 20 rows here, and forming ``F`` from ``X, Y`` adds as much: 1e-12 is ~100× above both.
(It was 1e-10: the re-centred level solve of random_plant(10, 1000) reaches the optimum with
``‖F‖ ≈ 1.5e6`` and ``λ_max(F) ≈ −2e-5``, i.e. −1.3e-11 relative, a valid proof it rejected.)"""

_MAX_WIDENING = 1e-2
"""Largest relative increase of ``γ`` searched before the solution is declared unusable."""


def _strictly_negative(F: np.ndarray) -> bool:
    w = np.linalg.eigvalsh((F + F.T) / 2)
    return bool(w[-1] <= -PROOF_RTOL * max(abs(w[0]), abs(w[-1])))


def proven_level(b: PlantPartition, gamma: float, X: np.ndarray, Y: np.ndarray) -> float:
    """Smallest level ``γ' ≥ γ`` (up to ``γ(1 + 1e-2)``) that ``X, Y`` prove; ``inf`` if none.

    Parameters
    ----------
    b : PlantPartition
        The plant the LMIs were posed on (``D22`` does not enter).
    gamma : float
        The solver's level.
    X, Y : ndarray, shape (n, n)
        The solver's variables, in ``b``'s coordinates.

    Returns
    -------
    float
        A level ``γ'`` with ``F_X(c X, γ') ≺ 0``, ``F_Y(Y, γ') ≺ 0`` and
        ``[[c X, I], [I, Y]] ≻ 0`` for a scale ``c ≥ 1`` (1 unless the coupling needs it),
        checked by symmetric eigenvalues; ``inf`` when ``X`` or ``Y`` is not positive definite
        or no level up to ``γ(1 + 1e-2)`` passes.

    Examples
    --------
    >>> import numpy as np
    >>> from lmi_design.partition import partition
    >>> from lmi_design.reference_plants import sgc_example7
    >>> b = partition(sgc_example7("hinf"), 1, 1)
    >>> bool(np.isinf(proven_level(b, 9.6, np.eye(3), np.eye(3))))  # not a solution
    True
    """
    if not (np.isfinite(gamma) and gamma > 0):
        return np.inf
    X = (X + X.T) / 2
    Y = (Y + Y.T) / 2
    try:
        L = np.linalg.cholesky(X)
        np.linalg.cholesky(Y)
    except np.linalg.LinAlgError:
        return np.inf
    xy_min = float(np.linalg.eigvalsh(L.T @ Y @ L)[0])  # λ_min(XY)
    if not np.isfinite(xy_min) or xy_min <= 0:
        return np.inf
    c = max(1.0, (1.0 + 4 * PROOF_RTOL) / xy_min)
    Xc = c * X
    N_X, N_Y = null_space_bases(b.B2, b.C2, b.D12, b.D21)
    # Both LMIs are affine in the level: F(γ) = F(0) − γ (F(0) − F(1)), built twice only.
    at = [
        projected_lmis(b.A, b.B1, b.C1, b.D11, N_X, N_Y, Xc, Y, g, discrete=b.is_discrete)
        for g in (0.0, 1.0)
    ]
    pairs = [(F0, F0 - F1) for F0, F1 in zip(at[0], at[1], strict=True)]

    def feasible(level: float) -> bool:
        return all(_strictly_negative(F0 - level * Q) for F0, Q in pairs)

    if feasible(gamma):
        return float(gamma)
    lo, step = gamma, 1e-9
    while not feasible(gamma * (1.0 + step)):
        lo = gamma * (1.0 + step)
        step *= 4.0
        if step > _MAX_WIDENING:
            return np.inf
    hi = gamma * (1.0 + step)
    while hi - lo > 1e-8 * gamma:
        mid = 0.5 * (lo + hi)
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    return float(hi)
