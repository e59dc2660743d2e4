"""Hard end stops: bodies never pass them; impacts reverse the velocity by -e and lose the
energy the impulse law predicts (plants.end_stops)."""

from __future__ import annotations

import numpy as np
import pytest

import plants
from plants.end_stops import DEFAULT_RESTITUTION, EndStop, rig_end_stops
from plants.events import EventKind


def _run(rig, x0, stops, n_steps, u=(0.0,), friction=False):
    sim = plants.RigSimulation(rig, x0=x0, friction=friction, end_stops=stops, compiled=None)
    states = [sim.x]
    for _ in range(n_steps):
        sim.advance(list(u), sim.dt)
        states.append(sim.x)
    impacts = [e for e in sim.events if e.kind is EventKind.IMPACT]
    return np.array(states), impacts, sim


@pytest.mark.parametrize("e", [1.0, DEFAULT_RESTITUTION, 0.0])
def test_pendulum_cart_stops_at_the_track_end(e):
    # Hanging rod, swinging, cart sliding at 1 m/s towards the +0.5 m end (no friction).
    rig = plants.CartPendulum(input_form="force")
    stops = [EndStop("x", -0.5, 0.5, e)]
    X, impacts, _ = _run(rig, [np.pi - 0.1, 0.0, 0.4, 1.0], stops, 300)
    assert X[:, 2].max() <= 0.5 and X[:, 2].min() >= -0.5
    assert len(impacts) == 1 and impacts[0].position == 0.5
    hit = impacts[0]
    k = int(np.floor(hit.t / 1e-3))  # the step holding the impact
    assert 0.098 < hit.t < 0.100 and 1.0 < hit.impact_velocity < 1.05
    # Kinetic energy lost = (1 - e^2)/2 v^2 / Minv_xx at the impact (the generalised impulse);
    # e = 1 conserves it. Minv from the sample before the impact (alpha moves < 1e-4 rad).
    _, Minv = rig._accelerations(rig._c, X[k].tolist(), [0.0], [0.0], plants.rig._ops.SCALAR)
    lost = 0.5 * (1 - e**2) * hit.impact_velocity**2 / Minv[1][1]
    drop = rig.energy(X[k]) - rig.energy(X[k + 1])
    assert abs(drop - lost) <= 2e-3 * max(lost, 1.0) + 1e-9
    if e == 1.0:
        assert abs(rig.energy(X[-1]) - rig.energy(X[0])) < 1e-9 * rig.energy(X[0])


def test_velocity_reverses_by_the_restitution_coefficient():
    # No rod coupling at the impact instant: check the cart velocity right after the stop
    # against -e v (the rod's reaction changes it by less than 1e-3 over the remaining step).
    rig = plants.CartPendulum(input_form="force")
    e = 0.5
    stops = [EndStop("x", -0.5, 0.5, e)]
    x0 = [np.pi, 0.0, 0.49955, 1.0]
    sim = plants.RigSimulation(rig, x0=x0, friction=False, end_stops=stops, dt=1e-4)
    sim.advance([0.0], 5e-4)  # the stop is hit at 0.45 ms, 0.05 ms before the end
    hit = next(ev for ev in sim.events if ev.kind is EventKind.IMPACT)
    assert sim.x[3] == pytest.approx(-e * hit.impact_velocity, rel=2e-3)


def test_macha_cart_stops_at_the_beam_end():
    # The cart on the tilted beam rolls down to x = 0 (the end at the pivot).
    rig = plants.Macha()
    stops = rig_end_stops(rig)
    assert stops[0].state == "x" and stops[0].lower == 0.0
    X, impacts, sim = _run(rig, [0.05, 0.1, -0.3, 0.0], stops, 200)
    assert X[:, 0].min() >= 0.0
    assert impacts and impacts[0].position == 0.0 and impacts[0].impact_velocity < 0
    assert sim.end_stops == stops


