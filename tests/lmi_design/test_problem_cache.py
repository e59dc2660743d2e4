"""The cached DPP problems: same answers as fresh builds, exact reformulations, a safe cache."""

from __future__ import annotations

import threading

import control
import numpy as np
import pytest

from lmi_design import hinfnorm
from lmi_design.hinf_level import LevelProblem, LevelScaling, level_shape
from lmi_design.hinf_lmi import build_hinf_feasibility
from lmi_design.lmi_synthesis import hinfsyn_lmi
from lmi_design.partition import partition
from lmi_design.problem_cache import ProblemCache
from lmi_design.reconstruct import RebuildShape, build_rebuild_problem
from lmi_design.scaling import balancing_scaling, scale_states
from lmi_design.solvers import SolveStatus, solve
from tests.lmi_design.problems import random_plant, sgc_example7
from tests.lmi_design.test_hinf_lmi import SGC7_GAMMA, _gahinet_apkarian_eigs
from tests.solver_tolerances import tol

GAMMA_REL = tol("CLARABEL", "gamma_rel")


def _balanced(P: control.StateSpace):
    b = partition(P, 1, 1)
    return scale_states(b, balancing_scaling(b))


def test_level_and_rebuild_problems_are_dpp() -> None:
    b = _balanced(sgc_example7("hinf"))
    for bounded in (False, True):
        assert LevelProblem(level_shape(b, bounded=bounded)).problem.is_dcp(dpp=True)
    for discrete in (False, True):
        shape = RebuildShape(3, 1, 1, 2, 1, discrete)
        assert build_rebuild_problem(shape).problem.is_dcp(dpp=True)


@pytest.mark.parametrize("dt", [0.0, 0.05])
def test_level_problem_reaches_the_published_optimum(dt: float) -> None:
    """SGC 1997 Example 7: γ ≈ 9.508, continuous and (Tustin preserves it) discrete; the
    returned X, Y satisfy the projected LMIs written out independently."""
    P = sgc_example7("hinf")
    b = _balanced(P if dt == 0 else control.c2d(P, dt, "tustin"))
    lp = LevelProblem(level_shape(b, bounded=True))
    lp.assign(b, bound=1e4)
    assert solve(lp.problem).status.has_solution
    gamma, X, Y = lp.solution()
    assert gamma == pytest.approx(SGC7_GAMMA, rel=GAMMA_REL)
    if dt == 0:
        slack = tol("CLARABEL", "lmi_eig_rel")
        eig_x, eig_y, eig_c = _gahinet_apkarian_eigs(b, X, Y, gamma)
        assert eig_x <= slack and eig_y <= slack and eig_c >= -slack


def test_rescaled_coordinates_are_an_exact_reformulation() -> None:
    """Any variable scaling T_X, T_Y and congruence W_X, W_Y gives the same optimum, and X, Y
    mapped back still certify the LMIs of the plant."""
    b = _balanced(sgc_example7("hinf"))
    lp = LevelProblem(level_shape(b, bounded=False))
    lp.assign(b)
    solve(lp.problem)
    reference = lp.solution()[0]
    rng = np.random.default_rng(3)
    kx, ky = lp.x_side.k, lp.y_side.k
    scaling = LevelScaling(
        np.eye(3) + 0.3 * rng.standard_normal((3, 3)),
        np.diag([2.0, 0.5, 4.0]),
        np.diag(rng.uniform(0.5, 2.0, kx)),
        np.diag(rng.uniform(0.5, 2.0, ky)),
    )
    lp.assign(b, scaling=scaling)
    assert solve(lp.problem).status.has_solution
    gamma, X, Y = lp.solution()
    assert gamma == pytest.approx(reference, rel=GAMMA_REL)
    slack = tol("CLARABEL", "lmi_eig_rel")
    eig_x, eig_y, eig_c = _gahinet_apkarian_eigs(b, X, Y, gamma * (1 + 1e-6))
    assert eig_x <= 10 * slack and eig_y <= 10 * slack and eig_c >= -10 * slack


def test_cached_resolve_equals_a_fresh_build() -> None:
    """One compiled problem re-solved for a second plant of the same shape gives that plant's
    fresh-build answer (this caught cvxpy reusing Clarabel's old equilibration)."""
    first, second = _balanced(random_plant(4, 400)), _balanced(random_plant(4, 401))
    cached = LevelProblem(level_shape(first, bounded=False))
    cached.assign(first)
    solve(cached.problem)
    cached.assign(second)
    report = solve(cached.problem)
    lmi = build_hinf_feasibility(
        second.A, second.B1, second.B2, second.C1, second.C2,
        second.D11, second.D12, second.D21, gamma=None,
    )  # fmt: skip
    assert solve(lmi.problem).status is SolveStatus.OPTIMAL
    assert report.status is SolveStatus.OPTIMAL
    assert cached.solution()[0] == pytest.approx(lmi.gamma_value, rel=GAMMA_REL)


