"""The MPC-on-the-rigs study (frictionlab.reproductions.mpc), quick mode: claims that must hold."""

from __future__ import annotations

import json
import math

import pytest

from frictionlab.output import to_jsonable


@pytest.fixture(scope="module")
def study() -> tuple[dict, dict]:
    from frictionlab.reproductions.mpc import run

    artifacts: dict = {}
    return run(quick=True, artifacts=artifacts), artifacts


def test_result_is_json_ready_with_comparison_rows(study: tuple[dict, dict]) -> None:
    result, _ = study
    json.dumps(to_jsonable(result))
    rows = result["comparison"]
    assert len(rows) >= 7
    for row in rows:
        assert set(row) == {"quantity", "paper", "ours", "unit", "holds", "note"}
        assert math.isfinite(row["ours"])


def test_pendulum_friction_handling_beats_plain_mpc(study: tuple[dict, dict]) -> None:
    pend = study[0]["pendulum"]
    plain = pend["plain"]["limit_cycle_mm"]
    # Offset-free estimation and Coulomb feedforward both shrink the friction limit cycle.
    assert pend["offset_free"]["limit_cycle_mm"] < 0.25 * plain
    assert pend["feedforward"]["limit_cycle_mm"] < 0.75 * plain
    # (The mean-position "static error" of a limit-cycling loop is not compared: with a
    # 180 mm cycle its mean can land anywhere near the setpoint.)
    assert pend["offset_free"]["static_error_mm"] < 5.0
    for variant in ("plain", "offset_free", "feedforward"):
        assert pend[variant]["alpha_peak_deg"] < 15.0  # the pendulum stays up
        assert pend[variant]["fallbacks"] == 0


def test_tora_exosystem_model_attenuates_the_harmonic_disturbance(study: tuple[dict, dict]) -> None:
    tora = study[0]["tora"]
    for amplitude in (15, 25):
        exo = tora[f"A{amplitude}_exosystem"]
        blind = tora[f"A{amplitude}_blind"]
        assert exo["cart_amplitude_mm"] < 0.3 * blind["cart_amplitude_mm"]
        assert exo["torque_peak_nm"] <= tora["torque_limit_nm"] + 1e-9
        assert exo["theta_peak_rad"] < 1.0  # no arm spin-up
        assert exo["fallbacks"] == 0
        # Penalising u − Γ w instead of u removes most of the residual (8 s runs: 1.68 → 0.22
        # mm at 15 N, 3.27 → 1.15 mm at 25 N); the quick run must show at least a halving.
        biased = tora[f"A{amplitude}_exosystem_zero_input_target"]
        assert exo["cart_amplitude_mm"] < 0.5 * biased["cart_amplitude_mm"]


def test_macha_study_reports_every_seed_and_artifacts_are_trajectories(
    study: tuple[dict, dict],
) -> None:
    from frictionlab.reproductions.mpc import MPCStudyChoices
    from plants import Trajectory

    result, artifacts = study
    macha, c = result["macha"], MPCStudyChoices()
    assert macha["seeds"] == list(c.macha_quick_seeds)
    assert macha["variants"] == list(c.macha_quick_variants)
    for variant in c.macha_quick_variants:
        runs = macha[variant]["per_seed"]
        assert [r["seed"] for r in runs] == list(c.macha_quick_seeds)
        for r in runs:
            assert r["force_peak_n"] <= 350.0 + 1e-9  # the MPC's input bound
            if r["left_limits"]:
                assert r["static_error_mm"] is None  # a failure is not a number
            else:
                assert r["theta_peak_rad"] <= 0.5
                assert math.isfinite(r["static_error_mm"])
        kept = [r["static_error_mm"] for r in runs if not r["left_limits"]]
        assert macha[variant]["failures"] == len(runs) - len(kept)
        assert macha[variant]["static_error_worst_mm"] == max(kept)
    assert "pendulum_mpc_offset_free" in artifacts and "tora_mpc_A25_exosystem" in artifacts
    assert "macha_mpc_breakaway" in artifacts
    assert all(isinstance(t, Trajectory) for t in artifacts.values())


def test_macha_breakaway_integral_beats_plain_mpc_over_the_seeds(
    study: tuple[dict, dict],
) -> None:
    """Issue 4: friction compensation beats plain MPC on MACHA's static error, every seed kept.

    Plain MPC stops where its tilt falls below the cart's break-away angle (≈ 60 mm short on
    seeds 1 and 3, 2.5 mm on seed 2 by luck); the break-away integral pushes on until the cart
    stops inside its ±10 mm band.
    """
    from frictionlab.reproductions.mpc import MPCStudyChoices

    macha, c = study[0]["macha"], MPCStudyChoices()
    plain, comp = macha["plain"], macha["breakaway"]
    assert comp["failures"] == 0
    assert comp["static_error_median_mm"] < plain["static_error_median_mm"]
    assert comp["static_error_worst_mm"] < plain["static_error_worst_mm"]
    band_mm = 1e3 * c.macha_breakaway_tolerance_m
    for run in comp["per_seed"]:
        # Settled inside the band (the reference is within 0.2 mm of the target in the window).
        assert run["static_error_mm"] <= band_mm + 0.5
        assert run["fallbacks"] == 0
    row = next(r for r in study[0]["comparison"] if "break-away integral" in r["quantity"])
    assert row["holds"] is True