def test_end_stops_are_opt_in():
    rig = plants.CartPendulum(input_form="force")
    free = plants.RigSimulation(rig, x0=[np.pi, 0.0, 0.45, 1.0], friction=False)
    free.advance([0.0], 0.2)
    assert free.x[2] > 0.5  # no stops by default: the model runs past the track end
    with pytest.raises(ValueError, match="models only one stop on 'x'"):
        two = [EndStop("x", -0.5, 0.5), EndStop("alpha", -1.0, 1.0)]
        plants.RigSimulation(rig, end_stops=two, compiled=True)
    with pytest.raises(plants.InvalidSignal, match="x0"):
        plants.RigSimulation(rig, x0=[0.0, 0.0, 0.7, 0.0], end_stops=True)
    with pytest.raises(plants.InvalidSignal, match="restitution"):
        EndStop("x", -0.5, 0.5, 1.5)
    traj = plants.simulate(rig, plants.OpenLoop([0.0], 0.01), 0.3, x0=[np.pi, 0, 0.45, 1.0],
                           end_stops=True, friction=False)  # fmt: skip
    kinds = [ev.kind for ev in traj.events]
    assert EventKind.IMPACT in kinds and traj.x[:, 2].max() <= 0.5
    assert traj.meta["end_stops"][0]["restitution"] == DEFAULT_RESTITUTION


needs_numba = pytest.mark.skipif(
    plants._compiled_pendulum.kernels() is None, reason="numba not installed (optional)"
)


@needs_numba
@pytest.mark.parametrize("e", [1.0, DEFAULT_RESTITUTION, 0.0])
def test_compiled_cart_stops_follow_the_reference(e):
    # With friction and a 2 N push: impact, reversal or stick at the stop; e = 0 leaves the
    # cart pressed against it (the rest-at-the-stop branch).
    rig = plants.CartPendulum(input_form="force")
    stops = [EndStop("x", -0.5, 0.5, e)]
    runs = []
    for compiled in (True, False):
        sim = plants.RigSimulation(
            rig, x0=[np.pi - 0.1, 0.0, 0.4, 1.0], end_stops=stops, compiled=compiled
        )
        assert sim.compiled is compiled
        states = []
        for _ in range(50):
            sim.advance([2.0], 0.02)
            states.append(sim.x)
        runs.append((np.array(states), sim.events))
    (xa, ea), (xb, eb) = runs
    np.testing.assert_allclose(xa, xb, rtol=0, atol=1e-10)
    assert [(v.kind, v.joint) for v in ea] == [(v.kind, v.joint) for v in eb]
    assert ea[0].kind is EventKind.IMPACT and ea[0].joint == "x"
    for a, b in zip(ea, eb, strict=True):
        assert abs(a.t - b.t) <= 1e-10 and abs(a.impact_velocity - b.impact_velocity) <= 1e-10
    assert xa[:, 2].max() <= 0.5


@needs_numba
def test_compiled_closed_loop_with_end_stops_equals_the_python_loop():
    # A linear law pushing the cart into its stop (3 V held) from a swinging hanging rod.
    import control

    from controllers import LTIController

    K = control.ss([[0.5]], [[0.0, 0.0, 0.0]], [[0.0]], [[0.0, 0.0, 0.0]], 0.01)
    ctrl = LTIController(K, u_offset=[3.0])

    class Hidden:
        sample_time = 0.01

        def reset(self):
            ctrl.reset()

        def step(self, t, y):
            return ctrl.step(t, y)

    rig = plants.CartPendulum()
    kw = {"x0": [np.pi - 0.2, 0.0, 0.3, 0.0], "end_stops": True}
    a = plants.simulate(rig, ctrl, 2.0, **kw)
    b = plants.simulate(rig, Hidden(), 2.0, **kw)
    assert a.meta["engine"] == "compiled closed loop" and b.meta["engine"] == "compiled physics"
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-12)
    assert [(v.kind, v.t) for v in a.events] == [(v.kind, v.t) for v in b.events]
    assert sum(v.kind is EventKind.IMPACT for v in a.events) >= 1
    assert a.x[:, 2].max() <= 0.5


