"""largest_weight_parameter: known answers, parametric ≡ rebuild, bracket and certificate."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from lmi_design.search import (
    NoFeasibleParameter,
    ParameterNotAffine,
    SearchPath,
    SearchStatus,
    closed_loop_norm,
    largest_weight_parameter,
)
from lmi_design.standard_plant import (
    ExogenousInput,
    GeneralizedPlant,
    Injection,
    PerformanceOutput,
    build_generalized_plant,
)
from lmi_design.weights import reference_weight
from tests.solver_tolerances import tol

RTOL = 1e-3
ZETA = 0.1


def _oscillator_plant(theta: float) -> GeneralizedPlant:
    """z = θ·w/(s² + 2ζs + 1); the control cannot reach z, so γ*(θ) = θ·‖·‖∞ exactly."""
    G = control.ss(
        [[0.0, 1.0], [-1.0, -2 * ZETA]],
        [[0.0, 0.0], [0.0, 1.0]],
        [[1.0, 0.0]],
        [[0.0, 0.0]],
        inputs=["u", "d"],
        outputs=["y"],
    )
    return build_generalized_plant(
        G,
        controls=["u"],
        measurements=["y"],
        exogenous=[
            ExogenousInput("w", "d", theta),
            ExogenousInput("n", "y", 0.1, Injection.MEASUREMENT),
        ],
        performance=[PerformanceOutput("z", "y")],
    )


def _cart_like() -> control.StateSpace:
    A = [[0, 1, 0, 0], [20.0, -0.1, 0, 1.5], [0, 0, 0, 1], [-2.0, 0.05, 0, -3.0]]
    B = [[0, 0], [-1.2, -0.8], [0, 0], [2.5, 0.5]]
    C = [[1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    return control.ss(
        A, B, C, np.zeros((3, 2)), inputs=["u", "F_d"], outputs=["alpha", "x", "x_dot"]
    )


def _tracking_plant(theta: float, *, squared: bool = False) -> GeneralizedPlant:
    """The pendulum paper's tracking plant shape: θ in W_r = 50θ/(s + θ)."""
    Wr = reference_weight(theta**2 if squared else theta)
    noise = [
        ExogenousInput(f"n_{m}", m, 1e-2, Injection.MEASUREMENT) for m in ("alpha", "x", "x_dot")
    ]
    return build_generalized_plant(
        _cart_like(),
        controls=["u"],
        measurements=["alpha", "x", "x_dot"],
        exogenous=[
            ExogenousInput("d_o", "x", Wr, Injection.PLANT_OUTPUT),
            ExogenousInput("d_i", "F_d", 1e-2),
            *noise,
        ],
        performance=[PerformanceOutput("z_e", "x"), PerformanceOutput("z_u", "u", 0.3)],
    )


@pytest.mark.parametrize("parametric", [True, False])
def test_known_answer_when_the_control_cannot_act(parametric: bool) -> None:
    # ‖1/(s² + 2ζs + 1)‖∞ = 1/(2ζ√(1 − ζ²)) (resonance peak), so θ* = 2ζ√(1 − ζ²).
    expected = 2 * ZETA * math.sqrt(1 - ZETA**2)
    res = largest_weight_parameter(
        _oscillator_plant, 0.01, 10.0, parametric=parametric, design=False
    )
    assert res.status is SearchStatus.CONVERGED
    assert res.path is (SearchPath.PARAMETRIC if parametric else SearchPath.REBUILD)
    assert res.theta <= res.theta_infeasible <= res.theta * (1 + RTOL)
    assert res.theta == pytest.approx(expected, rel=RTOL + tol("CLARABEL", "gamma_rel"))
    # Each verdict is the proven level (an upper bound on the optimum), never the solver's alone.
    assert all(s.feasible == (s.proven <= 1.0) and s.level <= s.proven for s in res.steps)
    # Geometric bisection from a 1000:1 bracket to 1e-3: 2 end points + ceil(log2(ln 1000/ln 1.001)).
    assert res.iterations == 2 + math.ceil(math.log2(math.log(1000) / math.log(1 + RTOL)))


def test_parametric_and_rebuild_paths_agree_and_bracket_is_tight() -> None:
    par = largest_weight_parameter(_tracking_plant, 1e-3, 1.0, design=False)
    reb = largest_weight_parameter(_tracking_plant, 1e-3, 1.0, parametric=False, design=False)
    assert par.path is SearchPath.PARAMETRIC and reb.path is SearchPath.REBUILD
    assert par.theta == pytest.approx(reb.theta, rel=RTOL)
    for res in (par, reb):
        proven = {s.theta: s.proven for s in res.steps}
        assert proven[res.theta] <= 1.0 < proven[res.theta_infeasible]
        assert res.theta_infeasible / res.theta <= 1 + RTOL
    # Infeasible slightly above θ*, feasible slightly below, by an independent rebuild solve.
    check = largest_weight_parameter(
        _tracking_plant,
        par.theta * 0.99,
        par.theta * 1.01,
        parametric=False,
        design=False,
        rtol=0.5,
    )
    assert check.steps[0].proven < 1.0 < check.steps[1].proven