def test_left_limits_flags_the_beam_angle_and_leaving_the_beam() -> None:
    import numpy as np

    import plants
    from frictionlab.reproductions.mpc import left_limits

    rig = plants.Macha()  # |θ| ≤ 0.5 rad, beam 0 ≤ x ≤ 2.2 m
    inside = np.array([[1.1, 0.0, 0, 0], [1.9, -0.49, 0, 0], [2.19, 0.49, 0, 0]])
    assert not left_limits(rig, inside)
    for bad in ([1.5, 0.51, 0, 0], [1.5, -0.6, 0, 0], [2.21, 0.0, 0, 0], [-0.01, 0.0, 0, 0]):
        assert left_limits(rig, np.vstack([inside, bad]))
    assert left_limits(rig, np.vstack([inside, [np.nan, 0.0, 0, 0]]))


def test_macha_summary_leaves_failed_runs_out_of_the_statistics() -> None:
    from frictionlab.reproductions.mpc import _summary

    def run(seed: int, err: float | None, ripple: float | None) -> dict:
        return {
            "seed": seed,
            "left_limits": err is None,
            "static_error_mm": err,
            "cart_ripple_mm": ripple,
            "theta_peak_rad": 0.1 if err is not None else 4.0,
            "force_peak_n": 100.0,
            "step_median_us": 200.0,
            "fallbacks": 0,
        }

    s = _summary([run(1, 60.0, 0.0), run(2, 2.5, 1.0), run(3, None, None), run(4, 45.0, 3.0)])
    assert s["failures"] == 1 and s["runs"] == 4
    assert s["static_error_median_mm"] == 45.0 and s["static_error_worst_mm"] == 60.0
    assert s["cart_ripple_worst_mm"] == 3.0 and s["theta_peak_rad"] == 4.0
    none = _summary([run(1, None, None)])
    assert none["static_error_median_mm"] is None and none["failures"] == 1


def test_regulator_manifold_solves_the_discrete_francis_equations() -> None:
    import numpy as np

    import plants
    from frictionlab.reproductions.mpc import _tora_models, regulator_manifold, regulator_solution

    _, aug = _tora_models(plants.Tora(), 0.01, 2.0 * math.pi)
    Pi = regulator_manifold(aug, n_x=4, tracked_state=0)
    A_full, B_full = np.asarray(aug.A), np.asarray(aug.B)
    A, E, S, B = A_full[:4, :4], A_full[:4, 4:], A_full[4:, 4:], B_full[:4]
    # Γ from the residual of Π S = A Π + B Γ + E must exist: the residual lies in span(B).
    residual = Pi @ S - A @ Pi - E
    Gamma = np.linalg.lstsq(B, residual, rcond=None)[0]
    np.testing.assert_allclose(B @ Gamma, residual, atol=1e-10)
    np.testing.assert_allclose(Pi[0], 0.0, atol=1e-12)  # zero cart error on the manifold
    Pi2, Gamma2 = regulator_solution(aug, n_x=4, tracked_state=0)
    np.testing.assert_array_equal(Pi2, Pi)
    np.testing.assert_allclose(Gamma2, Gamma, rtol=1e-9, atol=1e-12)


def test_tora_exosystem_mpc_on_the_manifold_plans_the_regulator_input() -> None:
    """From (Π w, w) the exosystem MPC of the study plans u_k = Γ Sᵏ w at zero cost."""
    import numpy as np

    import plants
    from frictionlab.reproductions.mpc import MPCStudyChoices, _tora_models, regulator_solution
    from mpc import OnlineMPC, OSQPSettings, solve_lqr

    c = MPCStudyChoices()
    plain, aug = _tora_models(plants.Tora(), c.tora_sample_time_s, 2.0 * math.pi)
    Q, R = np.diag(c.tora_q), np.array([[c.tora_r]])
    Pi, Gamma = regulator_solution(aug, n_x=4, tracked_state=0)
    E = np.hstack([np.eye(4), -Pi])
    P = solve_lqr(np.asarray(plain.A), np.asarray(plain.B), Q, R).P
    mpc = OnlineMPC(
        aug,
        c.tora_horizon,
        E.T @ Q @ E,
        R,
        terminal=E.T @ P @ E,
        input_target_gain=np.hstack([np.zeros((1, 4)), Gamma]),
        u_min=-109.0,
        u_max=109.0,
        settings=OSQPSettings.tight(),
    )
    w = np.array([0.0, 15.0])  # the study's w(0) = (0, A)
    sol = mpc.solve(np.concatenate([Pi @ w, w]))
    S = np.asarray(aug.A)[4:, 4:]
    expected = [float((Gamma @ np.linalg.matrix_power(S, k) @ w)[0]) for k in range(40)]
    np.testing.assert_allclose(sol.U[:, 0], expected, atol=1e-5)
    assert abs(sol.cost) < 1e-6 * max(1.0, float(np.abs(expected).max()) ** 2)
