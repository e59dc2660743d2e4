"""Point location (mpc.point_location) against the exhaustive search, inside and on boundaries.

The reference is :meth:`RegionTable.containing`: every half-space of every region evaluated.
The fast search (previous region first, then in order, first violated row rejects; numba or
NumPy) must return a region that contains θ; where it differs from the exhaustive search's
first region (θ on a shared boundary), the two laws must agree to 1e-9: the explicit MPC law
is continuous across facets.
"""

from __future__ import annotations

import numpy as np
import pytest

from mpc import NonFiniteInput, RegionTableError, SolveStatus
from mpc.explicit import ExplicitMPC
from mpc.point_location import RegionTable, kernels
from tests.mpc.models import explicit_cart_pendulum, mpt3_explicit

needs_numba = pytest.mark.skipif(
    kernels() is None, reason="numba is not installed: the compiled point location is optional"
)
U_AGREE = 1e-9  # [u units] laws of two regions that both hold θ
BOX = (np.array([-0.25, -1.5, -0.5, -1.0, -0.3]), np.array([0.25, 1.5, 0.5, 1.0, 0.3]))


@pytest.fixture(scope="module")
def pendulum() -> ExplicitMPC:
    """Pendulum, N = 8, |F| ≤ 20 N, cart-position tracking: θ = (x, r) in R⁵."""
    return explicit_cart_pendulum(
        8, (BOX[0][:4], BOX[1][:4]), (BOX[0][4:].tolist(), BOX[1][4:].tolist())
    )


def _tables(law: ExplicitMPC) -> list[RegionTable]:
    """The law's table searched with NumPy and numba, with its neighbour lists, none, or junk,
    with and without the bounding-box grid.

    Neighbour lists only order the search; arbitrary lists must give the same answers.
    """
    t = law.table
    assert t.adjacency_starts.size == t.n_regions + 1  # the exploration recorded neighbours
    rng = np.random.default_rng(1)
    junk = [rng.integers(0, t.n_regions, size=3).tolist() for _ in range(t.n_regions)]
    recorded = [
        t.adjacency[s:e].tolist()
        for s, e in zip(t.adjacency_starts[:-1], t.adjacency_starts[1:], strict=True)
    ]
    out = []
    boxes = None
    for compiled in (False, True) if kernels() is not None else (False,):
        for neighbours in (recorded, None, junk):
            for grid in (False, True):
                table = RegionTable(
                    t.A, t.b, t.starts, t.K, t.k, neighbours=neighbours, compiled=compiled,
                    grid=grid, bounding_boxes=boxes,
                )  # fmt: skip
                boxes = table.bounding_boxes or boxes  # the LPs once per law
                out.append(table)
    return out


def _check_agrees(table: RegionTable, theta: np.ndarray, hint: int) -> int:
    """The fast search's region contains θ and its law equals the exhaustive search's."""
    found = table.locate(theta, hint)
    inside = table.containing(theta)
    if inside.size == 0:
        assert found == -1, theta
        return found
    assert found in inside, (theta, found, inside)
    first = table.locate_exhaustive(theta)
    assert first == inside[0]
    np.testing.assert_allclose(
        table.law(found, theta), table.law(first, theta), atol=U_AGREE, rtol=0
    )
    return found


