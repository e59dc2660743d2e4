"""The carried trigonometry of the fast pendulum kernels against libm over long trajectories.

Between fresh :func:`~plants._fast_trig.sincos` evaluations (every
:data:`~plants._fast_pendulum_kernels.ANCHOR_STEPS` steps, and after events, reversals and
large increments) the sine and cosine of the rod angle are carried from step to step by one
:func:`~plants._fast_trig.rotate` by the angle's increment. The carried values must stay
within 4 eps (absolute) of ``math.sin`` / ``math.cos`` of the angle actually reached. Each
rotation rounds its result once or twice (up to ~eps/2 absolute for a value near 1; its
truncation is ~1e-19), so up to ``ANCHOR_STEPS - 1`` = 9 of them on top of sincos's 2 ulp
could in the worst case reach ~5.5 eps; the roundings do not all line up, and on these
trajectories the largest error is 2.5 eps (4 eps leaves room; without the re-anchoring the
spinning rod's error reaches 9 eps in 10 s and keeps growing as a random walk).
Both carriers are checked: the scalar step (:func:`~plants._fast_pendulum_kernels.step_from`,
the serial kernels' loop) and the lane kernel's rows (``SK``, ``CK``), each on trajectories
that swing through every quadrant, spin, stick and slip.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import plants
from plants import _compiled_pendulum

pytestmark = pytest.mark.skipif(
    _compiled_pendulum.kernels() is None,
    reason="numba is not installed: the fast kernels are optional",
)

EPS = float(np.finfo(float).eps)
DT = 1e-3


@pytest.fixture(scope="module")
def fk():
    from plants import _fast_pendulum_kernels

    return _fast_pendulum_kernels


def _constants(fk, **fields):
    rig = plants.CartPendulum()
    if fields:
        import dataclasses

        rig = plants.CartPendulum(dataclasses.replace(rig.params, **fields))
    return fk.lane_constants(_compiled_pendulum.pendulum_constants(rig))


def _serial_errors(fk, c, x0, forces, n_steps):
    """Run ``step_from`` as the serial kernels do; max |carried - libm| and step counts."""
    from plants._pendulum_kernels import EVENT_COLUMNS, OK, UNKNOWN

    al, ald, xp, xd = x0
    mem = UNKNOWN
    ev = np.empty((8 * n_steps + 16, EVENT_COLUMNS))
    ne = 0
    s = co = 0.0
    worst = 0.0
    carried = 0
    for k in range(n_steps):
        if k % fk.ANCHOR_STEPS == 0:
            s, co = fk._trig(al)
        else:
            carried += 1
            worst = max(worst, abs(s - math.sin(al)), abs(co - math.cos(al)))
        force = forces[(k // 200) % len(forces)]
        al, ald, xp, xd, mem, ne, code, _t, s, co = fk.step_from(
            c, al, ald, xp, xd, force, k * DT, DT, mem, ev, ne, 0, s, co
        )
        assert code == OK
    return worst, carried, ne, al


def test_serial_carry_stays_within_4_eps_of_libm(fk):
    # The rod falls from near upright and swings through all quadrants for 20 s while the
    # cart is pushed back and forth around its break-away force: slides, stops, sticks,
    # breaks away (events re-anchor the trigonometry).
    c = _constants(fk)
    forces = [0.0, 6.0, -6.0, 2.0, -9.0, 0.5]
    worst, carried, ne, _ = _serial_errors(fk, c, (0.3, 0.0, 0.0, 0.0), forces, 20_000)
    assert carried >= 0.85 * 20_000  # most steps ran on carried values
    assert ne >= 10  # stick-slip events happened
    assert worst <= 4 * EPS, worst


def test_serial_carry_on_a_spinning_frictionless_rod(fk):
    # A rod on a frictionless cart spun at 25 rad/s (increments up to 0.025 rad a step),
    # slowed by its joint damping: it still turns more than 5 revolutions in 10 s, the angle
    # is never reduced.
    c = _constants(fk, coulomb_force_n=0.0, breakaway_force_n=0.0)
    worst, carried, _ne, al = _serial_errors(fk, c, (0.0, 25.0, 0.0, 0.0), [0.0], 10_000)
    assert abs(al) > 10 * math.pi
    assert carried >= 0.89 * 10_000
    assert worst <= 4 * EPS, worst


def test_lane_carry_stays_within_4_eps_of_libm(fk):
    # 64 lanes stepped the way the closed-loop batch steps them (sincos every ANCHOR_STEPS
    # steps, carried between; flagged lanes re-stepped by step_from from their start trig):
    # after every step each lane's carried rows are within 4 eps of libm at its angle.
    from plants._pendulum_kernels import EVENT_COLUMNS, UNKNOWN

    W = fk.LANE_WIDTH
    L = np.zeros((fk.LANE_ROWS, W))
    Lf = L.reshape(-1)
    rng = np.random.default_rng(5)
    base = _compiled_pendulum.pendulum_constants(plants.CartPendulum())
    for j in range(W):
        row = base.copy()
        row[8] = rng.uniform(0.5, 5.0)  # Coulomb force [N]
        row[9] = 1.3 * row[8]  # break-away force [N]
        for r, v in enumerate(fk.lane_constants(row)):
            L[fk.CONST0 + r, j] = v
    L[fk.AL] = rng.uniform(-3.0, 3.0, W)
    L[fk.ALD] = rng.uniform(-30.0, 30.0, W)
    L[fk.XD] = np.where(np.arange(W) % 3 == 0, 0.0, rng.uniform(-0.5, 0.5, W))
    L[fk.MEM] = UNKNOWN
    ev = np.empty((64, EVENT_COLUMNS))
    worst = 0.0
    flagged_total = 0
    for k in range(3000):
        L[fk.FORCE] = 8.0 * np.sin(0.002 * k + np.arange(W))  # slowly varying pushes [N]
        q = k % fk.ANCHOR_STEPS
        flagged = fk.lane_step_flat(Lf, DT) if q == 0 else fk.lane_step_carried_flat(Lf, DT)
        flagged_total += flagged
        for j in np.flatnonzero(L[fk.SPECIAL] != 0.0):
            c = tuple(float(v) for v in L[fk.CONST0 : fk.CONST0 + 11, j])
            if q == 0:
                s, co = fk._trig(L[fk.OLD, j])
            else:
                s, co = L[fk.S0, j], L[fk.C0, j]
            al, ald, xp, xd, mem, _ne, _code, _t, se, ce = fk.step_from(
                c, L[fk.OLD, j], L[fk.OLD + 1, j], L[fk.OLD + 2, j], L[fk.OLD + 3, j],
                L[fk.FORCE, j], k * DT, DT, int(L[fk.OLD + 4, j]), ev, 0, j, s, co,
            )  # fmt: skip
            L[fk.AL, j], L[fk.ALD, j], L[fk.XP, j], L[fk.XD, j], L[fk.MEM, j] = (
                al, ald, xp, xd, mem
            )  # fmt: skip
            L[fk.SK, j], L[fk.CK, j] = se, ce
        sin_err = np.abs(L[fk.SK] - np.array([math.sin(a) for a in L[fk.AL]]))
        cos_err = np.abs(L[fk.CK] - np.array([math.cos(a) for a in L[fk.AL]]))
        worst = max(worst, float(sin_err.max()), float(cos_err.max()))
    assert np.all(np.isfinite(L[: fk.MEM + 1]))
    assert flagged_total > 0  # events / reversals were re-stepped (and re-anchored)
    assert flagged_total < 0.2 * 3000 * W  # the carried common case dominates
    assert worst <= 4 * EPS, worst
