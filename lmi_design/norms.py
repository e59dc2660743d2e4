"""System norms: H∞ by Hamiltonian level-set iteration, H2 by Gramians, singular values.

H∞ (Bruinsma & Steinbuch, Systems & Control Letters 14, 1990): for a stable ``G = (A, B, C, D)``
and a level ``γ > σ̄(D)``, ``γ`` is a singular value of ``G(jω)`` iff ``jω`` is an eigenvalue of

.. math::

    H(γ) = \\begin{bmatrix} A + BR^{-1}D^TC & γ BR^{-1}B^T \\\\
    -γ C^T S^{-1} C & -(A + BR^{-1}D^TC)^T \\end{bmatrix},\\quad
    R = γ^2 I - D^TD,\\ S = γ^2 I - DD^T .

Starting from a lower bound, the imaginary eigenvalues of ``H(γ)`` cut the frequency axis into
intervals where ``σ̄ > γ``; the largest ``σ̄`` at their midpoints is the next lower bound. The
iteration converges quadratically.

Discrete time, directly (the default): ``γ > σ̄(D)`` is a singular value of ``G(e^{jθ})`` iff
``z = e^{jθ}`` is a finite generalised eigenvalue of the (symplectic-type) pencil ``F − zE``
built from ``Φ(z) = γ²I − Gᵀ(z⁻¹)G(z)`` with the states ``x`` of ``G`` and ``p`` of its
para-conjugate (``zAᵀp = p − Cᵀy``, ``y = Cx + Dw``):

.. math::

    F = \\begin{bmatrix} A & 0 & B \\\\ -C^TC & I & -C^TD \\\\ -D^TC & 0 & γ^2 I - D^TD
    \\end{bmatrix},\\quad
    E = \\begin{bmatrix} I & 0 & 0 \\\\ 0 & A^T & 0 \\\\ 0 & B^T & 0 \\end{bmatrix},

and the same level-set iteration runs on the angle ``θ ∈ [0, π]``.  Eigenvalues within 1e-4 of
the unit circle are taken as candidates (rounding moves them off it when poles crowd ``z = 1``:
a tolerance of 1e-8 missed a peak by 9e-5 on a lightly damped pair sampled at 0.01 s); the
iteration only ever keeps values of ``σ̄`` it evaluated, so a spurious candidate costs one
evaluation.  Alternatively (``discrete_method="bilinear"``) a discrete system is mapped by
``z = (1 + s)/(1 − s)`` (which preserves the H∞ norm) and the continuous iteration is used; on
200 random sampled systems of order 1–11 the two agree to 1.3e-9.
"""

from __future__ import annotations

import logging
from typing import Literal, NamedTuple

import control
import numpy as np
import scipy.linalg

from lmi_design.partition import sample_time

_log = logging.getLogger(__name__)

_REL_TOL = 1e-9
"""Relative accuracy of the H∞ norm: the result lies in ``[γ, γ(1 + 2·_REL_TOL)]``."""


class HinfNorm(NamedTuple):
    """H∞ norm and where it peaks.

    Attributes
    ----------
    norm : float
        ``sup_ω σ̄(G(jω))`` (``inf`` for an unstable system).
    peak_frequency_rad_s : float
        Frequency of the peak [rad/s] (``nan`` when unstable; ``π/dt`` is Nyquist for discrete).
    """

    norm: float
    peak_frequency_rad_s: float


