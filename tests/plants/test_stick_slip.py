"""Exact stick–slip: bodies at rest below break-away stay exactly at rest; above it they slip."""

from __future__ import annotations

import numpy as np
import pytest

import plants
from plants.events import EventKind


def _hanging_cart():
    # Pendulum hanging down (alpha = pi): a stable configuration, so the cart's friction
    # alone decides whether it moves.
    return np.array([np.pi, 0.0, 0.1, 0.0])


def test_cart_below_breakaway_stays_exactly_at_rest():
    rig = plants.CartPendulum(input_form="force")
    sim = plants.RigSimulation(rig, x0=_hanging_cart())
    sim.advance([0.999 * rig.params.breakaway_force_n], 2.0)
    assert sim.x[2] == 0.1 and sim.x[3] == 0.0  # exactly: no creep
    assert sim.events == ()


def test_cart_above_breakaway_slips_with_coulomb_friction():
    rig = plants.CartPendulum(input_form="force")
    p = rig.params
    sim = plants.RigSimulation(rig, x0=[0.0, 0.0, 0.0, 0.0], friction=True)
    # Upright pendulum, but check only the first 10 ms, before it tips far.
    sim.advance([1.05 * p.breakaway_force_n], 0.001)
    assert sim.x[3] > 0.0
    slip = sim.events[0]
    assert slip.kind is EventKind.SLIP and slip.joint == "cart" and slip.t == 0.0
    # The holding force that was needed (minus the applied force) exceeded the break-away.
    assert abs(slip.holding_force) > p.breakaway_force_n


def test_sliding_block_stops_at_the_analytic_time_and_sticks():
    # Pendulum hanging and massless-free: use a rod of tiny mass so the cart is a block
    # of mass M sliding against Coulomb friction F_c: v(t) = v0 - F_c t / M, stop at M v0 / F_c.
    p = plants.CartPendulumParams(
        rod_mass_kg=1e-9, cart_viscous_ns_per_m=0.0, pivot_viscous_nms_per_rad=0.0
    )
    rig = plants.CartPendulum(p, input_form="force")
    v0 = 0.3
    sim = plants.RigSimulation(rig, x0=[np.pi, 0.0, 0.0, v0])
    sim.advance([0.0], 1.0)
    M = p.cart_mass_kg + p.rod_mass_kg
    t_stop = M * v0 / p.coulomb_force_n
    stick = [e for e in sim.events if e.kind is EventKind.STICK]
    assert len(stick) == 1
    assert stick[0].t == pytest.approx(t_stop, abs=1e-9)  # located within the step
    assert sim.x[2] == pytest.approx(0.5 * v0 * t_stop, rel=1e-9)  # x = v0^2 M / (2 F_c)
    assert sim.x[3] == 0.0
    position = sim.x[2]
    sim.advance([0.5 * p.breakaway_force_n], 1.0)
    assert sim.x[2] == position  # stays exactly at rest


def test_macha_cart_sticks_on_a_slight_slope_and_slides_on_a_steep_one():
    rig = plants.Macha()
    p = rig.params
    # Gravity along the beam M5 g sin(theta) against the cart's break-away f_s (1.5 N):
    # sin(theta) < 1.5 / (2.86 * 9.81) = 0.0535 holds.
    for theta, should_move in ((0.03, False), (0.08, True)):
        x0 = np.array([1.0, theta, 0.0, 0.0])
        sim = plants.RigSimulation(rig, x0=x0)
        sim.advance([rig.holding_force(x0)], 0.5)
        moved = sim.x[0] != 1.0
        assert moved == should_move, theta
    assert np.sin(0.03) * p.cart_mass_kg * p.gravity_m_s2 < p.cart_fs_n


def test_macha_beam_joint_sticks_under_small_torque_imbalance():
    rig = plants.Macha()
    x0 = rig.default_x0
    hold = rig.holding_force(x0)
    # A torque imbalance d*dF below the beam's 8 N m break-away keeps the beam at rest.
    sim = plants.RigSimulation(rig, x0=x0)
    sim.advance([hold + 0.9 * rig.params.beam_fs_nm / rig.params.d_m], 1.0)
    np.testing.assert_array_equal(sim.x, x0)
    sim.advance([hold + 1.2 * rig.params.beam_fs_nm / rig.params.d_m], 0.2)
    assert sim.x[1] > 0.0


