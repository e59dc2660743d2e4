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
on ``X, Y``, at a level backed off slightly from the optimum.  That solve takes the plant, the
level and the bound as cvxpy parameters (DPP, :class:`PlantParameters`), so it is compiled once
per :class:`RebuildShape`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import cvxpy as cp
import numpy as np

from lmi_design import _algebra as alg
from lmi_design.partition import PlantPartition
from lmi_design.regions import LMIRegion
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


class PlantParameters:
    """The blocks of a plant as ``cp.Parameter`` objects (``D22`` excluded), for DPP problems.

    Products of two plant blocks around a variable (``B2 D̂ C2`` and the like) are not DPP as
    written; they enter through Kronecker operators on ``vec(D̂)``
    (``vec(B2 D̂ C2) = (C2ᵀ ⊗ B2) vec(D̂)``), themselves parameters: :meth:`sandwich`.
    (Auxiliary variables ``D̂ C2`` with equality constraints were tried first: Clarabel failed
    on COMPleib DIS1 where the plain form solves.)
    """

    _SANDWICHES = (("B2", "C2"), ("B2", "D21"), ("D12", "C2"), ("D12", "D21"))

    def __init__(self, n: int, m1: int, m2: int, p1: int, p2: int) -> None:
        shapes = {
            "A": (n, n), "B1": (n, m1), "B2": (n, m2), "C1": (p1, n), "C2": (p2, n),
            "D11": (p1, m1), "D12": (p1, m2), "D21": (p2, m1),
        }  # fmt: skip
        self.params = {k: cp.Parameter(shape, name=k) for k, shape in shapes.items()}
        self.kron = {
            (left, right): cp.Parameter(
                (shapes[left][0] * shapes[right][1], m2 * p2), name=f"kron_{left}_{right}"
            )
            for left, right in self._SANDWICHES
        }

    def __getattr__(self, name: str) -> cp.Parameter:
        try:
            return self.__dict__["params"][name]
        except KeyError as exc:
            raise AttributeError(name) from exc

    def sandwich(self, left: str, Dh: cp.Variable, right: str) -> Any:
        """``left · D̂ · right`` as a DPP expression."""
        rows, cols = self.params[left].shape[0], self.params[right].shape[1]
        return cp.reshape(self.kron[(left, right)] @ cp.vec(Dh, order="F"), (rows, cols), order="F")

    def assign(self, b: PlantPartition) -> None:
        """Set every parameter to the block of ``b`` of the same name."""
        for name, param in self.params.items():
            alg.set_parameter(param, getattr(b, name))
        for (left, right), param in self.kron.items():
            L = np.asarray(getattr(b, left), dtype=float)
            R = np.asarray(getattr(b, right), dtype=float)
            alg.set_parameter(param, np.kron(R.T, L))


@dataclass(frozen=True)
class RebuildShape:
    """What fixes the structure of a rebuild problem (its cache key, with the solver).

    Attributes
    ----------
    n, m1, m2, p1, p2 : int
        Sizes of the plant.
    discrete : bool
    region : LMIRegion, optional
        Closed-loop pole region imposed with the H∞ LMI (same Lyapunov matrix, Chilali &
        Gahinet 1996); compared through ``region_key``.
    region_key : tuple, optional
        Hashable form of ``region`` (its matrices' bytes).
    """

    n: int
    m1: int
    m2: int
    p1: int
    p2: int
    discrete: bool
    region: LMIRegion | None = field(default=None, compare=False, repr=False)
    region_key: tuple | None = None

    @classmethod
    def of(cls, b: PlantPartition, region: LMIRegion | None = None) -> RebuildShape:
        """The shape of plant ``b`` (with an optional pole region)."""
        key = None
        if region is not None:
            key = (region.L.shape, region.L.tobytes(), region.M.tobytes())
        return cls(b.n, b.m1, b.m2, b.p1, b.p2, b.is_discrete, region, key)


