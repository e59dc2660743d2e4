"""The dead-band-aware break-away integral (mpc.breakaway): every phase against hand-computed values."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mpc.breakaway import BreakawayIntegrator
from mpc.errors import InvalidParameter, NonFiniteInput

DT = 0.01


def _integrator(**kw: float) -> BreakawayIntegrator:
    args: dict = dict(
        sample_time=DT,
        kinetic_force_n=1.0,
        ramp_rate_n_s=1.0,
        force_limit_n=3.0,
        tolerance_m=5e-3,
        stopped_speed_m_s=5e-3,
        kinetic_compensation=0.5,
        restart_fraction=0.8,
        window_samples=10,
        dwell_samples=20,
    )
    args.update(kw)
    return BreakawayIntegrator(**args)


def test_stuck_outside_the_band_ramps_against_the_reference_direction() -> None:
    integ = _integrator()
    forces = [integ.update(0.02, 0.3) for _ in range(120)]
    # No force during the dwell (samples 1..19), then −1 N/s · 10 ms per sample from sample 20.
    assert forces[18] == 0.0
    np.testing.assert_allclose(forces[19:], -DT * np.arange(1, 102), atol=1e-12)
    assert integ.stuck
    # The reference behind the body: the ramp has the other sign.
    integ.reset()
    assert [integ.update(-0.02, 0.3) for _ in range(25)][-1] == pytest.approx(6 * DT)


def test_anti_windup_limit() -> None:
    integ = _integrator(ramp_rate_n_s=10.0, force_limit_n=1.5)
    forces = [integ.update(0.05, 0.0) for _ in range(100)]
    assert min(forces) == -1.5 and forces[-1] == -1.5


def test_inside_the_band_the_force_returns_to_zero_at_the_ramp_rate() -> None:
    integ = _integrator()
    for _ in range(50):  # 31 ramp samples: −0.31 N
        integ.update(0.02, 0.0)
    assert integ.force_n == pytest.approx(-0.31)
    forces = [integ.update(0.001, 0.0) for _ in range(40)]
    np.testing.assert_allclose(forces[:31], -0.31 + DT * np.arange(1, 32), atol=1e-12)
    assert forces[-1] == 0.0


def test_moving_carries_the_under_compensated_coulomb_force() -> None:
    integ = _integrator()
    # 0.05 m/s: 0.5 mm per 10 samples ≥ the 5 mm/s threshold once the window is full.
    forces = [integ.update(0.1, 0.05 * DT * k) for k in range(30)]
    assert forces[9] == 0.0  # window not yet full: not counted as moving
    np.testing.assert_allclose(forces[10:], -0.5, atol=0)
    forces = [integ.update(-0.1, -0.05 * DT * k) for k in range(30)]
    np.testing.assert_allclose(forces[12:], +0.5, atol=0)
    assert not integ.stuck


def test_break_away_level_and_restart_on_the_same_side() -> None:
    integ = _integrator()
    for _ in range(120):
        integ.update(0.05, 0.0)  # ramp to −1.01 N
    level = integ.force_n
    assert level == pytest.approx(-1.01)
    x = 0.0
    for _ in range(20):  # breaks away: moves at 0.1 m/s
        x += 0.1 * DT
        integ.update(0.05 - x, x)
    assert integ.breakaway_force_n == pytest.approx(level)
    assert integ.n_breakaways == 1
    assert integ.force_n == -0.5
    # Stopped again short of the reference: after the dwell, the ramp restarts at 0.8 × level.
    forces = [integ.update(0.02, x) for _ in range(40)]
    stuck_at = next(i for i, f in enumerate(forces) if f != -0.5)
    assert forces[stuck_at] == pytest.approx(0.8 * level - DT)


def test_an_overshoot_restarts_the_ramp_from_zero() -> None:
    integ = _integrator()
    for _ in range(120):
        integ.update(0.05, 0.0)
    x = 0.0
    for _ in range(20):
        x += 0.1 * DT
        integ.update(0.05 - x, x)
    # Stopped past the reference (e < 0): the stored push would drive it further away.
    forces = [integ.update(-0.02, x) for _ in range(60)]
    ramp = [f for f in forces if f != -0.5]
    assert ramp[0] == pytest.approx(DT)  # from zero, toward the reference (positive)
    assert all(b > a for a, b in itertools.pairwise(ramp))


@pytest.mark.parametrize(("error_m", "expected_n"), [(0.03, +0.5), (0.08, -0.5)])
def test_a_break_away_near_the_reference_brakes_along_the_motion(
    error_m: float, expected_n: float
) -> None:
    """Within the 50 mm approach band the model carries +β f_c along v (here +0.5 N)."""
    integ = _integrator(approach_band_m=0.05, approach_brake=0.5)
    for _ in range(120):
        integ.update(error_m, 0.0)
    x, forces = 0.0, []
    for _ in range(20):
        x += 0.1 * DT
        forces.append(integ.update(error_m - x, x))
    assert integ.n_breakaways == 1
    assert integ.approaching is (expected_n > 0)
    np.testing.assert_allclose(forces[-5:], expected_n, atol=0)
    stopped = [integ.update(error_m - x, x) for _ in range(40)]
    assert not integ.approaching
    # Once the move has stopped (after the 10-sample window), the brake is released at once;
    # an ordinary move holds its −κ f_c through the dwell.
    held = stopped[12:19]
    assert held == ([0.0] * 7 if expected_n > 0 else [expected_n] * 7)


@pytest.mark.parametrize(
    ("argument", "value"),
    [
        ("sample_time", 0.0),
        ("kinetic_force_n", -1.0),
        ("ramp_rate_n_s", float("nan")),
        ("force_limit_n", 0.0),
        ("tolerance_m", -1e-3),
        ("stopped_speed_m_s", 0.0),
        ("kinetic_compensation", 1.5),
        ("restart_fraction", -0.1),
        ("window_samples", 0),
        ("dwell_samples", 2.5),
        ("approach_band_m", -0.01),
        ("approach_brake", 2.0),
    ],
)
def test_bad_parameters_name_the_argument(argument: str, value: float) -> None:
    with pytest.raises(InvalidParameter) as info:
        _integrator(**{argument: value})
    assert info.value.argument == argument


def test_non_finite_inputs_are_refused() -> None:
    integ = _integrator()
    with pytest.raises(NonFiniteInput) as info:
        integ.update(float("nan"), 0.0)
    assert info.value.argument == "error_m"
    with pytest.raises(NonFiniteInput):
        integ.update(0.0, float("inf"))


def test_docstring_example() -> None:
    import doctest

    import mpc.breakaway

    result = doctest.testmod(mpc.breakaway, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0 and result.failed == 0


def test_a_dwell_not_longer_than_the_window_is_refused() -> None:
    """Review S3/F5: with ``dwell_samples <= window_samples`` the samples before the window is
    full (no motion measurable yet) made a body moving at 20× the stopped speed from the first
    sample "stuck": it ramped to −0.08 N and recorded that as a break-away at sample 10."""
    for dwell in (3, 10):
        with pytest.raises(InvalidParameter, match="window_samples = 10") as info:
            _integrator(window_samples=10, dwell_samples=dwell)
        assert info.value.argument == "dwell_samples"
    # The shortest admissible dwell: the same moving body never ramps nor breaks away.
    integ = _integrator(window_samples=10, dwell_samples=11)
    forces = [integ.update(0.5 - 0.001 * k, 0.001 * k) for k in range(14)]
    assert forces[:10] == [0.0] * 10 and integ.n_breakaways == 0
    # From sample 10 (window full) it is moving: κ f_c against the motion (hand value −0.5 N).
    assert forces[10:] == [-0.5] * 4
