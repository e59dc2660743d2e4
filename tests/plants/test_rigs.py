"""Parameter sources, parameter validation, the registry and the rigs' static equilibria."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import plants
from plants import CartPendulumParams, MachaParams, ToraParams

PARAM_CLASSES = [CartPendulumParams, MachaParams, ToraParams]


@pytest.mark.parametrize("cls", PARAM_CLASSES)
def test_every_parameter_states_its_source_and_unit(cls):
    for f in dataclasses.fields(cls):
        assert f.metadata.get("source", "").strip(), f"{cls.__name__}.{f.name} has no source"
        assert f.metadata.get("unit", "").strip(), f"{cls.__name__}.{f.name} has no unit"


@pytest.mark.parametrize(
    ("cls", "field", "value"),
    [
        (CartPendulumParams, "cart_mass_kg", -2.0),
        (CartPendulumParams, "rod_length_m", 0.0),
        (CartPendulumParams, "coulomb_force_n", float("nan")),
        (MachaParams, "beam_inertia_kgm2", -1.0),
        (MachaParams, "cart_vs_m_s", 0.0),
        (ToraParams, "M_bar_kg", -20.0),
        (ToraParams, "k_n_per_m", float("inf")),
    ],
)
def test_non_physical_parameters_are_rejected_naming_the_field(cls, field, value):
    with pytest.raises(plants.InvalidParameter, match=field) as info:
        cls(**{field: value})
    assert info.value.field == field
    assert isinstance(info.value, ValueError)


def test_breakaway_below_coulomb_is_rejected():
    with pytest.raises(plants.InvalidParameter, match="breakaway_force_n"):
        CartPendulumParams(coulomb_force_n=5.0, breakaway_force_n=4.0)
    with pytest.raises(plants.InvalidParameter, match="cart_fs_n"):
        MachaParams(cart_fs_n=0.5, cart_fc_n=1.0)


def test_tora_mass_matrix_must_be_positive_definite():
    with pytest.raises(plants.InvalidParameter, match="ml_kgm"):
        ToraParams(ml_kgm=4.0)  # (m l)^2 = 16 > M_bar J = 11.3


def test_get_rig_builds_each_rig_and_lists_valid_names_on_error():
    assert isinstance(plants.get_rig("pendulum"), plants.CartPendulum)
    assert isinstance(plants.get_rig("macha"), plants.Macha)
    assert plants.get_rig("tora", variant="hbridge").n_states == 6
    with pytest.raises(plants.UnknownRig, match="macha, pendulum, tora") as info:
        plants.get_rig("segway")
    assert info.value.name == "segway"


def test_common_attributes_are_consistent():
    for name in ("pendulum", "macha", "tora"):
        rig = plants.get_rig(name)
        assert len(rig.state_units) == rig.n_states == len(rig.default_x0)
        assert len(rig.input_units) == rig.n_inputs
        assert len(rig.disturbance_units) == rig.n_disturbances
        assert len(rig.output_units) == rig.n_outputs
        lo, hi = rig.input_limits
        assert lo.shape == hi.shape == (rig.n_inputs,) and np.all(lo < hi)
        assert dataclasses.is_dataclass(rig.geometry)


def test_limits_come_from_the_papers():
    pend, macha, tora = (plants.get_rig(n) for n in ("pendulum", "macha", "tora"))
    assert pend.state_limits["alpha"][1] == pytest.approx(np.radians(15.0))
    assert pend.input_limits[1][0] == 10.0
    assert plants.CartPendulum(input_form="force").input_limits[1][0] == 50.0
    assert macha.input_limits[1][0] == 350.0 and macha.state_limits["theta"] == (-0.5, 0.5)
    assert macha.state_limits["x"] == (0.0, 2.2)
    # T = g_r k_T k_A u = 113 * 0.0603 * 1.6 * 10 V = 109.0 N m
    assert tora.input_limits[1][0] == pytest.approx(113 * 0.0603 * 1.6 * 10, rel=1e-3)


def test_equilibria():
    pend = plants.CartPendulum()
    np.testing.assert_array_equal(pend.dynamics(0, np.zeros(4), [0.0]), np.zeros(4))
    macha = plants.Macha()
    x0 = np.array([0.7, 0.0, 0.0, 0.0])
    # Hand value: F2 = g (M5 x + M3 L1) / d = 9.81 (2.86*0.7 + 18*0.72) / 1.44 = 101.93 N
    assert macha.holding_force(x0) == pytest.approx(9.81 * (2.86 * 0.7 + 18 * 0.72) / 1.44)
    np.testing.assert_allclose(macha.dynamics(0, x0, [macha.holding_force(x0)]), 0, atol=1e-12)
    tora = plants.Tora()
    # A static force F_d is balanced by the spring at e = F_d / k.
    np.testing.assert_allclose(tora.dynamics(0, [0.01, 0, 0, 0], [0.0], [5.0]), 0, atol=1e-12)


def test_pendulum_voltage_form_is_force_form_with_gain_and_back_emf():
    v, f = plants.CartPendulum(), plants.CartPendulum(input_form="force")
    p = v.params
    x = np.array([0.1, 0.2, 0.0, 0.3])
    force = p.force_gain_n_per_v * 2.0 - p.back_emf_damping_ns_per_m * x[3]
    np.testing.assert_allclose(v.dynamics(0, x, [2.0]), f.dynamics(0, x, [force]), rtol=1e-12)


def test_bad_signals_are_rejected_naming_the_argument():
    rig = plants.CartPendulum()
    with pytest.raises(plants.InvalidSignal, match=r"x must be shape \(4,\); got shape \(3,\)"):
        rig.dynamics(0, np.zeros(3), [0.0])
    with pytest.raises(plants.InvalidSignal, match="u must be finite"):
        rig.dynamics(0, np.zeros(4), [np.nan])
    with pytest.raises(plants.InvalidSignal, match="x must be finite"):
        rig.linearize([0, np.inf, 0, 0], [0.0])
    with pytest.raises(plants.InvalidSignal, match=r"d must be shape \(1,\)"):
        rig.linearize(np.zeros(4), [0.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="input_form"):
        plants.CartPendulum(input_form="current")
    with pytest.raises(TypeError, match="MachaParams"):
        plants.Macha(params=CartPendulumParams())


def test_hbridge_low_level_loop_terms():
    rig = plants.Tora(variant="hbridge")
    p = rig.params
    x = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    # The linear motor saturates at k_F * 10 V = 744 N: more disturbance force adds nothing.
    limit = p.cart_force_gain_n_per_v * p.cart_amplifier_limit_v
    np.testing.assert_array_equal(
        rig.dynamics(0, x, [0.0], [5000.0]), rig.dynamics(0, x, [0.0], [limit])
    )
    assert not np.array_equal(
        rig.dynamics(0, x, [0.0], [700.0]), rig.dynamics(0, x, [0.0], [limit])
    )
    # At a quarter cogging pitch the residual (true minus compensated) cogging is the second
    # harmonic, sin(pi) = 0 there; at an eighth pitch it is its peak 0.3 N.
    e8 = p.cogging_period_m / 8
    ideal_spring = rig.with_params(cogging_amplitude_n=0.0, cogging_second_harmonic_n=0.0)
    xa = np.array([e8, 0, 0, 0, 0, 0])
    diff = rig.dynamics(0, xa, [0.0]) - ideal_spring.dynamics(0, xa, [0.0])
    _a0, Minv = rig._accelerations(rig._c, xa.tolist(), [0.0], [0.0], plants._ops.SCALAR)
    np.testing.assert_allclose(diff[1], Minv[0][0] * p.cogging_second_harmonic_n, rtol=1e-9)


def test_tora_motor_side_encoder_measures_phi_before_the_backlash():
    rig = plants.Tora(variant="hbridge", arm_encoder="motor")
    assert rig.output_names == ("e", "e_dot", "phi", "phi_dot")
    x = np.array([0.01, 0.02, 0.3, 0.4, 0.31, 0.5])
    np.testing.assert_array_equal(rig.output(x), x[[0, 1, 4, 5]])
    C = np.asarray(rig.linearize(np.zeros(6), [0.0]).C)
    np.testing.assert_array_equal(C, np.eye(6)[[0, 1, 4, 5]])
    # The option survives the derived rigs, and the meta records it.
    assert rig.with_params(k_n_per_m=400.0).arm_encoder == "motor"
    assert rig.frictionless().arm_encoder == "motor"
    # 3 N m (above the gear's 1 N m break-away), reversed at 0.25 s: the motor side leads the
    # arm by the half gap (+ the contact's compliance) one way, then the other; y holds phi.
    torque = lambda t: [3.0 if t < 0.25 else -3.0]  # noqa: E731
    ctrl = type("Tq", (), {"sample_time": 0.01, "reset": lambda s: None,
                           "step": lambda s, t, y: torque(t)})()  # fmt: skip
    traj = plants.simulate(rig, ctrl, 0.5)
    assert traj.meta["arm_encoder"] == "motor"
    np.testing.assert_array_equal(traj.y[:, 2], traj.x[:, 4])
    gap = rig.params.backlash_rad / 2
    lead = (traj.x[:, 4] - traj.x[:, 2]) / gap
    assert 1.0 < lead[20] < 1.1 and -1.1 < lead[-1] < -1.0


def test_tora_motor_encoder_needs_the_hbridge_variant():
    with pytest.raises(ValueError, match="arm_encoder='motor' needs variant='hbridge'"):
        plants.Tora(arm_encoder="motor")
    with pytest.raises(ValueError, match="arm_encoder must be"):
        plants.Tora(variant="hbridge", arm_encoder="shaft")
    assert plants.Tora(variant="hbridge").output_state_index == (0, 1, 2, 3)
