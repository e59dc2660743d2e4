"""Friction models against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plants import friction
from plants.errors import InvalidParameter


def test_stribeck_regressor_hand_values():
    # v = v_s: e = exp(-1); v = 2 v_s with delta = 2: e = exp(-4); v = -v_s/2, delta = 1: exp(-0.5)
    S = friction.stribeck_regressor([0.01, 0.02, -0.005, 0.0], v_s=0.01, delta=2.0)
    e1, e4, e025 = math.exp(-1.0), math.exp(-4.0), math.exp(-0.25)
    np.testing.assert_allclose(S[0], [e1, 1 - e1, 0.01], rtol=1e-14)
    np.testing.assert_allclose(S[1], [e4, 1 - e4, 0.02], rtol=1e-14)
    np.testing.assert_allclose(S[2], [-e025, -(1 - e025), -0.005], rtol=1e-14)
    np.testing.assert_array_equal(S[3], [0.0, 0.0, 0.0])
    S1 = friction.stribeck_regressor(-0.005, v_s=0.01, delta=1.0)
    np.testing.assert_allclose(S1, [-math.exp(-0.5), -(1 - math.exp(-0.5)), -0.005])


def test_stribeck_regressor_is_vectorised_over_any_shape():
    v = np.linspace(-0.1, 0.1, 24).reshape(2, 3, 4)
    S = friction.stribeck_regressor(v, 0.02, 1.5)
    assert S.shape == (2, 3, 4, 3)
    np.testing.assert_array_equal(S[1, 2, 3], friction.stribeck_regressor(v[1, 2, 3], 0.02, 1.5))


def test_stribeck_friction_limits():
    f = friction.StribeckFriction(f_s=1.5, f_c=1.0, f_v=0.5, v_s=0.02, delta=2.0)
    # MACHA convention: magnitude with the sign of v; the force on the body opposes it.
    assert f.magnitude(1e-9) == pytest.approx(1.5, rel=1e-9)  # break-away at v -> 0+
    assert f.magnitude(1.0) == pytest.approx(1.0 + 0.5 * 1.0, rel=1e-12)  # far: f_c + f_v v
    assert f.force(-1.0) == pytest.approx(1.5)
    np.testing.assert_allclose(f.kinetic_level([0.0, 0.02]), [1.5, 1.0 + 0.5 * math.exp(-1)])
    with pytest.raises(InvalidParameter, match="f_s"):
        friction.StribeckFriction(f_s=0.5, f_c=1.0, f_v=0.0, v_s=0.01)
    with pytest.raises(InvalidParameter, match="v_s"):
        friction.stribeck_regressor(0.1, v_s=0.0, delta=2.0)


def test_macha_rig_uses_the_same_stribeck_law():
    import plants

    rig = plants.Macha()
    p = rig.params
    law = friction.StribeckFriction(p.cart_fs_n, p.cart_fc_n, p.cart_fv_ns_per_m, p.cart_vs_m_s)
    x = np.array([1.0, 0.0, 0.013, 0.0])
    no_dry = rig.with_params(cart_fs_n=0.0, cart_fc_n=0.0, beam_fs_nm=0.0, beam_fc_nm=0.0)
    # Difference in accelerations = Minv[:, 0] * (dry friction force on the cart).
    diff = rig.dynamics(0, x, [0.0]) - no_dry.dynamics(0, x, [0.0])
    _a0, Minv = rig._accelerations(rig._c, x.tolist(), [0.0], [0.0], plants._ops.SCALAR)
    dry_force = -(law.magnitude(0.013) - p.cart_fv_ns_per_m * 0.013)
    np.testing.assert_allclose(diff[2:], [Minv[0][0] * dry_force, Minv[1][0] * dry_force])


def test_coulomb_and_viscous():
    np.testing.assert_array_equal(friction.coulomb_force([-2.0, 0.0, 1.0], 3.0), [3.0, 0.0, -3.0])
    np.testing.assert_array_equal(friction.ViscousFriction(0.5).force([2.0, -4.0]), [-1.0, 2.0])
    with pytest.raises(InvalidParameter, match="coulomb_force_n"):
        friction.CoulombFriction(-1.0)


def test_karnopp_holds_below_breakaway_and_slides_above():
    k = friction.KarnoppFriction(3.0, 4.0, viscous_ns_per_m=0.5, velocity_band_m_s=1e-3)
    np.testing.assert_array_equal(k.force(0.0, [-3.9, 3.9, 6.0]), [3.9, -3.9, -4.0])
    assert k.force(0.1, 100.0) == pytest.approx(-3.0 - 0.05)
    np.testing.assert_array_equal(k.sticks([3.9, 4.1]), [True, False])


def test_lugre_steady_state_and_presliding():
    m = friction.LuGreFriction(1e5, 300.0, 0.4, 3.0, 4.0, 0.01)
    # Steady state: dz/dt = 0 at z_ss, force = -(g(v) + sigma2 v) for v > 0.
    v = 0.02
    z = m.steady_state_bristle(v)
    assert m.bristle_rate(z, v) == pytest.approx(0.0, abs=1e-15)
    g = 3.0 + 1.0 * math.exp(-4.0)
    assert m.force(z, v) == pytest.approx(-(g + 0.4 * v), rel=1e-12)
    assert m.steady_state_force(v) == pytest.approx(-(g + 0.4 * v), rel=1e-12)
    # At rest, a bristle deflection z gives the elastic presliding force -sigma0 z.
    assert m.force(2e-5, 0.0) == pytest.approx(-2.0)
    state = friction.LuGreState(m)
    for _ in range(2000):
        f = state.advance(-0.05, 1e-3)
    assert f == pytest.approx(-m.steady_state_force(0.05), rel=1e-9)


def test_cogging_is_periodic_with_the_pitch():
    c = friction.CoggingForce((3.0, 0.3), period_m=0.05, phases_rad=(0.0, 1.0))
    e = np.linspace(-0.1, 0.1, 41)
    np.testing.assert_allclose(c.force(e + 0.05), c.force(e), atol=1e-12)
    h = 1e-7
    np.testing.assert_allclose(
        c.stiffness(e), (c.force(e + h) - c.force(e - h)) / (2 * h), rtol=1e-6, atol=1e-4
    )
    with pytest.raises(InvalidParameter, match="phases_rad"):
        friction.CoggingForce((1.0, 2.0), 0.05, phases_rad=(0.0,))


def test_backlash_dead_zone_and_no_pull_contact():
    g = friction.GearBacklash(gap_rad=0.02, stiffness_nm_per_rad=1000.0, damping_nms_per_rad=10.0)
    np.testing.assert_allclose(g.contact_torque([0.0, 0.009, 0.011], 0.0), [0.0, 0.0, 1.0])
    # Separating fast: damping would pull, but teeth cannot pull.
    assert g.contact_torque(0.011, -1.0) == 0.0
    assert g.contact_torque(-0.012, 0.0) == pytest.approx(-2.0)
    assert friction.play(0.3, 0.0, 0.1) == pytest.approx(0.2)
    assert friction.play(0.05, 0.0, 0.1) == 0.0  # inside the gap: the load does not move
