"""Numba kernels of the explicit-MPC point location (imported only if numba is).

This module imports numba at import time: import it through
:func:`mpc.point_location.kernels`, which falls back to NumPy when numba is missing.

The table layout (built by :class:`mpc.point_location.RegionTable`):

- ``halfspaces``, shape (m, n_θ + 1): row ``j`` is ``[a_j, b_j + tol]``; region ``i`` owns rows
  ``starts[i] : starts[i + 1]`` and contains ``θ`` when ``a_j θ ≤ b_j + tol`` on all of them.
- ``gains``, shape (n_regions, n_u, n_θ + 1): ``[K_i, k_i]``, the law ``u = K_i θ + k_i``.
- ``adjacency``, ``adjacency_starts`` (CSR): the neighbours of region ``i`` are
  ``adjacency[adjacency_starts[i] : adjacency_starts[i + 1]]``, searched right after the hint.
- ``grid_f = [origin, inv_cell]`` (2 n_θ floats) and ``grid_i = [g, cell_starts, cell_regions]``
  (:class:`mpc.region_grid.RegionGrid`), both empty without a grid: the regions searched when
  the hint and its neighbours fail; outside the grid no region holds θ.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _inside(halfspaces: np.ndarray, first: int, last: int, theta: np.ndarray) -> bool:
    n = theta.size
    for j in range(first, last):
        acc = -halfspaces[j, n]
        for i in range(n):
            acc += halfspaces[j, i] * theta[i]
        # One violated row is enough (most regions are rejected on the first); written as
        # "not <=" so that a NaN θ lies in no region, as in the NumPy search.
        if not acc <= 0.0:
            return False
    return True


@numba.njit(cache=True, nogil=True, error_model="numpy")
def locate(
    halfspaces: np.ndarray,
    starts: np.ndarray,
    adjacency: np.ndarray,
    adjacency_starts: np.ndarray,
    grid_f: np.ndarray,
    grid_i: np.ndarray,
    theta: np.ndarray,
    hint: int,
) -> int:
    """The region containing ``theta``: ``hint``, its neighbours, then the grid cell's regions
    (or all regions without a grid) in order; −1 if none."""
    n_regions = starts.size - 1
    if 0 <= hint < n_regions:
        if _inside(halfspaces, starts[hint], starts[hint + 1], theta):
            return hint
        if adjacency_starts.size == n_regions + 1:
            for j in range(adjacency_starts[hint], adjacency_starts[hint + 1]):
                r = adjacency[j]
                if _inside(halfspaces, starts[r], starts[r + 1], theta):
                    return r
    n = theta.size
    if grid_f.size == 2 * n:
        g = grid_i[0]
        flat = 0
        stride = 1
        for d in range(n):
            rel = (theta[d] - grid_f[d]) * grid_f[n + d]
            if not (0.0 <= rel <= g):
                return -1  # outside every region's bounding box
            c = min(int(rel), g - 1)
            flat += c * stride
            stride *= g
        n_cells = stride
        first = grid_i[1 + flat]
        last = grid_i[2 + flat]
        offset = n_cells + 2
        for j in range(first, last):
            r = grid_i[offset + j]
            if r != hint and _inside(halfspaces, starts[r], starts[r + 1], theta):
                return r
        return -1
    for r in range(n_regions):
        if r != hint and _inside(halfspaces, starts[r], starts[r + 1], theta):
            return r
    return -1


@numba.njit(cache=True, nogil=True, error_model="numpy")
def evaluate(
    halfspaces: np.ndarray,
    starts: np.ndarray,
    adjacency: np.ndarray,
    adjacency_starts: np.ndarray,
    grid_f: np.ndarray,
    grid_i: np.ndarray,
    gains: np.ndarray,
    x: np.ndarray,
    u_prev: np.ndarray,
    reference: np.ndarray,
    theta: np.ndarray,
    u_out: np.ndarray,
    hint: int,
) -> int:
    """Assemble ``θ = (x, u_prev, r)`` in ``theta``, locate it, write ``u`` into ``u_out``.

    ``u_prev`` and ``reference`` may be empty (not part of θ). Returns the region index, −1
    outside every region (``u_out`` untouched) or −2 if ``θ`` is not finite.
    """
    n_x, n_p, n_r = x.size, u_prev.size, reference.size
    for i in range(n_x):
        theta[i] = x[i]
    for i in range(n_p):
        theta[n_x + i] = u_prev[i]
    for i in range(n_r):
        theta[n_x + n_p + i] = reference[i]
    n = theta.size
    for i in range(n):
        if not np.isfinite(theta[i]):
            return -2
    r = locate(halfspaces, starts, adjacency, adjacency_starts, grid_f, grid_i, theta, hint)
    if r >= 0:
        for j in range(u_out.size):
            acc = gains[r, j, n]
            for i in range(n):
                acc += gains[r, j, i] * theta[i]
            u_out[j] = acc
    return r
