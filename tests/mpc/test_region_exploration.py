"""mp-QP region exploration (mpc.mpqp) and its Chebyshev-ball LPs (mpc.chebyshev).

The LPs are checked on polytopes whose largest inscribed ball is known in closed form and
across backends; the exploration by covering: every feasible parameter sampled in the box lies
in a region whose law equals the exact QP solution (DAQP) there.
"""

from __future__ import annotations

import numpy as np
import pytest

from mpc import ExplorationStatus, MPCSpec, condense, explore
from mpc.chebyshev import ChebyshevLP
from mpc.point_location import RegionTable
from tests.mpc.models import double_integrator
from tests.solver_tolerances import tol


def _backends() -> list[str]:
    out = ["daqp", "scipy"]
    try:
        import highspy  # noqa: F401
    except ImportError:
        pass
    else:
        out.append("highspy")
    return out


@pytest.mark.parametrize("backend", _backends())
def test_chebyshev_ball_of_known_polytopes(backend: str) -> None:
    lp = ChebyshevLP(backend)
    # Box [−1, 3] × [0, 1]: the largest ball has radius ½ (the narrow side).
    A = np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1]])
    b = np.array([3.0, 1.0, 1.0, 0.0])
    centre, radius = lp.ball(A, b)
    assert radius == pytest.approx(0.5, abs=1e-9)
    assert centre[1] == pytest.approx(0.5, abs=1e-9) and -0.5 <= centre[0] <= 2.5
    # Right triangle with legs 3, 4: inradius (3 + 4 − 5)/2 = 1, incentre (1, 1).
    A = np.array([[-1.0, 0], [0, -1], [3 / 5, 4 / 5]])
    b = np.array([0.0, 0.0, 12 / 5])
    centre, radius = lp.ball(A, b)
    assert radius == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(centre, [1.0, 1.0], atol=1e-8)
    # The face x = 3 of the unit-height box: a segment of length 1, half-length ½.
    A = np.array([[-1.0, 0], [0, 1], [0, -1]])
    centre, radius = lp.ball(A, np.array([1.0, 1.0, 0.0]), eq=(np.array([1.0, 0.0]), 3.0))
    assert radius == pytest.approx(0.5, abs=1e-9)
    np.testing.assert_allclose(centre, [3.0, 0.5], atol=1e-8)
    # Empty: x ≤ 0 and x ≥ 1.
    _, radius = lp.ball(np.array([[1.0], [-1.0]]), np.array([0.0, -1.0]))
    assert radius == 0.0
    assert lp.solves == 4 and lp.backend == backend


def test_chebyshev_backends_agree_on_random_polytopes() -> None:
    rng = np.random.default_rng(4)
    daqp_lp, scipy_lp = ChebyshevLP("daqp"), ChebyshevLP("scipy")
    for trial in range(40):
        n = 3 + trial % 4
        A = rng.standard_normal((20, n))
        A = np.vstack([A / np.linalg.norm(A, axis=1)[:, None], np.eye(n), -np.eye(n)])
        b = np.concatenate([rng.uniform(0.0, 1.0, 20), np.ones(2 * n)])
        eq = (A[trial % 20], b[trial % 20]) if trial % 2 else None
        keep = np.arange(A.shape[0]) != (trial % 20 if eq is not None else -1)
        _, r_daqp = daqp_lp.ball(A[keep], b[keep], eq)
        _, r_ref = scipy_lp.ball(A[keep], b[keep], eq)
        assert r_daqp == pytest.approx(r_ref, abs=tol("DAQP", "chebyshev_radius_abs"))
    assert daqp_lp.fallbacks == 0


def test_state_constrained_partition_covers_the_feasible_box() -> None:
    """Double integrator, N = 4, |u| ≤ 1, |x_i| ≤ 5: every feasible sample is covered."""
    import daqp

    spec = MPCSpec.from_model(
        double_integrator(), 4, np.eye(2), 1.0, terminal="dare", u_min=-1, u_max=1, x_min=-5,
        x_max=5, state_constraints="hard",
    )  # fmt: skip
    cqp = condense(spec)
    lo, hi = np.array([-5.0, -5.0]), np.array([5.0, 5.0])
    part = explore(cqp, lo, hi, start=np.zeros(2))
    assert part.status is ExplorationStatus.COMPLETE and len(part.regions) > 10
    regions = part.regions
    sizes = np.array([r.A.shape[0] for r in regions])
    table = RegionTable(
        np.vstack([r.A for r in regions]),
        np.concatenate([r.b for r in regions]),
        np.concatenate([[0], np.cumsum(sizes)[:-1]]),
        np.stack([r.K for r in regions]),
        np.stack([r.k for r in regions]),
        neighbours=part.neighbours,
        grid=True,
    )
    rng = np.random.default_rng(8)
    covered = 0
    for theta in rng.uniform(lo, hi, size=(1500, 2)):
        U, _, flag, _ = daqp.solve(
            cqp.H, cqp.F @ theta, cqp.G, cqp.w + cqp.S @ theta, np.full(cqp.G.shape[0], -1e30)
        )
        region = table.locate(theta, int(rng.integers(-1, len(regions))))
        assert region in table.containing(theta) or (region == -1 and flag != 1)
        if flag != 1:
            assert region == -1, theta  # infeasible parameters lie in no region
            continue
        assert region >= 0, theta
        assert table.law(region, theta)[0] == pytest.approx(U[0], abs=1e-8)
        covered += 1
    assert covered > 500


def test_facet_balls_equal_the_ball_in_each_face() -> None:
    """The batched face LPs (row i as the equality) equal the LP with row i removed."""
    rng = np.random.default_rng(6)
    lp = ChebyshevLP("daqp")
    reference = ChebyshevLP("scipy")
    n = 4
    A = rng.standard_normal((16, n))
    A = np.vstack([A / np.linalg.norm(A, axis=1)[:, None], np.eye(n), -np.eye(n)])
    b = np.concatenate([rng.uniform(0.05, 1.0, 16), np.ones(2 * n)])
    rows = list(range(A.shape[0]))
    radii = []
    for i, (centre, radius) in zip(rows, lp.facet_balls(A, b, rows), strict=True):
        keep = np.arange(A.shape[0]) != i
        _, r_ref = reference.ball(A[keep], b[keep], eq=(A[i], b[i]))
        assert radius == pytest.approx(r_ref, abs=1e-9), i
        if radius > 1e-9:  # the centre lies on the face and inside the polytope
            assert A[i] @ centre == pytest.approx(b[i], abs=1e-9)
            assert np.all(A @ centre <= b + 1e-9)
        radii.append(radius)
    assert sum(r > 1e-9 for r in radii) >= 3 and sum(r <= 1e-9 for r in radii) >= 3
