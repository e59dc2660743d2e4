"""A uniform grid over the regions' bounding boxes: the candidates for a cold point location.

When neither the previous region nor its neighbours hold ``θ`` (a jump of the reference, the
first sample, a point outside the feasible set), the search would test every region. The grid
cuts that to the regions whose bounding box meets ``θ``'s cell: each region's box
``[lo_i − tol, hi_i + tol]`` (from 2 n_θ LPs per region, offline) is entered in every cell it
meets, so every region that holds ``θ`` to the tolerance is in ``θ``'s cell list. A ``θ``
outside the union of the boxes lies in no region: the answer is −1 without any test.

Cells: ``g`` per dimension, ``g^n_θ`` in all, ``g`` chosen so that there are about
``4 · n_regions`` cells (at most ``max_cells``); cell ``(c_1, …, c_n)`` has the flat index
``Σ c_d g^(d−1)``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from mpc.errors import RegionTableError
from mpc.validation import FloatArray

_log = logging.getLogger(__name__)


def bounding_boxes(
    A: FloatArray, b: FloatArray, bounds: np.ndarray
) -> tuple[FloatArray, FloatArray]:
    """Tight bounding boxes of the regions ``{A_i θ ≤ b_i}`` (rows ``bounds[i]:bounds[i+1]``).

    Two LPs per dimension and region (DAQP proximal LP; SciPy where DAQP does not end
    optimal). Returns ``lo, hi`` of shape (n_regions, n_θ); ±inf where a region is unbounded
    (an empty region gets lo > hi: it meets no cell).
    """
    import daqp
    import scipy.optimize

    n_regions, n = bounds.size - 1, A.shape[1]
    lo = np.empty((n_regions, n))
    hi = np.empty((n_regions, n))
    H = np.zeros((n, n))
    for i in range(n_regions):
        Ai = np.ascontiguousarray(A[bounds[i] : bounds[i + 1]])
        bi = np.ascontiguousarray(b[bounds[i] : bounds[i + 1]])
        lower = np.full(bi.size, -1e30)
        for d in range(n):
            for sign, out in ((1.0, hi), (-1.0, lo)):
                f = np.zeros(n)
                f[d] = -sign  # minimise −sign·θ_d: the largest (smallest) θ_d
                x, _, flag, _ = daqp.solve(H, f, Ai, bi, lower, eps_prox=1e-2)
                if flag == 1:
                    out[i, d] = float(np.asarray(x)[d])
                    continue
                res = scipy.optimize.linprog(
                    f, A_ub=Ai, b_ub=bi, bounds=[(None, None)] * n, method="highs"
                )
                if res.status == 0:
                    out[i, d] = float(res.x[d])
                elif res.status == 3:  # unbounded
                    out[i, d] = sign * np.inf
                else:  # infeasible: an empty region
                    out[i, d] = -sign * np.inf
    return lo, hi


@dataclass(frozen=True)
class RegionGrid:
    """Cell lists of a region table (see the module docstring).

    Attributes
    ----------
    origin : ndarray, shape (n_θ,)
        Lower corner of the grid [θ units].
    inv_cell : ndarray, shape (n_θ,)
        Inverse cell size per dimension [1/θ units].
    cells_per_dim : int
    cell_starts : ndarray of int, shape (g^n_θ + 1,)
    cell_regions : ndarray of int
        Region indices, cell after cell, sorted within a cell.
    """

    origin: FloatArray
    inv_cell: FloatArray
    cells_per_dim: int
    cell_starts: np.ndarray
    cell_regions: np.ndarray

    @classmethod
    def build(
        cls,
        box_lo: FloatArray,
        box_hi: FloatArray,
        *,
        tol: float,
        cells_per_dim: int | None = None,
        max_cells: int = 200_000,
    ) -> RegionGrid | None:
        """Grid over the bounding boxes ``box_lo, box_hi`` (n_regions, n_θ); None if unbounded."""
        box_lo = np.asarray(box_lo, dtype=float)
        box_hi = np.asarray(box_hi, dtype=float)
        n_regions, n = box_lo.shape
        nonempty = np.all(box_lo <= box_hi, axis=1)
        if not nonempty.any():
            return None
        if not (np.isfinite(box_lo[nonempty]).all() and np.isfinite(box_hi[nonempty]).all()):
            return None  # an unbounded region: keep the plain search
        origin = box_lo[nonempty].min(axis=0) - tol
        top = box_hi[nonempty].max(axis=0) + tol
        if cells_per_dim is None:
            cells_per_dim = max(1, round((4.0 * n_regions) ** (1.0 / n)))
        while cells_per_dim > 1 and cells_per_dim**n > max_cells:
            cells_per_dim -= 1
        g = int(cells_per_dim)
        if g < 1:
            raise RegionTableError(f"cells_per_dim: a positive integer expected, got {g}")
        span = np.maximum(top - origin, 1e-300)
        inv_cell = g / span
        c_lo = np.clip(np.floor((box_lo - tol - origin) * inv_cell), 0, g - 1).astype(np.intp)
        c_hi = np.clip(np.floor((box_hi + tol - origin) * inv_cell), 0, g - 1).astype(np.intp)
        strides = g ** np.arange(n)
        members: list[np.ndarray] = []
        owners: list[np.ndarray] = []
        for i in np.flatnonzero(nonempty):
            axes = [np.arange(c_lo[i, d], c_hi[i, d] + 1) * strides[d] for d in range(n)]
            flat = axes[0]
            for ax in axes[1:]:
                flat = (flat[:, None] + ax[None, :]).ravel()
            members.append(flat)
            owners.append(np.full(flat.size, i, dtype=np.intp))
        cells = np.concatenate(members)
        regions = np.concatenate(owners)
        order = np.lexsort((regions, cells))  # by cell, then region index
        cells, regions = cells[order], regions[order]
        counts = np.bincount(cells, minlength=g**n)
        starts = np.concatenate([[0], np.cumsum(counts)]).astype(np.intp)
        _log.debug(
            "region grid: %d^%d cells, %.1f regions per cell on average, %d at most",
            g,
            n,
            regions.size / g**n,
            int(counts.max()),
        )
        return cls(origin, inv_cell, g, starts, np.ascontiguousarray(regions))

    def candidates(self, theta: FloatArray) -> np.ndarray | None:
        """Regions whose box meets ``θ``'s cell; None when ``θ`` is outside the grid."""
        rel = (np.asarray(theta, dtype=float) - self.origin) * self.inv_cell
        g = self.cells_per_dim
        if not (np.all(rel >= 0.0) and np.all(rel <= g)):  # also None for a NaN θ
            return None
        c = np.minimum(rel.astype(np.intp), g - 1)
        flat = int(c @ (g ** np.arange(c.size)))
        return self.cell_regions[self.cell_starts[flat] : self.cell_starts[flat + 1]]
