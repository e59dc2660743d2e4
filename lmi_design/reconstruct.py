"""Full-order output-feedback controller from the linearising change of variables.

Scherer, Gahinet & Chilali (IEEE TAC 42(7), 1997), §IV: with the closed-loop Lyapunov matrix
``𝒳`` partitioned so that ``𝒳⁻¹ = [[X, M], [Mᵀ, ·]]``, ``𝒳 = [[Y, N], [Nᵀ, ·]]``,
``M Nᵀ = I − XY``, the closed-loop LMIs become linear in ``(X, Y, Â, B̂, Ĉ, D̂)`` through

.. math::

    \\mathbf{A} = \\begin{bmatrix} AX + B_2\\hat C & A + B_2\\hat D C_2 \\\\
    \\hat A & YA + \\hat B C_2 \\end{bmatrix},\\
    \\mathbf{B} = \\begin{bmatrix} B_1 + B_2 \\hat D D_{21} \\\\ YB_1 + \\hat B D_{21}
    \\end{bmatrix},\\
    \\mathbf{C} = [C_1X + D_{12}\\hat C,\\ C_1 + D_{12}\\hat D C_2],\\
    \\mathbf{D} = D_{11} + D_{12}\\hat D D_{21},

and the controller (``u = K y``, plant ``D22 = 0``) is recovered by

.. math::

    D_K = \\hat D,\\ C_K = (\\hat C - D_K C_2 X) M^{-T},\\ B_K = N^{-1}(\\hat B - Y B_2 D_K),\\
    A_K = N^{-1}(\\hat A - N B_K C_2 X - Y B_2 C_K M^T - Y(A + B_2 D_K C_2) X) M^{-T}.

The inverses of ``M``, ``N`` are why the conditioning of ``I − XY`` is the real work: the solve
behind this module maximises the coupling margin ``t`` in ``[[X, I], [I, Y]] ⪰ t I`` under a bound
on ``X, Y``, at a level backed off slightly from the optimum.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cvxpy as cp
import numpy as np

from lmi_design import _algebra as alg
from lmi_design.partition import PlantPartition
from lmi_design.solvers import STRICTNESS


@dataclass(frozen=True)
class LinearisedVariables:
    """cvxpy variables of the linearising change of variables.

    Attributes
    ----------
    X, Y : cvxpy.Variable, shape (n, n), symmetric
    Ah : cvxpy.Variable, shape (n, n)
    Bh : cvxpy.Variable, shape (n, p2)
    Ch : cvxpy.Variable, shape (m2, n)
    Dh : cvxpy.Variable, shape (m2, p2)
    """

    X: cp.Variable
    Y: cp.Variable
    Ah: cp.Variable
    Bh: cp.Variable
    Ch: cp.Variable
    Dh: cp.Variable

    @classmethod
    def create(cls, n: int, m2: int, p2: int) -> LinearisedVariables:
        """Fresh variables for a plant with ``n`` states, ``m2`` controls, ``p2`` measurements."""
        return cls(
            cp.Variable((n, n), symmetric=True, name="X"),
            cp.Variable((n, n), symmetric=True, name="Y"),
            cp.Variable((n, n), name="Ah"),
            cp.Variable((n, p2), name="Bh"),
            cp.Variable((m2, n), name="Ch"),
            cp.Variable((m2, p2), name="Dh"),
        )

    def values(self) -> dict[str, np.ndarray]:
        """Numeric values after a solve."""
        return {k: np.asarray(getattr(self, k).value, dtype=float) for k in _NAMES}


_NAMES = ("X", "Y", "Ah", "Bh", "Ch", "Dh")


def closed_loop_blocks(b: PlantPartition, v: Any) -> tuple[Any, Any, Any, Any, Any]:
    """``(𝐏, 𝐀, 𝐁, 𝐂, 𝐃)`` of the transformed closed loop (numpy or cvxpy, by ``v``'s type).

    ``v`` is a :class:`LinearisedVariables` or a dict of numpy arrays with the same names.
    """
    get = (lambda k: v[k]) if isinstance(v, dict) else (lambda k: getattr(v, k))
    X, Y, Ah, Bh, Ch, Dh = (get(k) for k in _NAMES)
    n = b.n
    I = np.eye(n)
    P = alg.bmat([[X, I], [I, Y]])
    A = alg.bmat([[b.A @ X + b.B2 @ Ch, b.A + b.B2 @ Dh @ b.C2], [Ah, Y @ b.A + Bh @ b.C2]])
    B = alg.vstack([b.B1 + b.B2 @ Dh @ b.D21, Y @ b.B1 + Bh @ b.D21])
    C = alg.bmat([[b.C1 @ X + b.D12 @ Ch, b.C1 + b.D12 @ Dh @ b.C2]])
    D = b.D11 + b.D12 @ Dh @ b.D21
    return P, A, B, C, D


def hinf_matrix(b: PlantPartition, v: Any, gamma: Any) -> Any:
    """The transformed bounded-real-lemma matrix, required ``≺ 0`` (sign chosen so).

    Continuous: ``[[𝐀 + 𝐀ᵀ, 𝐁, 𝐂ᵀ], [𝐁ᵀ, −γI, 𝐃ᵀ], [𝐂, 𝐃, −γI]]``.
    Discrete: ``−[[𝐏, 𝐀, 𝐁, 0], [𝐀ᵀ, 𝐏, 0, 𝐂ᵀ], [𝐁ᵀ, 0, γI, 𝐃ᵀ], [0, 𝐂, 𝐃, γI]]``.
    """
    P, A, B, C, D = closed_loop_blocks(b, v)
    n2, m1, p1 = 2 * b.n, b.m1, b.p1
    Iw, Iz = np.eye(m1), np.eye(p1)
    if not b.is_discrete:
        M = alg.bmat([[A + A.T, B, C.T], [B.T, -gamma * Iw, D.T], [C, D, -gamma * Iz]])
    else:
        Z = np.zeros
        M = -alg.bmat(
            [
                [P, A, B, Z((n2, p1))],
                [A.T, P, Z((n2, m1)), C.T],
                [B.T, Z((m1, n2)), gamma * Iw, D.T],
                [Z((p1, n2)), C, D, gamma * Iz],
            ]
        )
    return alg.sym(M)


@dataclass(frozen=True)
class RebuildProblem:
    """The conditioning-aware H∞ solve at a fixed level.

    Attributes
    ----------
    problem : cvxpy.Problem
        ``maximise t`` s.t. the H∞ LMI at ``gamma``, ``[[X, I], [I, Y]] ⪰ t I``,
        ``X, Y ⪯ bound·I``.
    variables : LinearisedVariables
    margin : cvxpy.Variable
        The coupling margin ``t``.
    gamma : cvxpy.Parameter
        The level (a parameter, so widening the back-off only re-solves).
    """

    problem: cp.Problem
    variables: LinearisedVariables
    margin: cp.Variable
    gamma: cp.Parameter


def build_rebuild_problem(
    b: PlantPartition, *, bound: float, strictness: float = STRICTNESS
) -> RebuildProblem:
    """Build the fixed-level H∞ solve whose solution is well conditioned for reconstruction.

    Parameters
    ----------
    b : PlantPartition
        Scaled plant (``D22`` is ignored; it is handled by a loop shift after reconstruction).
    bound : float
        ``X, Y ⪯ bound·I`` (dimensionless, scaled plant).
    strictness : float
        ``ε`` of the strict LMI.
    """
    v = LinearisedVariables.create(b.n, b.m2, b.p2)
    gamma = cp.Parameter(pos=True, name="gamma")
    t = cp.Variable(name="t")
    n = b.n
    M = hinf_matrix(b, v, gamma)
    P = cp.bmat([[v.X, np.eye(n)], [np.eye(n), v.Y]])
    constraints = [
        M << -strictness * np.eye(M.shape[0]),
        P >> t * np.eye(2 * n),
        v.X << bound * np.eye(n),
        v.Y << bound * np.eye(n),
    ]
    # A tiny penalty on the controller variables keeps the problem (and its dual) bounded: they
    # are otherwise free in directions the LMI does not see, which stalls interior-point codes.
    size = cp.norm(
        cp.hstack(
            [
                cp.vec(v.Ah, order="F"),
                cp.vec(v.Bh, order="F"),
                cp.vec(v.Ch, order="F"),
                cp.vec(v.Dh, order="F"),
            ]
        )
    )
    objective = cp.Maximize(t - _HAT_PENALTY * size)
    return RebuildProblem(cp.Problem(objective, constraints), v, t, gamma)


_HAT_PENALTY = 1e-6
"""Weight of ``‖(Â, B̂, Ĉ, D̂)‖_F`` against the coupling margin (dimensionless, scaled plant)."""


@dataclass(frozen=True)
class ControllerMatrices:
    """A reconstructed controller ``ẋ_K = A_K x_K + B_K y``, ``u = C_K x_K + D_K y``.

    Attributes
    ----------
    AK, BK, CK, DK : ndarray
        Shapes (n, n), (n, p2), (m2, n), (m2, p2).
    cond_I_minus_XY : float
        2-norm condition number of ``I − XY`` (the factor the reconstruction inverts).
    """

    AK: np.ndarray
    BK: np.ndarray
    CK: np.ndarray
    DK: np.ndarray
    cond_I_minus_XY: float


def controller_from_variables(
    b: PlantPartition, values: dict[str, np.ndarray]
) -> ControllerMatrices:
    """Recover ``(A_K, B_K, C_K, D_K)`` from solved variables (formulas in the module doc).

    ``M`` and ``N`` are the balanced SVD factors of ``I − XY = U Σ Vᵀ``: ``M = UΣ^{1/2}``,
    ``N = VΣ^{1/2}``, which splits the ill-conditioning evenly between the two inverses.
    """
    X, Y = values["X"], values["Y"]
    Ah, Bh, Ch, Dh = values["Ah"], values["Bh"], values["Ch"], values["Dh"]
    n = b.n
    U, s, Vt = np.linalg.svd(np.eye(n) - X @ Y)
    root = np.sqrt(s)
    M = U * root[None, :]
    N = Vt.T * root[None, :]
    DK = Dh
    # M⁻ᵀ = U Σ^{-1/2} (U orthogonal), N⁻¹ = Σ^{-1/2} Vᵀ.
    M_invT = U / root[None, :]
    N_inv = Vt / root[:, None]
    CK = (Ch - DK @ b.C2 @ X) @ M_invT
    BK = N_inv @ (Bh - Y @ b.B2 @ DK)
    AK = (
        N_inv
        @ (Ah - N @ BK @ b.C2 @ X - Y @ b.B2 @ CK @ M.T - Y @ (b.A + b.B2 @ DK @ b.C2) @ X)
        @ M_invT
    )
    cond = float(s[0] / s[-1]) if s[-1] > 0 else np.inf
    return ControllerMatrices(AK, BK, CK, DK, cond)
