"""The real-time path of OnlineMPC: the formulation choice, the condensed OSQP preset, the
cheap input checks and the honest fallback label when there is no LQR law."""

from __future__ import annotations

import control
import numpy as np
import pytest

from mpc import CommandSource, NonFiniteInput, OnlineMPC, OSQPSettings, SolveStatus
from mpc.online import CONDENSED_MAX_VARIABLES, choose_formulation
from tests.mpc.models import cart_pendulum, double_integrator
from tests.solver_tolerances import tol

_Q = np.diag([10.0, 0.1, 20.0, 0.1])


def _pendulum(**kw: object) -> OnlineMPC:
    return OnlineMPC(
        cart_pendulum(), 30, _Q, 0.05, u_min=-8.0, u_max=8.0, tracked_outputs=[1], **kw
    )


def test_auto_picks_condensed_unless_too_many_inputs() -> None:
    assert _pendulum().formulation == "condensed"
    soft = _pendulum(x_min=[-0.2, -np.inf, -0.5, -np.inf], x_max=[0.2, np.inf, 0.5, np.inf])
    assert soft.formulation == "condensed" and soft.layout.has_slacks
    hard = _pendulum(
        x_min=[-0.2, -np.inf, -0.5, -np.inf],
        x_max=[0.2, np.inf, 0.5, np.inf],
        state_constraints="hard",
    )
    assert hard.formulation == "condensed"
    long = OnlineMPC(double_integrator(), CONDENSED_MAX_VARIABLES + 1, np.eye(2), 1.0)
    assert long.formulation == "sparse"
    assert choose_formulation(long.spec) == "sparse"
    # The default settings follow the chosen form (module docstring of mpc.osqp_).
    assert _pendulum().settings == OSQPSettings.control(formulation="condensed")
    assert soft.settings == OSQPSettings.control("condensed", soft_state_bounds=True)
    assert soft.settings.polishing and not _pendulum().settings.polishing
    assert OSQPSettings.control(soft_state_bounds=True) == OSQPSettings.control()
    assert OSQPSettings.control(formulation="condensed").alpha == 1.0
    with pytest.raises(Exception, match="formulation"):
        OSQPSettings.control(formulation="dense")
    with pytest.raises(Exception, match="alpha"):
        OSQPSettings(alpha=2.0)


