"""The bilinear (Tustin, no pre-warp) map between discrete and continuous state-space models.

With ``c = 2/T`` (``T`` the sample time [s]) the substitution ``z = (c + s)/(c − s)``, i.e.
``s = c(z − 1)/(z + 1)``, maps the open unit disc onto the open left half-plane and the unit
circle onto the imaginary axis (``z = e^{jθ}`` ↦ ``s = jc·tan(θ/2)``), so it preserves
stability, H∞ norms and linear-fractional interconnections: ``lft(P, K)`` mapped is
``lft(P_c, K_c)`` of the mapped parts.  (It does **not** preserve H2 norms.)  In state space,
for ``G(z) = D + C(zI − A)⁻¹B``:

.. math::

    A_c = c(A − I)(A + I)^{-1},\\ B_c = \\sqrt{2c}\\,(A + I)^{-1}B,\\
    C_c = \\sqrt{2c}\\,C(A + I)^{-1},\\ D_c = D − C(A + I)^{-1}B,

and back ``A = (cI + A_c)(cI − A_c)^{-1}``, ``B = \\sqrt{2c}(cI − A_c)^{-1}B_c``,
``C = \\sqrt{2c}\\,C_c(cI − A_c)^{-1}``, ``D = D_c + C_c(cI − A_c)^{-1}B_c``.  A discrete pole
at ``z = −1`` (a continuous pole at ``s = c``) has no image: it is refused.
"""

from __future__ import annotations

import control
import numpy as np

from lmi_design.errors import AssumptionViolation

_SINGULAR_RCOND = 1e-12


def _factor(M: np.ndarray, what: str) -> np.ndarray:
    """``M⁻¹``, refusing a (numerically) singular ``M`` with the reason in words."""
    n = M.shape[0]
    if n and 1.0 / np.linalg.cond(M) < _SINGULAR_RCOND:
        raise AssumptionViolation(what, f"rcond = {1.0 / np.linalg.cond(M):.2e}")
    return np.linalg.inv(M) if n else np.zeros((0, 0))


def _check_dt(sample_time_s: float) -> float:
    if not (np.isfinite(sample_time_s) and sample_time_s > 0):
        raise ValueError(
            f"sample_time_s: expected a finite sample time > 0 [s]; got {sample_time_s!r}"
        )
    return 2.0 / float(sample_time_s)


def to_continuous(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, sample_time_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Continuous ``(A_c, B_c, C_c, D_c)`` of a discrete ``(A, B, C, D)`` (module doc formulas).

    Parameters
    ----------
    A, B, C, D : ndarray
        Discrete model, shapes (n, n), (n, m), (p, n), (p, m).
    sample_time_s : float
        Sample time ``T`` [s]; the map uses ``c = 2/T``.

    Raises
    ------
    AssumptionViolation
        ``A`` has an eigenvalue at ``z = −1``.

    Examples
    --------
    >>> import numpy as np
    >>> Ac, Bc, Cc, Dc = to_continuous(np.array([[0.5]]), np.array([[1.0]]),
    ...                                np.array([[1.0]]), np.array([[0.0]]), 2.0)
    >>> float(Ac[0, 0])  # (0.5 − 1)/(0.5 + 1)
    -0.3333333333333333
    """
    c = _check_dt(sample_time_s)
    n = A.shape[0]
    E = _factor(A + np.eye(n), "no plant pole at z = -1 (the bilinear map sends it to s = inf)")
    root = np.sqrt(2.0 * c)
    return c * (A - np.eye(n)) @ E, root * E @ B, root * C @ E, D - C @ E @ B


def to_discrete(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, sample_time_s: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Discrete ``(A_d, B_d, C_d, D_d)`` of a continuous ``(A, B, C, D)``; inverse of :func:`to_continuous`.

    Raises
    ------
    AssumptionViolation
        ``A`` has an eigenvalue at ``s = 2/T`` (it would map to ``z = ∞``).
    """
    c = _check_dt(sample_time_s)
    n = A.shape[0]
    E = _factor(c * np.eye(n) - A, f"no pole at s = 2/T = {c:g} rad/s (it maps to z = inf)")
    root = np.sqrt(2.0 * c)
    return (c * np.eye(n) + A) @ E, root * E @ B, root * C @ E, D + C @ E @ B


def statespace_to_discrete(K: control.StateSpace, sample_time_s: float) -> control.StateSpace:
    """A continuous :class:`control.StateSpace` mapped by :func:`to_discrete`, with ``dt = T``."""
    A, B, C, D = (np.asarray(m, dtype=float) for m in (K.A, K.B, K.C, K.D))
    return control.ss(*to_discrete(A, B, C, D, sample_time_s), float(sample_time_s))
