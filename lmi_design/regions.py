"""LMI regions for pole placement (Chilali & Gahinet, IEEE TAC 41(3), 1996).

An LMI region is ``𝒟 = {z ∈ ℂ : f(z) = L + M z + Mᵀ z̄ ≺ 0}`` with ``L`` symmetric; all
eigenvalues of ``A_cl`` lie in ``𝒟`` iff some ``X ≻ 0`` satisfies

.. math::

    L ⊗ X + M ⊗ (A_{cl} X) + M^T ⊗ (A_{cl} X)^T ≺ 0 .

With state feedback ``A_cl X = A X + B₂ W`` (``K = W X⁻¹``) this is an LMI in ``(X, W)``
(:mod:`lmi_design.state_feedback`); with output feedback, the congruence of the linearising
change of variables turns it into ``L ⊗ 𝐏 + M ⊗ 𝐀 + Mᵀ ⊗ 𝐀ᵀ ≺ 0``, linear in
``(X, Y, Â, B̂, Ĉ, D̂)`` (:mod:`lmi_design.mixed`).  A region is a set of the plane its plant
lives in: ``s`` for continuous plants, ``z`` for discrete ones (``disk(0, r)`` bounds the
spectral radius).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cvxpy as cp
import numpy as np

from lmi_design.errors import RegionError


@dataclass(frozen=True)
class LMIRegion:
    """``{z : L + M z + Mᵀ z̄ ≺ 0}``.

    Attributes
    ----------
    L : ndarray, shape (r, r), symmetric
    M : ndarray, shape (r, r)
    name : str
        Human-readable description.
    """

    L: np.ndarray
    M: np.ndarray
    name: str

    def characteristic(self, z: complex) -> np.ndarray:
        """Hermitian ``f(z) = L + M z + Mᵀ z̄``."""
        return self.L + self.M * z + self.M.T * np.conj(z)

    def contains(self, z: complex) -> bool:
        """True when ``f(z) ≺ 0``."""
        return bool(np.linalg.eigvalsh(self.characteristic(z)).max() < 0)

    def lmi(self, X: Any, AX: Any) -> Any:
        """``L ⊗ X + M ⊗ AX + Mᵀ ⊗ AXᵀ`` (cvxpy), required ``≺ 0``."""
        expr = cp.kron(self.L, X) + cp.kron(self.M, AX) + cp.kron(self.M.T, AX.T)
        return (expr + expr.T) / 2


def half_plane(alpha: float) -> LMIRegion:
    """``Re z < −α``: decay rate at least ``α`` [1/s] (``f = 2α + z + z̄``)."""
    if not np.isfinite(alpha):
        raise RegionError("alpha", "a finite decay rate [1/s]", alpha)
    return LMIRegion(np.array([[2.0 * alpha]]), np.array([[1.0]]), f"Re z < {-alpha:g}")


def disk(center: float, radius: float) -> LMIRegion:
    """``|z − c| < r`` for a real centre ``c`` [1/s] and radius ``r`` [1/s].

    ``f(z) = [[−r, z − c], [z̄ − c, −r]]`` ≺ 0 ⇔ ``|z − c| < r``.
    """
    if not (np.isfinite(radius) and radius > 0):
        raise RegionError("radius", "a positive finite radius [1/s]", radius)
    if not np.isfinite(center):
        raise RegionError("center", "a finite real centre [1/s]", center)
    L = np.array([[-radius, -center], [-center, -radius]])
    M = np.array([[0.0, 1.0], [0.0, 0.0]])
    return LMIRegion(L, M, f"|z - {center:g}| < {radius:g}")


def conic_sector(half_angle_rad: float) -> LMIRegion:
    """``|Im z| < −Re z · tan θ``: damping ratio at least ``cos θ`` (``0 < θ < π/2``)."""
    if not (0 < half_angle_rad < np.pi / 2):
        raise RegionError("half_angle_rad", "0 < θ < π/2", half_angle_rad)
    s, c = np.sin(half_angle_rad), np.cos(half_angle_rad)
    M = np.array([[s, c], [-c, s]])
    return LMIRegion(np.zeros((2, 2)), M, f"sector θ = {half_angle_rad:g} rad")
