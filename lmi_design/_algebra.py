"""Block-matrix helpers that work on numpy arrays and cvxpy expressions alike.

The LMI formulas are written once; evaluated on numpy arrays they give the certificate
matrices, on cvxpy expressions they give the constraints. :func:`loop_shift` is the
``D22`` loop closed around a controller designed for ``D22 = 0`` (LMI, Riccati and H2 alike).
"""

from __future__ import annotations

from typing import Any

import control
import cvxpy as cp
import numpy as np


def set_parameter(param: cp.Parameter, value: Any) -> None:
    """``param.value = value`` for a parameter without sign or structure attributes, minus
    cvxpy's projection check (~0.1 ms a call, ~40 calls a warm H∞ design: 3.5 ms of S&P 2.11's
    ~50 ms).  The shape is checked; finiteness is the caller's (the plant data are validated on
    entry).

    Raises
    ------
    ValueError
        ``value`` does not have the parameter's shape, or the parameter has attributes (their
        check cannot be skipped).
    """
    array = np.asarray(value, dtype=float)
    if array.shape != param.shape:
        raise ValueError(f"{param.name()}: expected shape {param.shape}; got {array.shape}")
    if any(param.attributes.values()):
        raise ValueError(f"{param.name()}: has attributes; assign through .value")
    param.save_value(array)


def is_expression(value: object) -> bool:
    """True for a cvxpy expression (variable, parameter or affine combination)."""
    return isinstance(value, cp.Expression)


def bmat(rows: list[list[Any]]) -> Any:
    """Assemble a block matrix with ``cp.bmat`` if any block is a cvxpy expression."""
    if any(is_expression(block) for row in rows for block in row):
        return cp.bmat(rows)
    return np.block([[np.asarray(block, dtype=float) for block in row] for row in rows])


def vstack(blocks: list[Any]) -> Any:
    """Stack vertically with ``cp.vstack`` if any block is a cvxpy expression."""
    if any(is_expression(block) for block in blocks):
        return cp.vstack(blocks)
    return np.vstack([np.asarray(block, dtype=float) for block in blocks])


def sym(M: Any) -> Any:
    """Symmetric part ``(M + Mᵀ)/2`` (exact symmetry for cvxpy's PSD constraints)."""
    return (M + M.T) / 2


def shape_of(value: Any) -> tuple[int, int]:
    """Shape of a 2-D array or expression."""
    shape = value.shape
    if len(shape) != 2:
        raise ValueError(f"expected a 2-D matrix; got shape {shape}")
    return int(shape[0]), int(shape[1])


def null_basis(M: np.ndarray, *, rtol: float = 1e-10) -> np.ndarray:
    """Orthonormal basis of the right null space of ``M`` (columns), shape (ncols, k).

    Rank is decided by singular values above ``rtol · σ_max`` (``σ_max ≥ 1`` floor so an
    all-zero matrix has a full null space).
    """
    M = np.asarray(M, dtype=float)
    ncols = M.shape[1]
    if M.size == 0:
        return np.eye(ncols)
    _, s, vh = np.linalg.svd(M)
    scale = max(float(s[0]) if s.size else 0.0, 1.0)
    rank = int(np.sum(s > rtol * scale))
    return vh[rank:].T.copy()


def value(expr: Any) -> np.ndarray:
    """Numeric value of a solved cvxpy expression as a float array (``nan`` if unsolved)."""
    v = expr.value
    if v is None:
        return np.full(expr.shape, np.nan)
    return np.asarray(v, dtype=float)


def loop_shift(K: control.StateSpace, D22: np.ndarray) -> control.StateSpace:
    """Controller for the plant with ``D22``: ``u = K̃ (y − D22 u)``, i.e. ``K̃(I + D22K̃)⁻¹``.

    Parameters
    ----------
    K : control.StateSpace
        Controller ``K̃`` designed for the plant with ``D22 = 0`` (``m2`` outputs, ``p2`` inputs).
    D22 : ndarray, shape (p2, m2)
        Feedthrough from the controls to the measurements.

    Returns
    -------
    control.StateSpace
        ``K`` itself when ``D22 = 0``, else the feedback ``K̃(I + D22K̃)⁻¹`` (same ``dt``).
    """
    if not np.any(D22):
        return K
    return control.feedback(K, control.ss([], [], [], D22, K.dt), sign=-1)
