"""Figures: read back the Figure objects (labels, plotted data) and the PNG files they wrote."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import control
import numpy as np
import pytest

from viz.errors import BadArgument
from viz.figures import (
    comparison_figure,
    limit_cycle_figure,
    singular_value_figure,
    singular_values,
    solve_time_histogram,
    step_response_figure,
    time_response_figure,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _pendulum_run() -> SimpleNamespace:
    t = np.linspace(0.0, 10.0, 1001)
    x = np.column_stack(
        [0.01 * np.sin(t), 0.01 * np.cos(t), 0.005 * np.sin(2 * t), 0.01 * np.cos(2 * t)]
    )
    return SimpleNamespace(
        t=t,
        x=x,
        u=np.sin(t)[:, None],
        d=np.ones((t.size, 1)),
        state_names=("alpha", "alpha_dot", "x", "x_dot"),
        meta={},
    )


def test_step_response_axes_units_and_data(tmp_path: Path) -> None:
    run = _pendulum_run()
    fig = step_response_figure(run, reference=0.1, path=tmp_path / "step.png")
    assert (tmp_path / "step.png").read_bytes()[:8] == PNG_MAGIC
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels == ["x [m]", "alpha [rad]", "u [V]", "d [N]"]
    assert fig.axes[-1].get_xlabel() == "time [s]"
    position, reference = fig.axes[0].get_lines()
    np.testing.assert_array_equal(position.get_ydata(), run.x[:, 2])
    np.testing.assert_array_equal(reference.get_ydata(), np.full(run.t.size, 0.1))
    assert fig.get_suptitle() == "Step response"


def test_time_response_of_chosen_states_and_bad_name() -> None:
    fig = time_response_figure(_pendulum_run(), states=["x_dot"])
    assert fig.axes[0].get_ylabel() == "x_dot [m/s]"
    with pytest.raises(BadArgument, match="state: expected one of"):
        time_response_figure(_pendulum_run(), states=["theta"])


def test_limit_cycle_amplitude_in_the_phase_plot_title(tmp_path: Path) -> None:
    t = np.linspace(0.0, 20.0, 4001)
    e = 0.004 * np.sin(2 * np.pi * t)  # 8 mm peak to peak
    run = SimpleNamespace(
        t=t,
        x=np.column_stack([e, np.gradient(e, t), 0 * t, 0 * t]),
        state_names=("e", "e_dot", "theta", "theta_dot"),
    )
    fig = limit_cycle_figure(run, path=tmp_path / "lc.png")
    ax_t, ax_p = fig.axes
    assert (ax_t.get_ylabel(), ax_p.get_xlabel(), ax_p.get_ylabel()) == (
        "e [m]",
        "e [m]",
        "e_dot [m/s]",
    )
    assert "8.0 mm" in ax_p.get_title()
    phase = ax_p.get_lines()[0]
    assert phase.get_xdata().size == np.count_nonzero(t >= 10.0)
    assert (tmp_path / "lc.png").stat().st_size > 1000


def test_singular_values_peak_is_the_resonance() -> None:
    zeta = 0.1
    G = control.ss(control.tf([1.0], [1.0, 2 * zeta, 1.0]))
    w = np.linspace(0.9, 1.1, 20001)
    # |G| peaks at 1 / (2 zeta sqrt(1 - zeta^2)) at w = sqrt(1 - 2 zeta^2) (second-order system).
    assert singular_values(G, w).max() == pytest.approx(
        1 / (2 * zeta * np.sqrt(1 - zeta**2)), rel=1e-6
    )
    fig = singular_value_figure(G, gamma=5.5)
    ax = fig.axes[0]
    assert (ax.get_xscale(), ax.get_yscale()) == ("log", "log")
    assert ax.get_xlabel() == "frequency [rad/s]" and ax.get_ylabel() == "singular value [-]"
    sigma, gamma_line = ax.get_lines()
    assert max(sigma.get_ydata()) < 5.5 and set(gamma_line.get_ydata()) == {5.5}


def test_singular_values_of_a_mimo_system_match_numpy() -> None:
    rng = np.random.default_rng(3)
    A = -np.eye(3) + 0.1 * rng.standard_normal((3, 3))
    B, C, D = rng.standard_normal((3, 2)), rng.standard_normal((2, 3)), np.zeros((2, 2))
    sys = control.ss(A, B, C, D)
    G = C @ np.linalg.inv(2j * np.eye(3) - A) @ B
    np.testing.assert_allclose(singular_values(sys, [2.0])[0], np.linalg.svd(G, compute_uv=False))


def test_solve_time_histogram_marks_median_and_p99(tmp_path: Path) -> None:
    times = np.arange(1.0, 101.0)
    fig = solve_time_histogram(times, label="OSQP", path=tmp_path / "h.png")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "solve time [µs]"
    median, p99 = (line.get_xdata()[0] for line in ax.get_lines())
    assert median == pytest.approx(50.5) and p99 == pytest.approx(np.percentile(times, 99))
    assert sum(p.get_height() for p in ax.patches) == 100
    with pytest.raises(BadArgument, match="times_us"):
        solve_time_histogram([1.0, np.nan])


def test_comparison_bars_are_ratios_coloured_by_holds() -> None:
    rows = [
        {
            "quantity": "gamma tracking",
            "paper": 0.0334,
            "ours": 0.0334 * 1.02,
            "unit": "-",
            "holds": True,
        },
        {"quantity": "limit cycle", "paper": 0.18, "ours": 0.05, "unit": "m", "holds": False},
        {"quantity": "note only", "paper": None, "ours": 3.0, "unit": "", "holds": None},
    ]
    fig = comparison_figure(rows)
    ax = fig.axes[0]
    bars = ax.patches
    assert len(bars) == 2
    assert bars[0].get_x() == 1.0 and bars[0].get_x() + bars[0].get_width() == pytest.approx(1.02)
    assert bars[1].get_x() + bars[1].get_width() == pytest.approx(0.05 / 0.18)
    assert bars[0].get_facecolor()[:3] != bars[1].get_facecolor()[:3]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["gamma tracking", "limit cycle"]
    assert "2 of 3 rows" in ax.get_title()


def test_trajectory_comparison_puts_each_run_on_one_axis() -> None:
    from viz.figures import trajectory_comparison_figure

    a, b = _pendulum_run(), _pendulum_run()
    b.x = 2 * b.x
    fig = trajectory_comparison_figure({"tracking": a, "combined": b}, title="limit cycles")
    ax = fig.axes[0]
    assert [line.get_label() for line in ax.get_lines()] == ["tracking", "combined"]
    np.testing.assert_array_equal(ax.get_lines()[1].get_ydata(), 2 * a.x[:, 2])
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("time [s]", "x [m]")
    with pytest.raises(BadArgument, match="runs"):
        trajectory_comparison_figure({})


def test_singular_values_of_a_static_gain_array_and_a_transfer_function() -> None:
    import control

    # A 2-D array is the static gain G = D: its singular values at every frequency.
    D = np.array([[3.0, 0.0], [0.0, 0.5]])
    np.testing.assert_allclose(singular_values(D, [0.1, 10.0]), [[3.0, 0.5], [3.0, 0.5]])
    # 1/(s+1) at ω = 1 rad/s: |G| = 1/√2.
    sv = singular_values(control.tf([1.0], [1.0, 1.0]), [1.0])
    assert sv[0, 0] == pytest.approx(1 / np.sqrt(2))
    fig = singular_value_figure(D)
    np.testing.assert_allclose(fig.axes[0].get_lines()[0].get_ydata(), 3.0)


def test_singular_values_of_something_else_names_the_expected_types() -> None:
    with pytest.raises(TypeError, match=r"sys: expected a control.StateSpace.*; got str"):
        singular_value_figure("G")
    with pytest.raises(TypeError, match=r"2-D static gain array; got an array of shape \(3,\)"):
        singular_values(np.ones(3), [1.0])