def _matrices(sys: control.StateSpace) -> tuple[np.ndarray, ...]:
    if not isinstance(sys, control.StateSpace):
        raise TypeError(f"sys must be a control.StateSpace; got {type(sys).__name__}")
    mats = tuple(np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    if not all(np.all(np.isfinite(m)) for m in mats):
        raise ValueError("sys has non-finite matrix entries")
    return mats


def is_stable(sys: control.StateSpace, *, margin: float = 0.0) -> bool:
    """True when every pole lies in ``Re s < −margin`` (continuous) or ``|z| < 1 − margin``."""
    A = np.asarray(sys.A, dtype=float)
    if A.size == 0:
        return True
    eigs = np.linalg.eigvals(A)
    if sample_time(sys) > 0:
        return bool(np.max(np.abs(eigs)) < 1.0 - margin)
    return bool(np.max(eigs.real) < -margin)


def sigma(sys: control.StateSpace, omega_rad_s: np.ndarray) -> np.ndarray:
    """Singular values of the frequency response, largest first.

    Parameters
    ----------
    sys : control.StateSpace
    omega_rad_s : array_like, shape (k,)
        Frequencies [rad/s] (``s = jω``, or ``z = e^{jω dt}`` for a discrete system).

    Returns
    -------
    ndarray, shape (k, min(noutputs, ninputs))

    Examples
    --------
    >>> import control
    >>> sigma(control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]]), [0.0]).round(6).tolist()
    [[1.0]]
    """
    A, B, C, D = _matrices(sys)
    dt = sample_time(sys)
    omega = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
    n = A.shape[0]
    s = np.exp(1j * omega * dt) if dt > 0 else 1j * omega
    if n == 0:
        G = np.broadcast_to(D, (omega.size, *D.shape))
    else:
        # One batched solve over all frequencies: (sI − A)⁻¹ B for each s.
        pencil = s[:, None, None] * np.eye(n)[None] - A[None]
        G = D[None] + C[None] @ np.linalg.solve(pencil, np.broadcast_to(B, (omega.size, *B.shape)))
    return np.linalg.svd(G, compute_uv=False)


def _bilinear_to_continuous(A, B, C, D):  # type: ignore[no-untyped-def]
    """Continuous ``(A, B, C, D)`` with the same H∞ norm as a discrete one, ``z = (1+s)/(1−s)``."""
    n = A.shape[0]
    E = np.linalg.inv(A + np.eye(n))
    return (
        (A - np.eye(n)) @ E,
        np.sqrt(2.0) * E @ B,
        np.sqrt(2.0) * C @ E,
        D - C @ E @ B,
    )


def _sigma_max(A, B, C, D, w: float) -> float:  # type: ignore[no-untyped-def]
    n = A.shape[0]
    G = D + C @ np.linalg.solve(1j * w * np.eye(n) - A, B)
    return float(np.linalg.svd(G, compute_uv=False)[0])


def _imaginary_frequencies(A, B, C, D, gamma: float) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Sorted ``ω ≥ 0`` with ``jω`` an eigenvalue of ``H(γ)``."""
    n = A.shape[0]
    R = gamma**2 * np.eye(D.shape[1]) - D.T @ D
    S = gamma**2 * np.eye(D.shape[0]) - D @ D.T
    Ak = A + B @ np.linalg.solve(R, D.T @ C)
    H = np.block(
        [
            [Ak, gamma * B @ np.linalg.solve(R, B.T)],
            [-gamma * C.T @ np.linalg.solve(S, C), -Ak.T],
        ]
    )
    eigs = scipy.linalg.eigvals(H)
    scale = max(1.0, float(np.max(np.abs(eigs))) if eigs.size else 1.0)
    imag = eigs[np.abs(eigs.real) < 1e-8 * scale]
    freqs = np.sort(np.abs(imag.imag))
    del n
    return freqs


def _continuous_hinf(A, B, C, D) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    n = A.shape[0]
    sigma_d = float(np.linalg.svd(D, compute_uv=False)[0]) if D.size else 0.0
    if n == 0:
        return sigma_d, np.inf
    poles = np.linalg.eigvals(A)
    # Candidate frequencies for the first lower bound: 0, ∞ and the pole moduli / imaginary parts.
    candidates = [0.0, *np.abs(poles), *np.abs(poles.imag)]
    best, best_w = sigma_d, np.inf
    for w in candidates:
        value = _sigma_max(A, B, C, D, float(w))
        if value > best:
            best, best_w = value, float(w)
    if best == 0.0:
        return 0.0, 0.0
    for _ in range(100):
        gamma = (1.0 + 2.0 * _REL_TOL) * best
        freqs = _imaginary_frequencies(A, B, C, D, gamma)
        if freqs.size < 2:
            # No crossing: σ̄ < γ everywhere; or one tangency at the peak.
            if freqs.size == 1:
                value = _sigma_max(A, B, C, D, float(freqs[0]))
                if value > best:
                    best, best_w = value, float(freqs[0])
            break
        mids = np.concatenate([(freqs[:-1] + freqs[1:]) / 2.0, freqs])
        values = np.array([_sigma_max(A, B, C, D, float(w)) for w in mids])
        k = int(np.argmax(values))
        if values[k] <= best * (1.0 + _REL_TOL):
            break
        best, best_w = float(values[k]), float(mids[k])
    return (1.0 + _REL_TOL) * best, best_w


_UNIT_CIRCLE_TOL = 1e-4
"""Pencil eigenvalues with ``||z| − 1| <`` this are candidate crossings (see the module doc)."""


def _sigma_max_z(A, B, C, D, theta: float) -> float:  # type: ignore[no-untyped-def]
    n = A.shape[0]
    G = D + C @ np.linalg.solve(np.exp(1j * theta) * np.eye(n) - A, B)
    return float(np.linalg.svd(G, compute_uv=False)[0])


def _unit_circle_angles(A, B, C, D, gamma: float) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Sorted ``θ ∈ [0, π]`` with ``e^{jθ}`` (near) a generalised eigenvalue of ``(F, E)``."""
    n, m = A.shape[0], B.shape[1]
    Z = np.zeros
    E = np.block(
        [
            [np.eye(n), Z((n, n)), Z((n, m))],
            [Z((n, n)), A.T, Z((n, m))],
            [Z((m, n)), B.T, Z((m, m))],
        ]
    )
    F = np.block(
        [
            [A, Z((n, n)), B],
            [-C.T @ C, np.eye(n), -C.T @ D],
            [-D.T @ C, Z((m, n)), gamma**2 * np.eye(m) - D.T @ D],
        ]
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        eigs = scipy.linalg.eigvals(F, E)
    eigs = eigs[np.isfinite(eigs)]
    on_circle = eigs[np.abs(np.abs(eigs) - 1.0) < _UNIT_CIRCLE_TOL]
    return np.sort(np.abs(np.angle(on_circle)))


def _discrete_hinf(A, B, C, D) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """``(‖G‖∞, peak angle θ [rad])`` of a stable discrete system by the pencil iteration."""
    sigma_d = float(np.linalg.svd(D, compute_uv=False)[0]) if D.size else 0.0
    poles = np.linalg.eigvals(A)
    best, best_theta = sigma_d, np.pi
    for theta in (0.0, np.pi, *np.abs(np.angle(poles))):
        value = _sigma_max_z(A, B, C, D, float(theta))
        if value > best:
            best, best_theta = value, float(theta)
    if best == 0.0:
        return 0.0, 0.0
    for _ in range(100):
        angles = _unit_circle_angles(A, B, C, D, (1.0 + 2.0 * _REL_TOL) * best)
        if angles.size < 2:
            if angles.size == 1:
                value = _sigma_max_z(A, B, C, D, float(angles[0]))
                if value > best:
                    best, best_theta = value, float(angles[0])
            break
        mids = np.concatenate([(angles[:-1] + angles[1:]) / 2.0, angles])
        values = np.array([_sigma_max_z(A, B, C, D, float(t)) for t in mids])
        k = int(np.argmax(values))
        if values[k] <= best * (1.0 + _REL_TOL):
            break
        best, best_theta = float(values[k]), float(mids[k])
    return (1.0 + _REL_TOL) * best, best_theta


def hinfnorm(
    sys: control.StateSpace,
    *,
    discrete_method: Literal["symplectic", "bilinear"] = "symplectic",
) -> HinfNorm:
    """H∞ norm ``‖G‖∞ = sup_ω σ̄(G(jω))`` and the peak frequency.

    Continuous and discrete systems; an unstable system (a pole with ``Re s ≥ 0``, or
    ``|z| ≥ 1``) has norm ``inf``.

    Parameters
    ----------
    sys : control.StateSpace
    discrete_method : {"symplectic", "bilinear"}
        Discrete systems only: the level-set iteration on the discrete pencil, or on the
        bilinear image (module doc).

    Returns
    -------
    HinfNorm
        ``(norm, peak_frequency_rad_s)``, relative accuracy 1e-9.

    Examples
    --------
    >>> import control
    >>> G = control.ss(control.tf([1.0], [1.0, 0.2, 1.0]))  # resonance ζ = 0.1
    >>> round(hinfnorm(G).norm, 6)
    5.025189
    """
    A, B, C, D = _matrices(sys)
    dt = sample_time(sys)
    if A.size and not is_stable(sys):
        return HinfNorm(np.inf, np.nan)
    if discrete_method not in ("symplectic", "bilinear"):
        raise ValueError(
            f"discrete_method: expected 'symplectic' or 'bilinear'; got {discrete_method!r}"
        )
    if dt > 0 and A.size and discrete_method == "symplectic":
        value, theta = _discrete_hinf(A, B, C, D)
        return HinfNorm(value, float(theta / dt))
    if dt > 0 and A.size:
        Ac, Bc, Cc, Dc = _bilinear_to_continuous(A, B, C, D)
        value, w_c = _continuous_hinf(Ac, Bc, Cc, Dc)
        theta = 2.0 * np.arctan(w_c) if np.isfinite(w_c) else np.pi
        return HinfNorm(value, float(theta / dt))
    if not A.size:
        return HinfNorm(float(np.linalg.svd(D, compute_uv=False)[0]) if D.size else 0.0, 0.0)
    value, w = _continuous_hinf(A, B, C, D)
    return HinfNorm(value, w)


def h2norm(sys: control.StateSpace) -> float:
    """H2 norm ``‖G‖₂ = (trace(C W_c Cᵀ) [+ trace(D Dᵀ) discrete])^{1/2}``.

    ``W_c`` solves ``A W + W Aᵀ + B Bᵀ = 0`` (continuous) or ``A W Aᵀ − W + B Bᵀ = 0``.
    Unstable systems, and continuous ones with ``D ≠ 0``, have norm ``inf``.

    Examples
    --------
    >>> import control
    >>> round(h2norm(control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])), 12)  # 1/sqrt(2)
    0.707106781187
    """
    A, B, C, D = _matrices(sys)
    dt = sample_time(sys)
    if A.size and not is_stable(sys):
        return np.inf
    if dt > 0:
        W = scipy.linalg.solve_discrete_lyapunov(A, B @ B.T) if A.size else np.zeros((0, 0))
        return float(np.sqrt(max(np.trace(C @ W @ C.T) + np.trace(D @ D.T), 0.0)))
    if np.any(D != 0):
        return np.inf
    if not A.size:
        return 0.0
    W = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    return float(np.sqrt(max(np.trace(C @ W @ C.T), 0.0)))