@needs_numba
def test_batch_with_end_stops_equals_single_runs():
    # Carts pushed towards the stop at different speeds: the parallel compiled closed loop,
    # the batch physics with the law stepped from Python, and single runs all agree.
    import control

    from controllers import LTIController

    K = control.ss([[0.5]], [[0.0, 0.0, 0.0]], [[0.0]], [[0.0, 0.0, 0.0]], 0.01)
    ctrl = LTIController(K, u_offset=[3.0])

    class Hidden:
        sample_time = 0.01

        def reset(self):
            pass

        def step(self, t, y):
            return ctrl.step(t, y)

    rig = plants.CartPendulum()
    X0 = np.array([[np.pi - 0.2, 0.0, 0.3, v] for v in (0.0, 0.5, 1.0)])
    a = plants.simulate_batch(rig, 1.0, controller=ctrl, x0_batch=X0, end_stops=True)
    b = plants.simulate_batch(
        rig, 1.0, controller=[Hidden() for _ in range(3)], x0_batch=X0, end_stops=True
    )
    assert a.meta["engine"] == "compiled closed loop" and b.meta["engine"] == "compiled physics"
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-12)
    for i in range(3):
        one = plants.simulate(rig, ctrl, 1.0, x0=X0[i], end_stops=True)
        np.testing.assert_allclose(a.x[i], one.x, rtol=0, atol=1e-12)
        assert [v.kind for v in a.events[i]] == [v.kind for v in one.events]
    assert all(any(v.kind is EventKind.IMPACT for v in ev) for ev in a.events)
    assert a.x[:, :, 2].max() <= 0.5
    with pytest.raises(plants.InvalidSignal, match="end_stops"):
        plants.simulate_batch(rig, 0.1, x0_batch=X0, end_stops=True, compiled=False)


# ---------------------------------------------------------------- contact (resting on a stop)
def _pressed_run(compiled, u_of_t, x0, t_final, dt=1e-3, stops=True):
    rig = plants.CartPendulum()
    sim = plants.RigSimulation(
        rig, x0=x0, friction=False, end_stops=stops, compiled=compiled, dt=dt
    )
    states = [sim.x]
    for k in range(round(t_final / dt)):
        sim.advance([u_of_t(k * dt)], dt)
        states.append(sim.x)
    return rig, np.array(states), sim.events


@pytest.mark.parametrize("compiled", [False, pytest.param(True, marks=needs_numba)])
def test_cart_pressed_into_its_stop_leaves_the_hanging_rod_at_rest(compiled):
    # Hanging rod at rest, cart at the upper stop, +5 V pushing it in: the stop holds the
    # cart, nothing accelerates, so the rod stays at pi (before the fix the clamped free step
    # gave it the reaction of a cart acceleration that never happened: alpha 3.68 at 0.2 s).
    _, X, events = _pressed_run(compiled, lambda t: 5.0, [np.pi, 0.0, 0.5, 0.0], 0.4)
    assert np.all(X[:, 2] == 0.5) and np.all(X[:, 3] == 0.0)
    assert np.abs(X[:, 0] - np.pi).max() < 1e-12  # sin(pi) = 1.2e-16 drives ~1e-15
    assert np.abs(X[:, 1]).max() < 1e-12
    assert len(events) == 0


@pytest.mark.parametrize("compiled", [False, pytest.param(True, marks=needs_numba)])
def test_cart_leaves_its_stop_when_the_push_reverses(compiled):
    # +5 V for 0.1 s (held at the stop), then -5 V: the contact force turns outward at the
    # step starting at 0.1 s and from then the cart moves exactly as a free cart started
    # from rest there (same state: the hold left the rod at rest), leaving with the free
    # acceleration a = ku u J / (J Mt - (m lc)^2) (rod hanging at rest: no coupling terms).
    rig, X, _ = _pressed_run(
        compiled, lambda t: 5.0 if t < 0.1 - 1e-9 else -5.0, [np.pi, 0.0, 0.5, 0.0], 0.12
    )
    _, free, _ = _pressed_run(compiled, lambda t: -5.0, X[100], 0.02, stops=False)
    assert np.all(X[:101, 2] == 0.5) and np.all(X[:101, 3] == 0.0)
    np.testing.assert_allclose(X[100:], free, rtol=0, atol=1e-14)
    c = rig._c
    a = c.ku * -5.0 * c.J / (c.J * c.Mt - c.mlc**2)
    assert X[101, 2] - 0.5 == pytest.approx(0.5 * a * 1e-6, rel=3e-3)  # back-EMF: 1.5e-3


