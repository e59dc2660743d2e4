"""Checks applied where arrays enter the package: shapes, finiteness, models.

Private to :mod:`mpc`; each function raises an :class:`mpc.errors.MPCError` subclass that names
the argument, the expected shape and what was received.
"""

from __future__ import annotations

from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from mpc.errors import DimensionMismatch, InvalidParameter, NonFiniteInput, NotDiscreteTime

FloatArray = NDArray[np.float64]


def shape_of(value: Any) -> tuple[int, ...]:
    """``np.shape(value)`` for any input (used in error messages)."""
    return tuple(np.shape(value))


def as_vector(value: object, n: int, argument: str, *, allow_inf: bool = False) -> FloatArray:
    """Return ``value`` as a float vector of length ``n``; a scalar is broadcast.

    Raises
    ------
    DimensionMismatch
        If ``value`` is neither a scalar nor of length ``n``.
    NonFiniteInput
        If an entry is NaN (or infinite, unless ``allow_inf``).
    """
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    arr = arr.reshape(-1) if arr.size == n else arr
    if arr.shape != (n,):
        raise DimensionMismatch(argument, (n,), shape_of(value))
    bad = np.isnan(arr) if allow_inf else ~np.isfinite(arr)
    if np.any(bad):
        raise NonFiniteInput(argument, arr)
    return arr.copy()


def as_matrix(value: object, shape: tuple[int, int], argument: str) -> FloatArray:
    """Return ``value`` as a finite float matrix of ``shape``.

    A scalar or a vector of length ``shape[0]`` is accepted for a square ``shape`` and gives
    ``value·I`` or ``diag(value)``.
    """
    arr = np.asarray(value, dtype=float)
    if shape[0] == shape[1] and arr.ndim == 0:
        arr = float(arr) * np.eye(shape[0])
    elif shape[0] == shape[1] and arr.ndim == 1 and arr.shape == (shape[0],):
        arr = np.diag(arr)
    if arr.shape != shape:
        raise DimensionMismatch(argument, shape, shape_of(value))
    if not np.all(np.isfinite(arr)):
        raise NonFiniteInput(argument, arr)
    return arr.copy()


def symmetric_psd(value: object, n: int, argument: str, *, definite: bool) -> FloatArray:
    """Return a symmetric positive (semi)definite ``n × n`` weight matrix.

    Raises
    ------
    InvalidParameter
        If the matrix is not symmetric or has an eigenvalue below zero (or ≤ 0 if ``definite``).
    """
    M = as_matrix(value, (n, n), argument)
    if not np.allclose(M, M.T, atol=1e-12 * max(1.0, float(np.abs(M).max(initial=0.0)))):
        raise InvalidParameter(argument, "a symmetric matrix", M.tolist())
    M = 0.5 * (M + M.T)
    eig = np.linalg.eigvalsh(M) if n else np.ones(1)
    lam_min = float(eig.min())
    # Rounding leaves ~1e-16·‖M‖ negative eigenvalues on exactly singular PSD matrices.
    round_off = 1e-12 * max(1.0, float(np.abs(eig).max()))
    if lam_min < -round_off or (definite and lam_min <= round_off):
        kind = "positive definite" if definite else "positive semidefinite"
        op = ">" if definite else ">="
        raise InvalidParameter(
            argument,
            f"{kind} (every eigenvalue {op} 0; this one's smallest is {lam_min:.3g})",
            M.tolist(),
        )
    return M


def discrete_model(
    sys: object, argument: str = "model"
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, float]:
    """Return ``(A, B, C, D, dt)`` of a discrete-time ``control.StateSpace``.

    Raises
    ------
    TypeError
        If ``sys`` is not a ``control.StateSpace``.
    NotDiscreteTime
        If ``sys.dt`` is 0 / None / True (continuous or unspecified sample time).
    NonFiniteInput
        If a matrix has non-finite entries.
    """
    if not isinstance(sys, control.StateSpace):
        raise TypeError(f"{argument} must be a control.StateSpace; got {type(sys).__name__}")
    dt = sys.dt
    if dt is None or dt is True or isinstance(dt, bool) or float(dt) <= 0.0:
        raise NotDiscreteTime(argument, dt)
    mats = []
    for name in ("A", "B", "C", "D"):
        M = np.atleast_2d(np.asarray(getattr(sys, name), dtype=float))
        if not np.all(np.isfinite(M)):
            raise NonFiniteInput(f"{argument}.{name}", M)
        mats.append(M)
    A, B, C, D = mats
    return A, B, C, D, float(dt)
