"""discretize_controller against control.sample_system and the bilinear map by hand."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from controllers import LTIController
from lmi_design.discretize import DiscretizationError, discretize_controller


def _controller() -> control.StateSpace:
    # Two-state lead/lag with an unstable pole, like an H∞ controller may have.
    return control.ss(
        [[-3.0, 1.0], [0.0, 0.5]], [[1.0, 0.0], [0.5, 1.0]], [[2.0, -1.0]], [[0.1, 0.0]]
    )


def test_tustin_matches_sample_system_and_bilinear_formula() -> None:
    K, dt = _controller(), 0.01
    Kd = discretize_controller(K, dt)
    ref = control.sample_system(K, dt, method="tustin")
    for w in (0.1, 1.0, 30.0, 200.0):
        z = np.exp(1j * w * dt)
        assert np.allclose(Kd(z), ref(z), rtol=1e-12, atol=1e-14)
        # Tustin: Kd(z) = K(s) at s = (2/T)(z − 1)/(z + 1).
        s = 2 / dt * (z - 1) / (z + 1)
        assert np.allclose(Kd(z), K(s), rtol=1e-10)
    # The unstable pole 0.5 maps to (1 + 0.5T/2)/(1 − 0.5T/2).
    zp = (1 + 0.5 * dt / 2) / (1 - 0.5 * dt / 2)
    assert np.min(np.abs(np.linalg.eigvals(Kd.A) - zp)) < 1e-12


def test_prewarp_is_exact_at_the_prewarp_frequency() -> None:
    K, dt, wp = _controller(), 0.02, 60.0
    Kd = discretize_controller(K, dt, prewarp_rad_s=wp)
    ref = control.sample_system(K, dt, method="tustin", prewarp_frequency=wp)
    z = np.exp(1j * wp * dt)
    assert np.allclose(Kd(z), ref(z), rtol=1e-12)
    assert np.allclose(Kd(z), K(1j * wp), rtol=1e-9)


def test_zoh_maps_poles_to_exponentials() -> None:
    K, dt = _controller(), 0.05
    Kd = discretize_controller(K, dt, method="zoh")
    assert np.allclose(
        np.sort_complex(np.linalg.eigvals(Kd.A)), np.sort_complex(np.exp(np.array([-3, 0.5]) * dt))
    )


def test_discrete_controller_runs_in_lti_controller() -> None:
    K = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    dt = 0.01
    ctrl = LTIController(discretize_controller(K, dt, method="zoh"))
    # Unit step into 1/(s + 1), ZOH exact: u_k = 1 − e^{−k T}.
    u = [float(ctrl.step(k * dt, [1.0])[0]) for k in range(5)]
    assert np.allclose(u, [1 - math.exp(-k * dt) for k in range(5)], atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"dt": 0.0}, "dt must be a positive"),
        ({"dt": float("inf")}, "dt must be a positive"),
        ({"dt": 0.01, "prewarp_rad_s": 400.0}, r"prewarp_rad_s must be in \(0, π/dt\)"),
        ({"dt": 0.01, "method": "zoh", "prewarp_rad_s": 10.0}, "only used with method='tustin'"),
        ({"dt": 0.01, "method": "euler"}, "method must be one of"),
    ],
)
def test_bad_arguments_are_named(kwargs, match) -> None:
    with pytest.raises(ValueError, match=match):
        discretize_controller(_controller(), **kwargs)


def test_rejects_discrete_input_and_non_statespace() -> None:
    Kd = discretize_controller(_controller(), 0.01)
    with pytest.raises(ValueError, match="continuous-time"):
        discretize_controller(Kd, 0.01)
    with pytest.raises(TypeError, match=r"control\.StateSpace"):
        discretize_controller(control.tf([1], [1, 1]), 0.01)


def test_error_carries_pole_counts() -> None:
    err = DiscretizationError(1, 0, 0.1)
    assert (err.n_unstable_continuous, err.n_unstable_discrete, err.sample_time_s) == (1, 0, 0.1)
    assert "from 1 to 0" in str(err)