@pytest.mark.parametrize("compiled", [False, pytest.param(True, marks=needs_numba)])
def test_rod_swings_as_on_a_fixed_pivot_while_the_cart_is_held(compiled):
    # A swinging rod on a cart pushed hard into the stop (10 V): the contact holds all along,
    # the stop does no work (the cart does not move), so the energy is conserved as for a
    # pendulum on a fixed pivot (frictionless), to the RK4 drift.
    rig, X, events = _pressed_run(compiled, lambda t: 10.0, [np.pi - 0.3, 0.0, 0.5, 0.0], 1.0)
    assert np.all(X[:, 2] == 0.5) and np.all(X[:, 3] == 0.0) and len(events) == 0
    E = np.array([rig.energy(x) for x in X])
    assert np.abs(E - E[0]).max() < 1e-9 * E[0]
    assert X[:, 0].min() < np.pi - 0.29 and X[:, 0].max() > np.pi + 0.29  # it swings


@needs_numba
@pytest.mark.parametrize("e", [DEFAULT_RESTITUTION, 0.0])
def test_bounces_ending_in_contact_follow_the_reference(e):
    # Cart thrown at the stop and pushed into it: a bounce series (Zeno, ended by an inelastic
    # impact) then contact; compiled == Python, and after the last impact the cart rests
    # exactly at the stop with the energy only the impacts took (none lost while held: a
    # frictionless rod on a held cart keeps its energy).
    runs = [
        _pressed_run(c, lambda t: 8.0, [np.pi - 0.1, 0.0, 0.45, 0.8], 0.5, stops=[
            EndStop("x", -0.5, 0.5, e)])
        for c in (True, False)
    ]  # fmt: skip
    (rig, xa, ea), (_, xb, eb) = runs
    np.testing.assert_allclose(xa, xb, rtol=0, atol=1e-10)
    assert [v.kind for v in ea] == [v.kind for v in eb]
    np.testing.assert_allclose([v.t for v in ea], [v.t for v in eb], rtol=0, atol=1e-10)
    impacts = [v for v in ea if v.kind is EventKind.IMPACT]
    assert impacts and impacts[-1].t < 0.2
    k = int(np.ceil(impacts[-1].t / 1e-3)) + 1  # a step after the last impact
    assert np.all(xa[k:, 2] == 0.5) and np.all(xa[k:, 3] == 0.0)
    E = np.array([rig.energy(x) for x in xa[k:]])
    assert np.abs(E - E[0]).max() < 1e-9 * E[0]


def test_tora_cart_pressed_into_its_stop_leaves_the_arm_coasting():
    # TORA (ideal, no friction): with the cart held, J theta'' + m l e'' cos(theta) = T_u
    # gives theta'' = 0 for T_u = 0: the arm keeps its angular velocity exactly (up to
    # rounding). F_d = 300 N outweighs the spring's k e at the stop, so the contact holds.
    from plants.end_stops import EndStopStepper

    rig = plants.Tora()
    (stop,) = rig_end_stops(rig)
    stepper = EndStopStepper(rig, 1e-3, [stop])
    x = [stop.upper, 0.0, 0.3, 2.0]
    for k in range(500):
        x = stepper.step(k * 1e-3, x, [0.0], [300.0])
    assert x[0] == stop.upper and x[1] == 0.0
    assert x[3] == pytest.approx(2.0, abs=1e-12) and x[2] == pytest.approx(0.3 + 2.0 * 0.5)
    # With the push reversed (F_d = 0) the spring pulls the cart off the stop.
    x = stepper.step(0.5, x, [0.0], [0.0])
    assert x[0] < stop.upper and x[1] < 0.0
