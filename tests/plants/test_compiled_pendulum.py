"""The numba-compiled pendulum stepper follows the pure-Python reference stepper exactly.

Each scenario is simulated twice, ``compiled=True`` and ``compiled=False`` (the reference
:class:`plants.stick_slip.StickSlipStepper` / :class:`plants.batch_stepper.BatchStickSlipStepper`),
and must give the same states to 1e-10 and the same event sequence (kind, joint; times,
positions and holding forces to 1e-10). The compiled tests skip, with the reason shown by
``-ra``, when numba is not installed; the fallback tests run either way.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

import plants
from plants import _compiled_pendulum
from plants.errors import StepperFailure
from plants.events import EventKind

TOL = 1e-10

needs_numba = pytest.mark.skipif(
    _compiled_pendulum.kernels() is None,
    reason="numba is not installed: the compiled pendulum path is optional",
)


def _assert_same_events(compiled, reference):
    assert [(e.kind, e.joint) for e in compiled] == [(e.kind, e.joint) for e in reference]
    for a, b in zip(compiled, reference, strict=True):
        assert abs(a.t - b.t) <= TOL
        assert abs(a.position - b.position) <= TOL
        assert abs(a.holding_force - b.holding_force) <= TOL


def _both(rig, x0, u, duration_s, **kw):
    """Advance a compiled and a reference RigSimulation the same way."""
    sims = []
    for compiled in (True, False):
        sim = plants.RigSimulation(rig, x0=x0, compiled=compiled, **kw)
        assert sim.compiled is compiled
        sim.advance(u, duration_s)
        sims.append(sim)
    return sims


@needs_numba
@pytest.mark.parametrize(
    ("form", "x0", "u", "friction", "kinds"),
    [
        # Free motion (no friction at all): a swinging rod on a driven cart. With zero
        # break-away every velocity zero crossing is a reversal (events kept, as in the reference).
        ("voltage", [0.3, 0.0, 0.0, 0.2], [0.5], False, None),
        # Hanging cart launched against Coulomb friction with a push below break-away: stops.
        ("force", [np.pi, 0.0, 0.0, 0.3], [2.0], True, [EventKind.STICK]),
        # Upright, at rest, pushed above break-away: slips at t = 0 (then the rod falls).
        ("force", [0.0, 0.0, 0.0, 0.0], [4.2], True, [EventKind.SLIP]),
        # Moving +x, pushed hard the other way: the velocity crosses zero and reverses.
        ("force", [np.pi, 0.0, 0.0, 0.3], [-6.0], True, [EventKind.REVERSAL]),
    ],
)
def test_open_loop_scenarios_match_the_reference(form, x0, u, friction, kinds):
    rig = plants.CartPendulum(input_form=form)
    fast, ref = _both(rig, x0, u, 1.0, friction=friction)
    assert np.max(np.abs(fast.x - ref.x)) <= TOL
    assert fast.t == ref.t
    _assert_same_events(fast.events, ref.events)
    if kinds is not None:  # the first events (the upright rod falls afterwards)
        assert [e.kind for e in ref.events][: len(kinds)] == kinds
    else:
        assert {e.kind for e in ref.events} <= {EventKind.REVERSAL}


@needs_numba
def test_stuck_cart_stays_exactly_at_rest():
    rig = plants.CartPendulum(input_form="force")
    x0 = [np.pi, 0.0, 0.1, 0.0]
    fast, ref = _both(rig, x0, [0.999 * rig.params.breakaway_force_n], 2.0)
    assert fast.x[2] == 0.1 and fast.x[3] == 0.0  # exactly: no creep
    assert fast.events == ref.events == ()


@needs_numba
def test_stick_then_slip_across_advance_calls():
    # The mode memory carries over between calls: stop, stay, then break away under a bigger
    # push (a SLIP, not a REVERSAL), as in the reference.
    rig = plants.CartPendulum(input_form="force")
    sims = [plants.RigSimulation(rig, x0=[np.pi, 0, 0, 0.3], compiled=c) for c in (True, False)]
    for sim in sims:
        sim.advance([2.0], 1.0)
        sim.advance([5.0], 0.5)
        sim.advance([-5.0], 0.5)
    fast, ref = sims
    assert np.max(np.abs(fast.x - ref.x)) <= TOL
    _assert_same_events(fast.events, ref.events)
    assert [e.kind for e in ref.events][:2] == [EventKind.STICK, EventKind.SLIP]


@needs_numba
def test_many_events_in_one_call_match_the_reference():
    # A swinging rod drags a lightly braked cart to and fro: one advance() call holds more
    # events than the kernel's first event buffer (16 rows, grown on demand).
    rig = plants.CartPendulum(input_form="force").with_params(
        coulomb_force_n=0.2, breakaway_force_n=0.25, pivot_viscous_nms_per_rad=0.0
    )
    fast, ref = _both(rig, [np.pi - 1.5, 0.0, 0.0, 0.0], [0.0], 10.0)
    assert np.max(np.abs(fast.x - ref.x)) <= TOL
    _assert_same_events(fast.events, ref.events)
    assert len(ref.events) > 7


@needs_numba
def test_callable_disturbance_matches_the_reference():
    rig = plants.CartPendulum()

    def pulse(t, x):
        return [8.0 if 0.2 <= t < 0.3 else 0.0]

    sims = [plants.RigSimulation(rig, x0=[np.pi, 0, 0, 0], compiled=c) for c in (True, False)]
    for sim in sims:
        sim.advance([0.0], 1.0, d=pulse)
    assert np.max(np.abs(sims[0].x - sims[1].x)) <= TOL
    _assert_same_events(sims[0].events, sims[1].events)
    assert len(sims[1].events) >= 2  # slips in the pulse, sticks after it


@needs_numba
def test_closed_loop_lqr_matches_the_reference():
    from controllers.state_feedback import pendulum_lqr

    rig = plants.CartPendulum()
    ctrl = pendulum_lqr(rig).controller
    x0 = [0.05, 0.0, 0.0, 0.0]
    fast = plants.simulate(rig, ctrl, 3.0, x0=x0, compiled=True)
    ref = plants.simulate(rig, ctrl, 3.0, x0=x0, compiled=False)
    assert np.max(np.abs(fast.x - ref.x)) <= TOL
    assert np.max(np.abs(fast.u - ref.u)) <= TOL
    _assert_same_events(fast.events, ref.events)
    assert {e.kind for e in ref.events} >= {EventKind.SLIP, EventKind.STICK}


@needs_numba
def test_batch_with_varied_friction_matches_the_reference():
    from controllers.state_feedback import pendulum_lqr

    rig = plants.CartPendulum()
    ctrl = pendulum_lqr(rig).controller
    rng = np.random.default_rng(3)
    B = 12
    fc = rng.uniform(1.0, 5.0, B)
    params = [
        dataclasses.replace(rig.params, coulomb_force_n=f, breakaway_force_n=r * f)
        for f, r in zip(fc, rng.uniform(1.0, 1.6, B), strict=True)
    ]
    X0 = np.zeros((B, 4))
    X0[:, 0] = rng.uniform(-0.05, 0.05, B)
    X0[:, 3] = rng.uniform(-0.1, 0.1, B)
    kw = dict(controller=ctrl, params_batch=params, x0_batch=X0)
    fast = plants.simulate_batch(rig, 1.0, compiled=True, **kw)
    ref = plants.simulate_batch(rig, 1.0, compiled=False, **kw)
    assert np.max(np.abs(fast.x - ref.x)) <= TOL
    for i in range(B):
        _assert_same_events(fast.events[i], ref.events[i])
    assert sum(len(e) for e in ref.events) >= B  # every cart sticks or slips at least once
    # Trajectory i of the batch is the single-trajectory run with its parameters.
    single = plants.simulate(
        rig.with_params(**dataclasses.asdict(params[5])), ctrl, 1.0, x0=X0[5], compiled=True
    )
    # (Equal to rounding: step_batch and step form K e in different orders.)
    assert np.max(np.abs(single.x - fast.x[5])) <= TOL
    _assert_same_events(single.events, fast.events[5])


@needs_numba
def test_batch_open_loop_with_disturbance_callable_matches_the_reference():
    rig = plants.CartPendulum(input_form="force")
    params = [dataclasses.replace(rig.params, breakaway_force_n=f) for f in (3.0, 4.0, 6.0)]
    X0 = np.tile([np.pi, 0.0, 0.0, 0.0], (3, 1))

    def ramp(t, X):
        return np.full((3, 1), 10.0 * t)

    kw = dict(u=[0.0], params_batch=params, x0_batch=X0, disturbance=ramp)
    fast = plants.simulate_batch(rig, 0.8, compiled=True, **kw)
    ref = plants.simulate_batch(rig, 0.8, compiled=False, **kw)
    assert np.max(np.abs(fast.x - ref.x)) <= TOL
    for a, b in zip(fast.events, ref.events, strict=True):
        _assert_same_events(a, b)
    # Break-away in the order of the break-away forces (the ramp reaches 3, 4, 6 N).
    slip_times = [next(e.t for e in ev if e.kind is EventKind.SLIP) for ev in ref.events]
    assert slip_times == sorted(slip_times)


@needs_numba
def test_non_finite_state_raises_stepper_failure():
    # ald^2 overflows: the compiled path raises the documented StepperFailure with the state at
    # the start of the call kept. (The reference meets math.sin(inf) first in this case and
    # raises a bare ValueError: 'math domain error'.)
    rig = plants.CartPendulum(input_form="force")
    x0 = [0.1, 1e200, 0.0, 0.0]
    sim = plants.RigSimulation(rig, x0=x0, compiled=True)
    with pytest.raises(StepperFailure) as info:
        sim.advance([0.0], 0.01)
    assert info.value.t == 0.0 and info.value.x == tuple(x0)
    assert sim.t == 0.0 and sim.x.tolist() == x0
    ref = plants.RigSimulation(rig, x0=x0, compiled=False)
    with pytest.raises((StepperFailure, ValueError)):
        ref.advance([0.0], 0.01)


def test_fallback_without_numba(monkeypatch):
    # As if numba were missing: the reference path serves, compiled=True says what to install.
    monkeypatch.setattr(_compiled_pendulum, "_kernels", None)
    rig = plants.CartPendulum()
    assert not plants.RigSimulation(rig).compiled
    with pytest.raises(ImportError, match="pip install"):
        plants.RigSimulation(rig, compiled=True)
    res = plants.simulate_batch(rig, 0.05, x0_batch=np.zeros((2, 4)))
    assert res.x.shape == (2, 6, 4)


def test_other_rigs_keep_the_reference_path():
    assert not plants.RigSimulation(plants.Tora()).compiled
    with pytest.raises(ValueError, match="CartPendulum"):
        plants.RigSimulation(plants.Macha(), compiled=True)


def test_importing_plants_does_not_import_numba():
    code = "import sys, plants; plants.RigSimulation(plants.Tora()); print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