@dataclass(frozen=True)
class RebuildProblem:
    """The conditioning-aware H∞ solve at a fixed level, compiled once per :class:`RebuildShape`.

    Attributes
    ----------
    problem : cvxpy.Problem
        ``maximise t`` s.t. the H∞ LMI at ``gamma``, ``[[X, I], [I, Y]] ⪰ t I``,
        ``X, Y ⪯ bound·I``; DPP in the plant, ``gamma`` and ``bound``.
    variables : LinearisedVariables
    margin : cvxpy.Variable
        The coupling margin ``t``.
    gamma : cvxpy.Parameter
        The level (a parameter, so widening the back-off only re-solves).
    bound : cvxpy.Parameter
        The bound on ``X, Y`` (dimensionless, scaled plant).
    plant : PlantParameters
        Set with :meth:`assign`.
    shape : RebuildShape
    """

    problem: cp.Problem
    variables: LinearisedVariables
    margin: cp.Variable
    gamma: cp.Parameter
    bound: cp.Parameter
    plant: PlantParameters
    shape: RebuildShape

    def solution(self, b: PlantPartition) -> dict[str, np.ndarray]:
        """Solved ``X, Y, Â, B̂, Ĉ, D̂`` for plant ``b`` (the one assigned); without a pole
        region ``Â`` is not a variable of the problem but :func:`explicit_Ah` (continuous) or
        :func:`explicit_Ah_discrete` of the others."""
        if self.shape.region is None:
            values = {
                k: np.asarray(getattr(self.variables, k).value, dtype=float)
                for k in _NAMES
                if k != "Ah"
            }
            gamma = float(alg.value(self.gamma))
            complete = explicit_Ah_discrete if self.shape.discrete else explicit_Ah
            values["Ah"] = complete(b, values, gamma)
            return values
        return self.variables.values()

    def assign(self, b: PlantPartition, *, bound: float) -> None:
        """Set the plant ``b`` (of this problem's shape) and the bound on ``X, Y``."""
        got = RebuildShape.of(b, self.shape.region)
        if got != self.shape:
            raise ValueError(f"b: expected a plant of shape {self.shape}; got {got}")
        if not (np.isfinite(bound) and bound > 0):
            raise ValueError(f"bound: expected a finite bound > 0; got {bound!r}")
        self.plant.assign(b)
        self.bound.value = float(bound)


def _dpp_blocks(pp: PlantParameters, v: LinearisedVariables) -> tuple:
    """:func:`closed_loop_blocks` written with DPP products (see :class:`PlantParameters`)."""
    n = v.X.shape[0]
    I = np.eye(n)
    P = cp.bmat([[v.X, I], [I, v.Y]])
    A = cp.bmat(
        [
            [pp.A @ v.X + pp.B2 @ v.Ch, pp.A + pp.sandwich("B2", v.Dh, "C2")],
            [v.Ah, v.Y @ pp.A + v.Bh @ pp.C2],
        ]
    )
    B = cp.vstack([pp.B1 + pp.sandwich("B2", v.Dh, "D21"), v.Y @ pp.B1 + v.Bh @ pp.D21])
    C = cp.hstack([pp.C1 @ v.X + pp.D12 @ v.Ch, pp.C1 + pp.sandwich("D12", v.Dh, "C2")])
    D = pp.D11 + pp.sandwich("D12", v.Dh, "D21")
    return P, A, B, C, D


def _split_lmis(pp: PlantParameters, v: LinearisedVariables, gamma: cp.Parameter) -> list:
    """The continuous-time transformed LMI with ``Â`` eliminated: two LMIs sharing ``D̂``.

    Ordering the blocks of :func:`hinf_matrix` as (X-states, Y-states, ``w``/``z``), ``Â``
    enters only the (2, 1) block, as ``Â + N₂₁`` with ``N₂₁ = (A + B2 D̂ C2)ᵀ``.  With
    ``Â = M₂₃ M₃₃⁻¹ M₁₃ᵀ − N₂₁`` (:func:`explicit_Ah`) the Schur complement with respect to
    the ``w``/``z`` block is block diagonal, so ``M ≺ 0`` holds iff
    ``[[M₁₁, M₁₃], [M₁₃ᵀ, M₃₃]] ≺ 0`` and ``[[M₂₂, M₂₃], [M₂₃ᵀ, M₃₃]] ≺ 0`` — exact, not
    conservative, and two cones of ``n + m1 + p1`` instead of one of ``2n + m1 + p1``, without
    the ``n²`` entries of ``Â`` (measured: 2–3× faster rebuild solves at order 10).
    """
    m1, p1 = pp.B1.shape[1], pp.C1.shape[0]
    Iw, Iz = np.eye(m1), np.eye(p1)
    AX = pp.A @ v.X + pp.B2 @ v.Ch
    YA = v.Y @ pp.A + v.Bh @ pp.C2
    B_x = pp.B1 + pp.sandwich("B2", v.Dh, "D21")
    B_y = v.Y @ pp.B1 + v.Bh @ pp.D21
    C_x = pp.C1 @ v.X + pp.D12 @ v.Ch
    C_y = pp.C1 + pp.sandwich("D12", v.Dh, "C2")
    D = pp.D11 + pp.sandwich("D12", v.Dh, "D21")
    out = []
    for M11, Bk, Ck in ((AX + AX.T, B_x, C_x), (YA + YA.T, B_y, C_y)):
        M = cp.bmat([[M11, Bk, Ck.T], [Bk.T, -gamma * Iw, D.T], [Ck, D, -gamma * Iz]])
        out.append(alg.sym(M))
    return out