def _saturating_loop(settings: OSQPSettings) -> tuple[np.ndarray, int, OnlineMPC]:
    """Closed loop with setpoint jumps that saturate |u| ≤ 3 N; errors against a tight solve."""
    sys = cart_pendulum()
    kw: dict[str, object] = dict(u_min=-3.0, u_max=3.0, tracked_outputs=[1])
    fast = OnlineMPC(cart_pendulum(), 30, _Q, 0.05, settings=settings, **kw)
    tight = OnlineMPC(
        cart_pendulum(), 30, _Q, 0.05, formulation="sparse", settings=OSQPSettings.tight(), **kw
    )
    x = np.array([0.02, 0.0, 0.0, 0.0])
    errors, saturated = [], 0
    for k in range(240):
        r = [0.15 if (k // 80) % 2 == 0 else -0.15]
        u = fast.step(x, r)
        u_ref = tight.step(x, r)
        errors.append(float(np.max(np.abs(u - u_ref))))
        saturated += int(abs(float(u_ref[0])) >= 3.0 - 1e-9)
        x = sys.A @ x + sys.B @ u
    return np.asarray(errors), saturated, fast


def test_condensed_preset_along_a_saturating_closed_loop() -> None:
    """The real-time preset: right where unsaturated, eps-limited on the saturated transients.

    Measured (mpc.osqp_ docstring): unsaturated steps agree with a tight solve to ~1e-10;
    the saturated transients to the eps = 1e-4 accuracy, 4e-2 N at worst here (the sparse
    preset alpha = 1.6 gave the same); warm-started solves stop at the first check.
    """
    errors, saturated, fast = _saturating_loop(OSQPSettings.control("condensed"))
    assert saturated >= 50  # the loop really exercises active input bounds
    assert np.median(errors) <= tol("OSQP", "u_abs_tight")
    assert errors.max() <= 0.05
    stats = fast.statistics()
    assert stats.source_counts == {"qp": 240}
    assert stats.iterations_median == OSQPSettings.control("condensed").check_termination


def test_condensed_preset_with_tight_eps_meets_the_control_tolerance_everywhere() -> None:
    """Same loop, eps 1e-6: every command within OSQP_CONTROL u0_abs, still 2 iterations."""
    errors, _, fast = _saturating_loop(
        OSQPSettings.control("condensed", eps_abs=1e-6, eps_rel=1e-6)
    )
    assert errors.max() <= tol("OSQP_CONTROL", "u0_abs")
    assert fast.statistics().iterations_median == 2
    assert fast.statistics().n_fallbacks == 0


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_huge_finite_state_is_accepted_and_nan_rejected() -> None:
    """The hot-path finiteness test (one dot product) must not confuse overflow with NaN."""
    mpc = _pendulum()
    u = mpc.step(np.array([1e200, 0.0, 0.0, 0.0]))  # x·x overflows, x is finite
    assert np.isfinite(u).all() and abs(float(u[0])) <= 8.0
    with pytest.raises(NonFiniteInput, match="x must be finite"):
        mpc.step(np.array([0.0, 0.0, np.inf, 0.0]))
    with pytest.raises(NonFiniteInput, match="reference"):
        mpc.step(np.zeros(4), [np.nan])


def _exosystem_mpc(settings: OSQPSettings) -> OnlineMPC:
    """A double integrator driven by a harmonic exosystem in the state (not stabilisable).

    ``x⁺ = A x + B u + E w``, ``w⁺ = S w`` with S a rotation by 0.3 rad per sample: the two
    exosystem modes lie on the unit circle and no input reaches them, so there is no LQR law
    (``spec.lqr is None``) and the terminal weight must be given.
    """
    c, s = np.cos(0.3), np.sin(0.3)
    A = np.block(
        [
            [np.array([[1.0, 0.1], [0.0, 1.0]]), np.array([[0.0, 0.0], [0.1, 0.0]])],
            [np.zeros((2, 2)), np.array([[c, s], [-s, c]])],
        ]
    )
    B = np.array([[0.005], [0.1], [0.0], [0.0]])
    sys = control.ss(A, B, np.eye(4), np.zeros((4, 1)), 0.1)
    return OnlineMPC(
        sys,
        10,
        np.diag([1.0, 0.1, 0.0, 0.0]),
        0.1,
        terminal=np.diag([10.0, 1.0, 0.0, 0.0]),
        u_min=-2.0,
        u_max=2.0,
        settings=settings,
    )


def test_fallback_without_lqr_law_is_labelled_steady_input() -> None:
    starved = OSQPSettings.control(formulation="condensed", max_iter=1, check_termination=1)
    mpc = _exosystem_mpc(starved)
    assert mpc.spec.lqr is None
    x = np.array([0.3, 0.0, 1.0, 0.0])
    sol = mpc.solve(x)  # no plan yet: the last resort at once
    assert sol.status is SolveStatus.MAX_ITER
    assert sol.source is CommandSource.STEADY_INPUT
    # The saturated steady input of the target: u_s = 0 for regulation (w_s = 0).
    np.testing.assert_allclose(sol.u, np.clip(mpc.target.u_s, -2.0, 2.0), atol=0)
    np.testing.assert_allclose(mpc.lqr_command(x), np.clip(mpc.target.u_s, -2.0, 2.0))
    stats = mpc.statistics()
    assert stats.source_counts == {"steady_input": 1}
    assert mpc.events[0].source is CommandSource.STEADY_INPUT


def test_fallback_with_lqr_law_is_still_labelled_lqr() -> None:
    starved = OSQPSettings.control(formulation="condensed", max_iter=1, check_termination=1)
    mpc = _pendulum(settings=starved)
    assert mpc.spec.lqr is not None
    x = np.array([0.05, 0.0, 0.0, 0.0])
    sol = mpc.solve(x)
    assert sol.status is SolveStatus.MAX_ITER and sol.source is CommandSource.LQR
    K = mpc.spec.lqr.K
    expected = np.clip(mpc.target.u_s - K @ (x - mpc.target.x_s), -8.0, 8.0)
    np.testing.assert_allclose(sol.u, expected, rtol=1e-12)
    assert mpc.statistics().source_counts == {"lqr": 1}


def test_polished_solves_print_nothing(capsys: pytest.CaptureFixture[str]) -> None:
    """OSQP's "Polishing not needed" note (printed when nothing is active) stays off stdout."""
    mpc = _pendulum(settings=OSQPSettings.tight())
    assert mpc.formulation == "condensed"
    sol = mpc.solve(np.array([0.001, 0.0, 0.0, 0.0]))  # far from every bound
    assert sol.status is SolveStatus.OPTIMAL and np.max(np.abs(sol.U)) < 1.0
    assert capsys.readouterr().out == ""