@pytest.mark.parametrize("which", ["pendulum", "mpt3"])
def test_fast_search_agrees_with_exhaustive_on_random_points(
    which: str, pendulum: ExplicitMPC
) -> None:
    law = pendulum if which == "pendulum" else mpt3_explicit()
    lo, hi = law.theta_min, law.theta_max
    rng = np.random.default_rng(5)
    # Slightly beyond the explored box too, where no region may hold θ.
    span = hi - lo
    thetas = rng.uniform(lo - 0.05 * span, hi + 0.05 * span, size=(600, lo.size))
    hints = rng.integers(-1, law.n_regions, size=len(thetas))
    for table in _tables(law):
        located = [_check_agrees(table, th, int(h)) for th, h in zip(thetas, hints, strict=True)]
        assert -1 in located  # the sample leaves the box
        assert len(set(located) - {-1}) > min(10, law.n_regions // 2)  # many regions visited


def _boundary_points(law: ExplicitMPC, n: int) -> list:
    """Points within ~1e-13 of a facet shared by two regions (bisection between random points).

    The bisection tests containment exactly (no slack): with the search's 1e-9 slack it would
    stop 1e-9 outside a region, where that region's law is already |K|·1e-9 off.
    """
    t, lo, hi = law.table, law.theta_min, law.theta_max
    table = RegionTable(t.A, t.b, t.starts, t.K, t.k, tol=0.0, compiled=False)
    rng = np.random.default_rng(9)
    out: list[np.ndarray] = []
    while len(out) < n:
        p, q = rng.uniform(lo, hi), rng.uniform(lo, hi)
        rp, rq = table.locate_exhaustive(p), table.locate_exhaustive(q)
        if rp < 0 or rq < 0 or rp == rq:
            continue
        for _ in range(60):  # |p − q| halves each time: 60 halvings reach rounding
            mid = 0.5 * (p + q)
            r_mid = table.locate_exhaustive(mid)
            if r_mid == rp:
                p = mid
            elif r_mid < 0:
                break  # a hole of the feasible set between them
            else:
                q, rq = mid, r_mid
        else:
            out.extend([p, q, 0.5 * (p + q)])
    return out


@pytest.mark.parametrize("which", ["pendulum", "mpt3"])
def test_fast_search_on_region_boundaries(which: str, pendulum: ExplicitMPC) -> None:
    law = pendulum if which == "pendulum" else mpt3_explicit()
    boundary = _boundary_points(law, 90)
    for table in _tables(law):
        ambiguous = 0
        for theta in boundary:
            # Every hint: the hinted region may be either neighbour or an unrelated one.
            for hint in {-1, table.locate_exhaustive(theta), 0, table.n_regions - 1}:
                _check_agrees(table, theta, hint)
            ambiguous += table.containing(theta).size > 1
        assert ambiguous > len(boundary) // 3  # the points really sit on shared facets


@needs_numba
def test_explicit_step_matches_numpy_path_exactly(pendulum: ExplicitMPC) -> None:
    t = pendulum.table
    numpy_law = ExplicitMPC(
        pendulum.spec,
        A=t.A,
        b=t.b,
        starts=t.starts,
        K=t.K,
        k=t.k,
        theta_min=pendulum.theta_min,
        theta_max=pendulum.theta_max,
        offline_s=pendulum.offline_s,
        exploration_status=pendulum.exploration_status,
        compiled=False,
    )
    assert pendulum.table.compiled and not numpy_law.table.compiled
    pendulum.reset()
    rng = np.random.default_rng(2)
    for _ in range(300):
        th = rng.uniform(*BOX)
        a, b = pendulum.solve(th[:4], th[4:]), numpy_law.solve(th[:4], th[4:])
        assert a.status is b.status is SolveStatus.OPTIMAL
        np.testing.assert_allclose(a.u, b.u, atol=U_AGREE, rtol=0)


def test_step_accepts_lists_and_rejects_non_finite(pendulum: ExplicitMPC) -> None:
    pendulum.reset()
    u_list = pendulum.step([0.01, 0.0, 0.1, 0.0], [0.05])
    u_arr = pendulum.step(np.array([0.01, 0.0, 0.1, 0.0]), np.array([0.05]))
    np.testing.assert_array_equal(u_list, u_arr)
    u_keep = pendulum.step(np.array([0.01, 0.0, 0.1, 0.0]))  # reference kept from last step
    np.testing.assert_array_equal(u_keep, u_arr)
    with pytest.raises(NonFiniteInput, match="x"):
        pendulum.step(np.array([np.nan, 0.0, 0.0, 0.0]), [0.0])
    with pytest.raises(NonFiniteInput, match="reference"):
        pendulum.step(np.zeros(4), [np.inf])


def test_bounding_boxes_and_grid_of_known_regions() -> None:
    """Two triangles splitting the unit square along x = y, and the box [2, 3] × [0, 1]."""
    A = np.array(
        [[-1.0, 0], [0, 1], [1, -1], [1, 0], [0, -1], [-1, 1], [1, 0], [-1, 0], [0, 1], [0, -1]]
    )
    A = A / np.linalg.norm(A, axis=1)[:, None]
    b = np.concatenate([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [3.0, -2.0, 1.0, 0.0]])
    b[2] = b[5] = 0.0
    K, k = np.zeros((3, 1, 2)), np.array([[0.0], [1.0], [2.0]])
    table = RegionTable(A, b, [0, 3, 6], K, k, grid=True, compiled=False)
    assert table.bounding_boxes is not None and table.grid is not None
    lo, hi = table.bounding_boxes
    np.testing.assert_allclose(lo, [[0, 0], [0, 0], [2, 0]], atol=1e-9)
    np.testing.assert_allclose(hi, [[1, 1], [1, 1], [3, 1]], atol=1e-9)
    assert table.locate(np.array([0.2, 0.8])) == 0  # above the diagonal
    assert table.locate(np.array([0.8, 0.2])) == 1
    assert table.locate(np.array([2.5, 0.5])) == 2
    assert table.locate(np.array([1.5, 0.5])) == -1  # in the grid, in no region
    assert table.locate(np.array([4.0, 0.5])) == -1  # outside the grid
    assert table.grid.candidates(np.array([4.0, 0.5])) is None


def test_region_table_rejects_inconsistent_tables() -> None:
    A, b = np.vstack([np.eye(2), -np.eye(2)]), np.ones(4)
    K, k = np.zeros((1, 1, 2)), np.zeros((1, 1))
    with pytest.raises(RegionTableError, match="K: shape"):
        RegionTable(A, b, [0], np.zeros((1, 1, 3)), k)
    with pytest.raises(RegionTableError, match="starts"):
        RegionTable(A, b, [0, 4], np.zeros((2, 1, 2)), np.zeros((2, 1)))
    with pytest.raises(RegionTableError, match="non-finite"):
        RegionTable(A, np.array([1.0, np.nan, 1, 1]), [0], K, k)
    with pytest.raises(RegionTableError, match="neighbours: one list per region"):
        RegionTable(A, b, [0], K, k, neighbours=[[0], [0]])
    with pytest.raises(RegionTableError, match="neighbours: region indices"):
        RegionTable(A, b, [0], K, k, neighbours=[[1]])
    table = RegionTable(A, b, [0], K, k)
    assert table.locate(np.array([0.5, -0.5])) == 0
    assert table.locate(np.array([1.5, 0.0])) == -1


def test_nan_parameter_lies_in_no_region(pendulum: ExplicitMPC) -> None:
    """A NaN θ (any entry) fails every half-space test, compiled or NumPy, grid or not, with or
    without a hint: −1, never a region (a comparison ``a·θ > b`` is False for NaN)."""
    n = pendulum.theta_min.size
    for table in _tables(pendulum):
        for i in range(n):
            theta = np.zeros(n)
            theta[i] = np.nan
            for hint in (-1, 0, table.n_regions - 1):
                assert table.locate(theta, hint) == -1, (i, hint)
        assert table.locate_exhaustive(np.full(n, np.nan)) == -1