@pytest.mark.parametrize("P", [sgc_example7("hinf"), random_plant(4, 0)], ids=["SGC7", "rand4"])
def test_synthesis_with_and_without_the_cache_agree(P: control.StateSpace) -> None:
    cache = ProblemCache(maxsize=4)
    cold = hinfsyn_lmi(P, 1, 1, cache=cache)
    warm = hinfsyn_lmi(P, 1, 1, cache=cache)
    fresh = hinfsyn_lmi(P, 1, 1, cache=None)
    # One level and one rebuild problem are compiled; refinement solves reuse the level one.
    assert cold.diagnostics.problems_compiled == 2
    assert warm.diagnostics.problems_compiled == 0 and warm.diagnostics.problems_reused >= 2
    assert fresh.diagnostics.problems_reused == 0
    for result in (warm, fresh):
        assert result.gamma_lmi == pytest.approx(cold.gamma_lmi, rel=GAMMA_REL)
        assert result.gamma == pytest.approx(cold.gamma, rel=tol("CLARABEL", "certificate_rel"))
        assert hinfnorm(P.lft(result.K)).norm == pytest.approx(result.gamma, rel=1e-8)
    assert cache.stats().hits >= 2


def test_concurrent_syntheses_of_one_shape_do_not_share_a_problem() -> None:
    cache = ProblemCache(maxsize=4)
    plants = [random_plant(4, 0), random_plant(4, 1)]
    expected = [hinfsyn_lmi(P, 1, 1, cache=None).gamma_lmi for P in plants]
    got: dict[int, float] = {}
    errors: list[BaseException] = []

    def design(i: int) -> None:
        try:
            for _ in range(2):
                got[i] = hinfsyn_lmi(plants[i], 1, 1, cache=cache).gamma_lmi
        except BaseException as exc:  # reported below
            errors.append(exc)

    threads = [threading.Thread(target=design, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for i in range(2):
        assert got[i] == pytest.approx(expected[i], rel=GAMMA_REL)
    assert cache.stats().size <= 4


def test_cache_is_a_bounded_lru_that_hands_out_distinct_instances() -> None:
    cache = ProblemCache(maxsize=2)
    built: list[object] = []

    def build() -> object:
        built.append(object())
        return built[-1]

    with cache.checkout("a", build) as (outer, hit_outer):
        with cache.checkout("a", build) as (inner, hit_inner):
            assert inner is not outer and not hit_outer and not hit_inner
    with cache.checkout("a", build) as (again, hit):
        assert hit and again in built
    for key in ("b", "c", "d"):
        with cache.checkout(key, build):
            pass
    stats = cache.stats()
    assert stats.size == 2 and stats.maxsize == 2
    assert stats.hits == 1 and stats.misses == 5
    with cache.checkout("a", build) as (_, hit):
        assert not hit  # evicted: the two newest entries are "c" and "d"
    cache.maxsize = 0
    assert cache.stats().size == 0
    with pytest.raises(ValueError, match="maxsize"):
        cache.maxsize = -1
    with pytest.raises(ValueError, match="cache"):
        hinfsyn_lmi(sgc_example7("hinf"), 1, 1, cache="yes")  # type: ignore[arg-type]


def test_eliminated_Ah_satisfies_the_full_transformed_lmi() -> None:
    """Continuous rebuilds solve two LMIs without Â; the explicit Â then makes the full
    bounded-real matrix of Scherer–Gahinet–Chilali negative definite (checked in numpy)."""
    from lmi_design.reconstruct import closed_loop_blocks, hinf_matrix
    from lmi_design.scaling import scale_performance

    b = scale_performance(_balanced(sgc_example7("hinf")), SGC7_GAMMA)
    rebuild = build_rebuild_problem(b, bound=1e4)
    rebuild.gamma.value = 1.05
    assert solve(rebuild.problem).status.has_solution
    values = rebuild.solution(b)
    assert rebuild.variables.Ah.value is None  # not a variable of the continuous problem
    M = hinf_matrix(b, values, 1.05)
    assert np.linalg.eigvalsh(M).max() < 0
    P = closed_loop_blocks(b, values)[0]
    margin = float(rebuild.margin.value)
    assert np.linalg.eigvalsh(P).min() == pytest.approx(
        margin, rel=tol("CLARABEL", "rebuild_margin_rel")
    )


def test_eliminated_Ah_satisfies_the_full_discrete_transformed_lmi() -> None:
    """Discrete rebuilds solve the two LMIs without Â (rows a2 / b1 of the transformed LMI
    removed); the central completion Â then makes the full discrete bounded-real matrix of
    Scherer–Gahinet–Chilali negative definite, and the controller built from it certifies."""
    from lmi_design import certify_hinf
    from lmi_design.reconstruct import controller_from_variables, hinf_matrix
    from lmi_design.scaling import scale_performance

    Pd = control.c2d(sgc_example7("hinf"), 0.05, "zoh")
    level = 9.4812  # its optimum (three methods agree; see the discrete benchmark test)
    b = scale_performance(_balanced(Pd), level)
    rebuild = build_rebuild_problem(b, bound=1e4)
    rebuild.gamma.value = 1.05
    assert solve(rebuild.problem).status.has_solution
    values = rebuild.solution(b)
    assert rebuild.variables.Ah.value is None  # not a variable of the discrete problem either
    M = hinf_matrix(b, values, 1.05)
    assert np.linalg.eigvalsh(M).max() < 0
    cm = controller_from_variables(b, values)
    K = control.ss(cm.AK, cm.BK, cm.CK, cm.DK, Pd.dt)
    # K was designed on the balanced, performance-scaled plant: a state similarity leaves u = K y
    # unchanged, the scaling divides z by the level.
    assert certify_hinf(Pd, K, 1.05 * level).passed