def test_oscillator_with_friction_ends_stuck_inside_the_dead_band():
    # TORA on the H-bridge: the spring pulls the cart back; it must come to rest where the
    # spring force is below break-away (plus the cogging residual), with STICK events.
    rig = plants.Tora(variant="hbridge")
    sim = plants.RigSimulation(rig, x0=[0.03, 0, 0, 0, 0, 0])
    sim.advance([0.0], 5.0)
    p = rig.params
    assert sim.x[1] == 0.0
    kinds = {e.kind for e in sim.events if e.joint == "cart"}
    assert EventKind.STICK in kinds and EventKind.REVERSAL in kinds
    residual = p.k_n_per_m * abs(sim.x[0])
    assert residual <= p.cart_breakaway_n + p.cogging_second_harmonic_n + 1e-9


def test_events_are_in_time_order_and_reversals_keep_moving():
    rig = plants.CartPendulum(input_form="force")
    sim = plants.RigSimulation(rig, x0=[np.pi, 0.0, 0.0, 0.0])
    for k in range(20):  # a square wave well above break-away: reversals
        sim.advance([15.0 if k % 2 == 0 else -15.0], 0.1)
    times = [e.t for e in sim.events]
    assert times == sorted(times)
    assert any(e.kind is EventKind.REVERSAL for e in sim.events)


@pytest.mark.parametrize(("dirs", "stuck"), [([1], [False]), ([-1], [False]), ([0], [True])])
def test_fused_pendulum_rk4_equals_the_generic_path(dirs, stuck):
    from plants.stick_slip import StickSlipStepper

    rig = plants.CartPendulum()
    stepper = StickSlipStepper(rig, 1e-3)
    x = [0.4, -1.2, 0.05, 0.0 if stuck[0] else 0.3 * dirs[0]]
    u, d = [2.0], [0.7]
    fused = rig._fused_rk4(rig._c, u, d, dirs, stuck)
    assert fused is not None
    generic = stepper._rk4(stepper._make_rhs(u, d, dirs, stuck), x, 1e-3)
    np.testing.assert_allclose(fused(x, 1e-3), generic, rtol=1e-13, atol=1e-15)


def test_hbridge_gear_backlash_lets_the_motor_cross_the_gap_before_the_arm_moves():
    rig = plants.Tora(variant="hbridge")
    p = rig.params
    sim = plants.RigSimulation(rig)  # all at rest, teeth centred in the gap
    torque = 3.0  # above the gearhead's 1 N m break-away
    sim.advance([torque], 0.01)
    # No contact yet: the arm (and the stuck cart) have not moved at all.
    assert sim.x[2] == 0.0 and sim.x[3] == 0.0 and sim.x[0] == 0.0
    assert 0.0 < sim.x[4] < p.backlash_rad / 2
    # Free flight of the motor side through the half gap: J_m phi'' ~ T - T_c (viscous small).
    Jm = p.motor_inertia_output_kgm2
    t_contact = np.sqrt(2 * (p.backlash_rad / 2) * Jm / (torque - p.gear_coulomb_nm))
    sim.advance([torque], 0.1)
    assert sim.x[2] > 0.0  # after contact the arm turns
    assert 0.005 < t_contact < 0.1


@pytest.mark.parametrize("dt", [5e-4, 1e-3, 2e-3])
def test_release_is_late_by_less_than_one_step(dt):
    # Break-away is checked at step starts only (plants.stick_slip docstring). Here the
    # holding force grows *inside* a step: the cart is stuck under a 3 N push (break-away
    # 4 N) while the rod falls from 0.2 rad and its reaction on the cart grows. The release
    # must come at the first step start after the true crossing t*: 0 <= t - t* < dt.
    # t* from a 1e-5 s step (itself late by < 1e-5 s): 0.45109 s.
    rig = plants.CartPendulum(input_form="force")

    def first_slip(step):
        sim = plants.RigSimulation(rig, x0=[0.2, 0.0, 0.0, 0.0], dt=step)
        sim.advance([3.0], 0.5)
        return next(e.t for e in sim.events if e.kind is EventKind.SLIP)

    t_star = first_slip(1e-5)
    assert abs(t_star - 0.45109) < 2e-5
    late = first_slip(dt) - t_star
    assert -1e-5 <= late < dt + 1e-9