def explicit_Ah(b: PlantPartition, values: dict[str, np.ndarray], gamma: float) -> np.ndarray:
    """``Â = M₂₃ M₃₃⁻¹ M₁₃ᵀ − (A + B2 D̂ C2)ᵀ`` (continuous time; see :func:`_split_lmis`)."""
    X, Y, Bh, Ch, Dh = (values[k] for k in ("X", "Y", "Bh", "Ch", "Dh"))
    D = b.D11 + b.D12 @ Dh @ b.D21
    M13 = np.hstack([b.B1 + b.B2 @ Dh @ b.D21, (b.C1 @ X + b.D12 @ Ch).T])
    M23 = np.hstack([Y @ b.B1 + Bh @ b.D21, (b.C1 + b.D12 @ Dh @ b.C2).T])
    M33 = np.block([[-gamma * np.eye(b.m1), D.T], [D, -gamma * np.eye(b.p1)]])
    return M23 @ np.linalg.solve(M33, M13.T) - (b.A + b.B2 @ Dh @ b.C2).T


def _split_discrete_lmis(pp: PlantParameters, v: LinearisedVariables, gamma: cp.Parameter) -> list:
    """The discrete-time transformed LMI with ``Â`` eliminated: two LMIs of ``3n + m1 + p1``.

    In ``M = [[𝐏, 𝐀, 𝐁, 0], [𝐀ᵀ, 𝐏, 0, 𝐂ᵀ], [𝐁ᵀ, 0, γI, 𝐃ᵀ], [0, 𝐂, 𝐃, γI]] ≻ 0`` (block
    rows ``a1, a2`` of the first ``𝐏``, ``b1, b2`` of the second, then ``w``, ``z``) ``Â`` is the
    whole ``(a2, b1)`` block, so by the projection lemma some ``Â`` makes ``M ≻ 0`` iff ``M``
    without the rows and columns ``a2`` and ``M`` without ``b1`` are both ``≻ 0`` (exact);
    :func:`explicit_Ah_discrete` is the central completion.  Two cones of ``3n + m1 + p1``
    instead of one of ``4n + m1 + p1`` and no ``n²`` entries of ``Â``: the interior-point cost
    is dominated by the dense cone blocks (``~d⁶/24`` flops per iteration for a ``d × d``
    cone), measured 2–3× faster rebuild solves at order 10.  Returned in the ``≺ 0`` sign of
    :func:`hinf_matrix`.
    """
    n = v.X.shape[0]
    m1, p1 = pp.B1.shape[1], pp.C1.shape[0]
    I, Iw, Iz = np.eye(n), np.eye(m1), np.eye(p1)
    Z = np.zeros
    A11 = pp.A @ v.X + pp.B2 @ v.Ch
    A12 = pp.A + pp.sandwich("B2", v.Dh, "C2")
    A22 = v.Y @ pp.A + v.Bh @ pp.C2
    B_x = pp.B1 + pp.sandwich("B2", v.Dh, "D21")
    B_y = v.Y @ pp.B1 + v.Bh @ pp.D21
    C_x = pp.C1 @ v.X + pp.D12 @ v.Ch
    C_y = pp.C1 + pp.sandwich("D12", v.Dh, "C2")
    D = pp.D11 + pp.sandwich("D12", v.Dh, "D21")
    without_a2 = cp.bmat(
        [
            [v.X, A11, A12, B_x, Z((n, p1))],
            [A11.T, v.X, I, Z((n, m1)), C_x.T],
            [A12.T, I, v.Y, Z((n, m1)), C_y.T],
            [B_x.T, Z((m1, n)), Z((m1, n)), gamma * Iw, D.T],
            [Z((p1, n)), C_x, C_y, D, gamma * Iz],
        ]
    )
    without_b1 = cp.bmat(
        [
            [v.X, I, A12, B_x, Z((n, p1))],
            [I, v.Y, A22, B_y, Z((n, p1))],
            [A12.T, A22.T, v.Y, Z((n, m1)), C_y.T],
            [B_x.T, B_y.T, Z((m1, n)), gamma * Iw, D.T],
            [Z((p1, n)), Z((p1, n)), C_y, D, gamma * Iz],
        ]
    )
    return [alg.sym(-without_a2), alg.sym(-without_b1)]


def explicit_Ah_discrete(
    b: PlantPartition, values: dict[str, np.ndarray], gamma: float
) -> np.ndarray:
    """``Â = M_{a2,m} M_{m,m}⁻¹ M_{m,b1}`` (``m``: the blocks ``a1, b2, w, z``), the central
    completion of the discrete transformed LMI (see :func:`_split_discrete_lmis`): with it the
    Schur complement of ``M`` on ``m`` is block diagonal, so ``M ≻ 0`` whenever the two
    eliminated LMIs hold."""
    n = b.n
    M = -hinf_matrix(b, {**values, "Ah": np.zeros((n, n))}, gamma)
    a2 = np.arange(n, 2 * n)
    b1 = np.arange(2 * n, 3 * n)
    mid = np.r_[np.arange(n), np.arange(3 * n, M.shape[0])]
    return M[np.ix_(a2, mid)] @ np.linalg.solve(M[np.ix_(mid, mid)], M[np.ix_(mid, b1)])


