"""Point location in a table of critical regions: which region holds ``θ``, and its law.

A :class:`RegionTable` stacks the regions ``{θ : A_i θ ≤ b_i}`` of an explicit MPC with their
laws ``u = K_i θ + k_i``. :meth:`RegionTable.locate` tests the hinted region first (the
region of the previous sample: a closed-loop state moves little between samples), then that
region's neighbours (when the exploration recorded them), then the regions whose bounding box
meets θ's grid cell (:mod:`mpc.region_grid`, for tables of at least ``GRID_MIN_REGIONS``
regions; all regions in order without it), stopping at the first violated half-space of each; with numba this runs
compiled (:mod:`mpc._point_location_kernels`, loaded on first use, never at import), without
it a NumPy version does the same search with one stacked matrix-vector product.
:meth:`RegionTable.locate_exhaustive` is the reference: every half-space of every region
evaluated, the first region that holds ``θ`` returned. On a shared boundary both neighbours
hold ``θ`` (to the tolerance) and the laws agree there: the explicit MPC law is continuous.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from types import ModuleType

import numpy as np

from mpc import region_grid
from mpc._optional_kernel import optional_kernel
from mpc.errors import RegionTableError
from mpc.region_grid import RegionGrid
from mpc.validation import FloatArray

_log = logging.getLogger(__name__)

INSIDE_TOL = 1e-9  # [θ units] slack of the point-location test (rows have unit normals)
GRID_MIN_REGIONS = 64  # smaller tables are scanned whole: as fast, no bounding-box LPs


def kernels() -> ModuleType | None:
    """The compiled kernel module, or None when numba cannot be imported (logged at debug)."""
    return optional_kernel("mpc._point_location_kernels", "NumPy point location")


class RegionTable:
    """Critical regions stacked for fast point location.

    Parameters
    ----------
    A : ndarray, shape (m, n_θ)
        All regions' half-space normals, region after region.
    b : ndarray, shape (m,)
    starts : ndarray of int, shape (n_regions,)
        First row of each region in ``A``.
    K : ndarray, shape (n_regions, n_u, n_θ)
    k : ndarray, shape (n_regions, n_u)
    neighbours : sequence of sequence of int, optional
        For each region, the regions to try right after it when it is the hint and does not
        hold θ (e.g. :attr:`mpc.mpqp.Partition.neighbours`). Any lists are correct: they
        only order the search.
    tol : float
        Slack of the inside test ``A_i θ ≤ b_i + tol`` [θ units].
    grid : bool or None
        Build the bounding-box grid of :mod:`mpc.region_grid`; None: when ``bounding_boxes``
        are given or the table has at least ``GRID_MIN_REGIONS`` regions.
    bounding_boxes : (ndarray, ndarray), each of shape (n_regions, n_θ), optional
        The regions' bounding boxes, if known (e.g. saved with the table); else computed.
    compiled : bool or None
        None: the numba kernels when numba imports; False: always NumPy; True: numba or
        :class:`RegionTableError`.

    Raises
    ------
    RegionTableError
        On inconsistent shapes or non-finite entries.
    """

    def __init__(
        self,
        A: FloatArray,
        b: FloatArray,
        starts: np.ndarray,
        K: FloatArray,
        k: FloatArray,
        *,
        neighbours: Sequence[Sequence[int]] | None = None,
        tol: float = INSIDE_TOL,
        compiled: bool | None = None,
        grid: bool | None = None,
        bounding_boxes: tuple[FloatArray, FloatArray] | None = None,
    ) -> None:
        A = np.ascontiguousarray(A, dtype=float)
        b = np.ascontiguousarray(b, dtype=float).reshape(-1)
        starts = np.asarray(starts, dtype=np.intp).reshape(-1)
        K = np.asarray(K, dtype=float)
        k = np.asarray(k, dtype=float)
        n_regions = starts.size
        if A.ndim != 2 or b.shape != (A.shape[0],):
            raise RegionTableError(
                f"A, b: shapes (m, n_θ), (m,) expected, got {A.shape}, {b.shape}"
            )
        if K.ndim != 3 or K.shape[0] != n_regions or K.shape[2] != A.shape[1]:
            raise RegionTableError(
                f"K: shape ({n_regions}, n_u, {A.shape[1]}) expected, got {K.shape}"
            )
        if k.shape != K.shape[:2]:
            raise RegionTableError(f"k: shape {K.shape[:2]} expected, got {k.shape}")
        if (
            n_regions == 0
            or starts[0] != 0
            or np.any(np.diff(starts) <= 0)
            or starts[-1] >= A.shape[0]
        ):
            raise RegionTableError(
                f"starts: increasing from 0 below {A.shape[0]} (every region has a row) "
                f"expected, got {starts}"
            )
        if not all(np.isfinite(v).all() for v in (A, b, K, k)):
            raise RegionTableError("the region table has non-finite entries")
        self.A, self.b, self.K, self.k = A, b, K, k
        self.adjacency, self.adjacency_starts = _csr(neighbours, n_regions)
        self.starts = starts
        self.tol = float(tol)
        self._bounds = np.append(starts, A.shape[0]).astype(np.intp)
        self._b_tol = b + self.tol
        self.halfspaces = np.ascontiguousarray(np.hstack([A, self._b_tol[:, None]]))
        self.gains = np.ascontiguousarray(np.concatenate([K, k[:, :, None]], axis=2))
        self.bounding_boxes: tuple[FloatArray, FloatArray] | None = None
        self.grid: RegionGrid | None = None
        if grid is None:
            grid = n_regions >= GRID_MIN_REGIONS or bounding_boxes is not None
        if grid:
            if bounding_boxes is None:
                bounding_boxes = region_grid.bounding_boxes(A, b, self._bounds)
            box_lo, box_hi = (np.asarray(v, dtype=float) for v in bounding_boxes)
            if box_lo.shape != (n_regions, A.shape[1]) or box_hi.shape != box_lo.shape:
                raise RegionTableError(
                    f"bounding_boxes: two arrays of shape ({n_regions}, {A.shape[1]}) expected"
                )
            self.bounding_boxes = (box_lo, box_hi)
            self.grid = RegionGrid.build(box_lo, box_hi, tol=self.tol)
        if self.grid is None:
            self._grid_f, self._grid_i = np.zeros(0), np.zeros(0, dtype=np.intp)
        else:
            self._grid_f = np.concatenate([self.grid.origin, self.grid.inv_cell])
            self._grid_i = np.concatenate(
                [[self.grid.cells_per_dim], self.grid.cell_starts, self.grid.cell_regions]
            ).astype(np.intp)
        if compiled is False:
            self._kern: ModuleType | None = None
        else:
            self._kern = kernels()
            if compiled and self._kern is None:
                raise RegionTableError(
                    "compiled=True needs numba: pip install 'numba>=0.60' (or frictionlab[fast])"
                )

    @property
    def n_regions(self) -> int:
        """Number of regions."""
        return int(self.starts.size)

    @property
    def n_theta(self) -> int:
        """Length of the parameter θ."""
        return int(self.A.shape[1])

    @property
    def n_u(self) -> int:
        """Length of the law's output."""
        return int(self.K.shape[1])

    @property
    def compiled(self) -> bool:
        """Whether the numba kernels serve :meth:`locate` and :meth:`evaluate`."""
        return self._kern is not None

    def warm_up(self) -> float:
        """Compile (or load from numba's cache) the kernels now; the wall time it took [s]."""
        t0 = time.perf_counter()
        theta = np.zeros(self.n_theta)
        self.locate(theta)
        u = np.zeros(self.n_u)
        self.evaluate(theta, np.zeros(0), np.zeros(0), theta.copy(), u, 0)
        return time.perf_counter() - t0

    # ---- point location ------------------------------------------------------------------
    def locate(self, theta: FloatArray, hint: int = -1) -> int:
        """Index of a region containing ``θ`` (shape (n_θ,)), the ``hint`` tried first; or −1."""
        if self._kern is not None:
            return int(
                self._kern.locate(
                    self.halfspaces, self._bounds, self.adjacency, self.adjacency_starts,
                    self._grid_f, self._grid_i, theta, hint,
                )
            )  # fmt: skip
        return self._locate_numpy(theta, hint)

    def _locate_numpy(self, theta: FloatArray, hint: int) -> int:
        if 0 <= hint < self.n_regions:
            s, e = self._bounds[hint], self._bounds[hint + 1]
            if (self.A[s:e] @ theta <= self._b_tol[s:e]).all():
                return hint
            if self.adjacency_starts.size:
                for r in self.adjacency[
                    self.adjacency_starts[hint] : self.adjacency_starts[hint + 1]
                ]:
                    s, e = self._bounds[r], self._bounds[r + 1]
                    if (self.A[s:e] @ theta <= self._b_tol[s:e]).all():
                        return int(r)
        if self.grid is not None:
            candidates = self.grid.candidates(theta)
            if candidates is None:
                return -1
            for r in candidates:
                s, e = self._bounds[r], self._bounds[r + 1]
                if (self.A[s:e] @ theta <= self._b_tol[s:e]).all():
                    return int(r)
            return -1
        return self.locate_exhaustive(theta)

    def locate_exhaustive(self, theta: FloatArray) -> int:
        """The first region containing ``θ``, every half-space evaluated (the reference); or −1."""
        inside = self.containing(theta)
        return int(inside[0]) if inside.size else -1

    def containing(self, theta: FloatArray) -> np.ndarray:
        """Indices of every region containing ``θ`` to the tolerance (sorted)."""
        violation = self.A @ np.asarray(theta, dtype=float) - self._b_tol
        return np.flatnonzero(np.maximum.reduceat(violation, self.starts) <= 0.0)

    def law(self, region: int, theta: FloatArray) -> FloatArray:
        """``u = K_i θ + k_i`` of region ``region``, shape (n_u,)."""
        return self.K[region] @ theta + self.k[region]

    def evaluate(
        self,
        x: FloatArray,
        u_prev: FloatArray,
        reference: FloatArray,
        theta: FloatArray,
        u_out: FloatArray,
        hint: int,
    ) -> int:
        """Write ``θ = (x, u_prev, r)`` into ``theta``, locate it, write the law into ``u_out``.

        All arrays float64, contiguous, 1-D; ``u_prev``/``reference`` empty when not in θ.
        Returns the region, −1 outside every region (``u_out`` untouched), −2 for a
        non-finite θ.
        """
        if self._kern is not None:
            return int(
                self._kern.evaluate(
                    self.halfspaces, self._bounds, self.adjacency, self.adjacency_starts,
                    self._grid_f, self._grid_i, self.gains, x, u_prev, reference, theta, u_out,
                    hint,
                )
            )  # fmt: skip
        n_x, n_p = x.size, u_prev.size
        theta[:n_x] = x
        theta[n_x : n_x + n_p] = u_prev
        theta[n_x + n_p :] = reference
        if not np.isfinite(theta).all():
            return -2
        region = self._locate_numpy(theta, hint)
        if region >= 0:
            u_out[:] = self.law(region, theta)
        return region


def _csr(
    neighbours: Sequence[Sequence[int]] | None, n_regions: int
) -> tuple[np.ndarray, np.ndarray]:
    """Neighbour lists as (indices, starts) arrays; both empty when there are none."""
    if neighbours is None:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    lists = [np.asarray(n, dtype=np.intp).reshape(-1) for n in neighbours]
    if len(lists) != n_regions:
        raise RegionTableError(
            f"neighbours: one list per region ({n_regions}) expected, got {len(lists)}"
        )
    flat = np.concatenate(lists) if lists else np.zeros(0, dtype=np.intp)
    if flat.size and (flat.min() < 0 or flat.max() >= n_regions):
        raise RegionTableError(f"neighbours: region indices in [0, {n_regions}) expected")
    starts = np.concatenate([[0], np.cumsum([len(n) for n in lists])]).astype(np.intp)
    return np.ascontiguousarray(flat, dtype=np.intp), starts