def test_non_affine_parameter_falls_back_to_rebuild() -> None:
    def squared(theta: float) -> GeneralizedPlant:
        return _tracking_plant(theta, squared=True)

    res = largest_weight_parameter(squared, 0.03, 1.0, design=False, rtol=1e-2)
    assert res.path is SearchPath.REBUILD
    direct = largest_weight_parameter(_tracking_plant, 1e-3, 1.0, design=False, rtol=1e-2)
    # θ² plays the role of θ: the answers are related by a square root.
    assert res.theta == pytest.approx(math.sqrt(direct.theta), rel=2e-2)
    with pytest.raises(ParameterNotAffine, match="A is not affine"):
        largest_weight_parameter(squared, 0.03, 1.0, parametric=True, design=False)


def test_bracket_ends() -> None:
    with pytest.raises(NoFeasibleParameter) as info:
        largest_weight_parameter(_oscillator_plant, 1.0, 10.0, design=False)
    assert info.value.theta == 1.0 and info.value.level > 1.0
    res = largest_weight_parameter(_oscillator_plant, 0.01, 0.1, design=False)
    assert res.status is SearchStatus.UPPER_BOUND_FEASIBLE
    assert res.theta == 0.1 and res.theta_infeasible is None and res.iterations == 2


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lo": 0.0}, "lo must be a finite θ > 0"),
        ({"hi": 0.005}, "hi must be finite and > lo"),
        ({"rtol": 0.0}, r"rtol must be in \(0, 1\)"),
        ({"method": "lqg"}, "method must be 'lmi' or 'riccati'"),
        ({"backoff": 0.7}, "backoff must be in"),
    ],
)
def test_bad_arguments(kwargs, match) -> None:
    args = {"lo": 0.01, "hi": 10.0, **kwargs}
    with pytest.raises(ValueError, match=match):
        largest_weight_parameter(_oscillator_plant, design=False, **args)


def _hinfsyn_or_skip():
    import lmi_design

    if not hasattr(lmi_design, "hinfsyn"):
        pytest.skip("lmi_design.hinfsyn is not available yet (built by the synthesis core)")


def test_certified_design_at_theta_star() -> None:
    _hinfsyn_or_skip()
    res = largest_weight_parameter(_tracking_plant, 1e-3, 1.0)
    assert res.certified and res.controller is not None and res.plant is not None
    assert res.theta_design <= res.theta
    # Certificate recomputed here, independently of the search.
    T = res.plant.closed_loop(res.controller)
    assert np.max(np.linalg.eigvals(T.A).real) < 0
    assert float(control.linfnorm(T)[0]) <= 1.0
    assert closed_loop_norm(res.plant, res.controller) == pytest.approx(res.closed_loop_norm)


def test_pole_region_constrains_the_certified_design_not_the_search() -> None:
    from lmi_design.regions import disk

    free = largest_weight_parameter(_tracking_plant, 1e-3, 1.0, rtol=1e-2)
    slow = largest_weight_parameter(
        _tracking_plant, 1e-3, 1.0, rtol=1e-2, pole_region=disk(0.0, 200.0)
    )
    assert slow.theta == free.theta and slow.certified and free.certified
    assert slow.plant is not None and slow.controller is not None
    cl = slow.plant.P.lft(slow.controller)
    assert np.abs(np.linalg.eigvals(cl.A)).max() < 200.0
    assert closed_loop_norm(slow.plant, slow.controller) <= 1.0
    with pytest.raises(ValueError, match="pole_region"):
        largest_weight_parameter(
            _tracking_plant, 1e-3, 1.0, method="riccati", pole_region=disk(0.0, 200.0)
        )


def test_step_verdicts_are_proofs_and_theta_star_is_achievable() -> None:
    # Near θ* the one-shot solves of this plant report levels their X, Y do not satisfy
    # (measured: solver 0.99969 at θ = 0.026536, X, Y prove 1.0019); such a step is decided by
    # the synthesis' level solve or, this plant being regular, a Riccati controller.
    _hinfsyn_or_skip()
    from lmi_design import hinfsyn

    res = largest_weight_parameter(_tracking_plant, 1e-3, 1.0, design=False)
    for s in res.steps:
        assert s.feasible == (s.proven <= 1.0)
    # θ* is achievable, by an independent Glover–Doyle design at θ* (its recomputed norm).
    gp = _tracking_plant(res.theta)
    K = hinfsyn(gp.P, gp.nmeas, gp.ncon, method="riccati").K
    assert closed_loop_norm(gp, K) <= 1.0
    assert res.theta_infeasible / res.theta <= 1 + RTOL