def build_rebuild_problem(
    b: PlantPartition | RebuildShape, *, bound: float | None = None, strictness: float = STRICTNESS
) -> RebuildProblem:
    """Build the fixed-level H∞ solve whose solution is well conditioned for reconstruction.

    Parameters
    ----------
    b : PlantPartition or RebuildShape
        Scaled plant (``D22`` is ignored; it is handled by a loop shift after reconstruction),
        assigned at once with ``bound``; or only a shape (call :meth:`RebuildProblem.assign`);
        a shape with a ``region`` adds the pole-region LMI ``L ⊗ 𝐏 + M ⊗ 𝐀 + Mᵀ ⊗ 𝐀ᵀ ≺ 0``
        (then ``Â`` stays a variable).
    bound : float, optional
        ``X, Y ⪯ bound·I`` (dimensionless, scaled plant); required with a plant.
    strictness : float
        ``ε`` of the strict LMI.
    """
    shape = b if isinstance(b, RebuildShape) else RebuildShape.of(b)
    n, m1, m2, p1, p2 = shape.n, shape.m1, shape.m2, shape.p1, shape.p2
    v = LinearisedVariables.create(n, m2, p2)
    pp = PlantParameters(n, m1, m2, p1, p2)
    gamma = cp.Parameter(pos=True, name="gamma")
    bound_param = cp.Parameter(pos=True, name="bound")
    t = cp.Variable(name="t")
    n2, Iw, Iz = 2 * n, np.eye(m1), np.eye(p1)
    if shape.region is None:
        split = _split_discrete_lmis if shape.discrete else _split_lmis
        lmis = split(pp, v, gamma)
        P = cp.bmat([[v.X, np.eye(n)], [np.eye(n), v.Y]])
        hats = [v.Bh, v.Ch, v.Dh]
    else:
        P, A, B, C, D = _dpp_blocks(pp, v)
        if not shape.discrete:
            M = cp.bmat([[A + A.T, B, C.T], [B.T, -gamma * Iw, D.T], [C, D, -gamma * Iz]])
        else:
            Z = np.zeros
            M = -cp.bmat(
                [
                    [P, A, B, Z((n2, p1))],
                    [A.T, P, Z((n2, m1)), C.T],
                    [B.T, Z((m1, n2)), gamma * Iw, D.T],
                    [Z((p1, n2)), C, D, gamma * Iz],
                ]
            )
        lmis = [alg.sym(M)]
        if shape.region is not None:
            lmis.append(shape.region.lmi(P, A))
        hats = [v.Ah, v.Bh, v.Ch, v.Dh]
    constraints = [
        *(M << -strictness * np.eye(M.shape[0]) for M in lmis),
        P >> t * np.eye(2 * n),
        v.X << bound_param * np.eye(n),
        v.Y << bound_param * np.eye(n),
    ]
    # A tiny penalty on the controller variables keeps the problem (and its dual) bounded: they
    # are otherwise free in directions the LMI does not see, which stalls interior-point codes.
    size = cp.norm(cp.hstack([cp.vec(h, order="F") for h in hats]))
    objective = cp.Maximize(t - _HAT_PENALTY * size)
    problem = RebuildProblem(
        cp.Problem(objective, constraints), v, t, gamma, bound_param, pp, shape
    )
    if isinstance(b, PlantPartition):
        if bound is None:
            raise ValueError("bound: expected a finite bound > 0 with a plant; got None")
        problem.assign(b, bound=bound)
    return problem


_HAT_PENALTY = 1e-7
"""Weight of ``‖(Â, B̂, Ĉ, D̂)‖_F`` against the coupling margin (dimensionless, scaled plant).

It must stay small beside the margin it competes with: at a back-off of 3e-4 the margin is
~1e-4 and ``‖(B̂, Ĉ, D̂)‖`` reaches ~1e3 in the balanced coordinates, so the former 1e-6 traded
the whole margin for smaller controller variables (``random_plant(10, 1000)`` and
``random_plant(8, 801)``: no positive margin, a second rebuild at 4× the back-off, a certified
level 1.3e-3 above the optimum instead of 4e-4).  It must not vanish either: the term keeps the
problem bounded, and at 1e-8 the controller variables grew until the strict LMIs were resolved
only to the solver's tolerance (SGC Example 7: the full transformed LMI came out +2e-5)."""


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
