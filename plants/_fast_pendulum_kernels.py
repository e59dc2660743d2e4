"""The cart-pendulum's exact stick–slip step with fast trigonometry, scalar and in lanes.

The algorithm of :mod:`plants._pendulum_kernels` (mode selection at the step start, RK4 with
the mode frozen, Illinois regula falsi on a velocity reversal, events), with four changes that
move results only by rounding (a few ulp per step; the tests bound the difference to the
pure-Python reference):

1. trigonometry: :func:`plants._fast_trig.rotate` for the three later RK4 stages, and for
   the step-start angle's sine and cosine either one :func:`plants._fast_trig.sincos` (at
   every :data:`ANCHOR_STEPS`-th step of a run, after an event, a velocity reversal or an
   angle increment beyond :data:`~plants._fast_trig.DELTA_MAX`) or the previous step's end
   values carried by one ``rotate`` by the angle's increment (:func:`carry`,
   :func:`step_from`, :func:`lane_step_carried_flat`); libm / full reduction only when an
   angle or a stage increment is out of their range. Carrying saves a ``sincos`` (~100
   instructions) for a ``rotate`` (~25) in 9 of 10 steps: the B = 1000 x 1 s closed-loop
   batch's lane kernel ~8 % faster (13.8 -> 12.6 ms on one thread, 7.1 -> 6.5 ms on two,
   medians, A/B in alternating processes); the carried values stay within 4 eps of libm
   (tests/plants/test_carried_trig.py);
2. the stuck cart's rod equation is :math:`J \\ddot\\alpha = r_\\alpha` (what
   :math:`M^{-1}` with the holding force reduces to), and the holding force is
   :math:`f_h = m l_c \\cos\\alpha \\, r_\\alpha / J - r_x`;
3. the sliding accelerations are :math:`\\ddot\\alpha = (M_t r_\\alpha - m l_c\\cos\\alpha\\,
   r_x) / \\det`, :math:`\\ddot x = (J r_x - m l_c \\cos\\alpha \\, r_\\alpha) / \\det`;
4. products that feed a sum are fused multiply-adds (:func:`plants._fast_trig.fma`, explicit,
   so every compiled context rounds them alike; 12-17 % faster lane steps measured).

:func:`step` is one trajectory's step (used by the compiled physics and by the lane kernel for
every lane that needs it). :func:`lane_step` advances a block of trajectories stored as
structure of arrays by one step for every lane in the common case — sliding without a velocity
reversal, or stuck and staying stuck — written without branches so that LLVM vectorises the
loop over lanes; it flags every other lane (a reversal, a stick or a slip event, a first step,
angles out of the fast trigonometry's range, non-finite results) and leaves it untouched, and
the caller re-steps those lanes with :func:`step`. Both evaluate the same inlined functions in
the same order, so a lane stepped either way gets the same bits.

Constants ``c`` are a tuple of 11 floats: the 10 of
:data:`plants._compiled_pendulum.CONSTANT_NAMES` and ``1/J`` [1/(kg m²)].
"""

from __future__ import annotations

import math

import numba
import numpy as np

from plants._fast_trig import ANGLE_MAX, DELTA_MAX, fma, rotate, sincos
from plants._pendulum_kernels import (
    CROSSING_ITERATIONS,
    CROSSING_TOL,
    EVENT_COLUMNS,
    EVENTS_PER_STEP_BOUND,
    FAILED,
    MAX_EVENTS_PER_STEP,
    OK,
    REVERSAL,
    SLIP,
    SLIPPING,
    STICK,
    STUCK,
    TOO_MANY_EVENTS,
    _finite,
    _grow_room,
    _record,
)

#: Rows of a lane block (shape (LANE_ROWS, W)): the state and mode memory, the held force
#: [N], the 11 constants, the flag the lane step writes (1.0: re-step this lane with step()),
#: and the state and memory at the start of the last step (OLD .. OLD + 4).
AL, ALD, XP, XD, MEM, FORCE = 0, 1, 2, 3, 4, 5
CONST0 = 6
SPECIAL = CONST0 + 11
OLD = SPECIAL + 1
#: Scratch rows of :func:`lane_step`'s stage loops: the sine and cosine of the start angle,
#: those of the next RK4 stage's angle (after the step: of the end angle, carried to the next
#: step by :func:`lane_step_carried_flat`) and its two velocities, the four RK4 sums being
#: carried (``ald + 2 ald2 + ...``, ``xd + ...``, ``a1 + 2 a2 + ...``, ``b1 + ...``), the
#: |stage increments| of stages 2, 3, 4 [rad], and two flags as 1.0 / 0.0 (angle within
#: :func:`sincos`'s range; stuck and staying stuck).
S0, C0 = OLD + 5, OLD + 6
SK, CK, ALDK, XDK = OLD + 7, OLD + 8, OLD + 9, OLD + 10
SUM_ALD, SUM_XD, SUM_A, SUM_B = OLD + 11, OLD + 12, OLD + 13, OLD + 14
D2, D3, D4, IN_RANGE, STAYS = OLD + 15, OLD + 16, OLD + 17, OLD + 18, OLD + 19
LANE_ROWS = OLD + 20
#: Steps between fresh evaluations of the angle's sine and cosine: a step whose index within
#: a run of steps (a controller sample, a call of :func:`advance_batch`) is a multiple of this
#: starts from :func:`~plants._fast_trig.sincos`; the others from the last step's end values
#: carried by one :func:`~plants._fast_trig.rotate` (:func:`carry`). The carried error is
#: then at most ``ANCHOR_STEPS - 1`` rotations' rounding (each at most ~eps/2 absolute):
#: within 4 eps of libm on long trajectories (tests/plants/test_carried_trig.py).
ANCHOR_STEPS = 10
#: Lanes of a block (a compile-time constant: with it every row's offset is a constant, so
#: LLVM vectorises :func:`lane_step` without run-time alias checks).
LANE_WIDTH = 64


@numba.njit(cache=True, error_model="numpy", inline="always")
def _acc(c, force, friction, held, s, co, ald, xd):  # pragma: no cover - compiled
    """Accelerations ``(alpha_ddot, x_ddot)`` from ``s = sin alpha``, ``co = cos alpha``."""
    mc = c[2] * co
    r_a = fma(c[3], s, -(c[6] * ald))
    r_x = fma(c[2] * s * ald, ald, fma(-c[5], xd, force)) + friction
    inv = 1.0 / fma(-mc, mc, c[4])
    a_slip = fma(c[1], r_a, -(mc * r_x)) * inv
    b_slip = fma(c[0], r_x, -(mc * r_a)) * inv
    return (r_a * c[10] if held else a_slip), (0.0 if held else b_slip)


@numba.njit(cache=True, error_model="numpy", inline="always")
def _rk4_core(c, force, friction, held, al, s, co, ald, xp, xd, h):  # pragma: no cover
    """RK4 of length ``h`` with the stage trigonometry by :func:`rotate` (no range checks).

    Returns the new state and the largest |stage increment| [rad] (the caller checks it).
    """
    hh = 0.5 * h
    a1, b1 = _acc(c, force, friction, held, s, co, ald, xd)
    d2 = hh * ald
    ald2, xd2 = fma(hh, a1, ald), fma(hh, b1, xd)
    s2, c2 = rotate(s, co, d2)
    a2, b2 = _acc(c, force, friction, held, s2, c2, ald2, xd2)
    d3 = hh * ald2
    ald3, xd3 = fma(hh, a2, ald), fma(hh, b2, xd)
    s3, c3 = rotate(s, co, d3)
    a3, b3 = _acc(c, force, friction, held, s3, c3, ald3, xd3)
    d4 = h * ald3
    ald4, xd4 = fma(h, a3, ald), fma(h, b3, xd)
    s4, c4 = rotate(s, co, d4)
    a4, b4 = _acc(c, force, friction, held, s4, c4, ald4, xd4)
    n0, n1, n2, n3 = _combine(
        h, al, ald, xp, xd, ald2, ald3, ald4, xd2, xd3, xd4, a1, a2, a3, a4, b1, b2, b3, b4
    )
    return n0, n1, n2, n3, max(abs(d2), abs(d3), abs(d4))


@numba.njit(cache=True, error_model="numpy", inline="always")
def _combine(h, al, ald, xp, xd, ald2, ald3, ald4, xd2, xd3, xd4, a1, a2, a3, a4, b1, b2, b3, b4):
    # pragma: no cover - compiled
    """The RK4 update from the four stages (``2 x + y`` by fma is exact in ``2 x``)."""
    h6 = h / 6.0
    return (
        fma(h6, fma(2.0, ald3, fma(2.0, ald2, ald)) + ald4, al),
        fma(h6, fma(2.0, a3, fma(2.0, a2, a1)) + a4, ald),
        fma(h6, fma(2.0, xd3, fma(2.0, xd2, xd)) + xd4, xp),
        fma(h6, fma(2.0, b3, fma(2.0, b2, b1)) + b4, xd),
    )


@numba.njit(cache=True, error_model="numpy")
def _trig(al):  # pragma: no cover - compiled
    """``(sin, cos)`` of ``al``: :func:`sincos`, or libm beyond its range."""
    if abs(al) <= ANGLE_MAX:
        return sincos(al)
    return math.sin(al), math.cos(al)


@numba.njit(cache=True, error_model="numpy")
def _stage(s, co, al, d):  # pragma: no cover - compiled
    """``(sin, cos)`` of ``al + d``: :func:`rotate` when ``|d|`` allows, else :func:`_trig`."""
    if abs(d) <= DELTA_MAX:
        return rotate(s, co, d)
    return _trig(al + d)


@numba.njit(cache=True, error_model="numpy")
def rk4(c, force, friction, held, al, s, co, ald, xp, xd, h):  # pragma: no cover - compiled
    """One RK4 step of length ``h`` [s], mode frozen, ``s, co`` the trig of ``al``.

    The same operations as :func:`_rk4_core` whenever every stage increment is within
    :data:`~plants._fast_trig.DELTA_MAX`; a larger one gets its own full evaluation.
    """
    n0, n1, n2, n3, dmax = _rk4_core(c, force, friction, held, al, s, co, ald, xp, xd, h)
    if dmax <= DELTA_MAX:
        return n0, n1, n2, n3
    hh = 0.5 * h
    a1, b1 = _acc(c, force, friction, held, s, co, ald, xd)
    ald2, xd2 = fma(hh, a1, ald), fma(hh, b1, xd)
    s2, c2 = _stage(s, co, al, hh * ald)
    a2, b2 = _acc(c, force, friction, held, s2, c2, ald2, xd2)
    ald3, xd3 = fma(hh, a2, ald), fma(hh, b2, xd)
    s3, c3 = _stage(s, co, al, hh * ald2)
    a3, b3 = _acc(c, force, friction, held, s3, c3, ald3, xd3)
    ald4, xd4 = fma(h, a3, ald), fma(h, b3, xd)
    s4, c4 = _stage(s, co, al, h * ald3)
    a4, b4 = _acc(c, force, friction, held, s4, c4, ald4, xd4)
    return _combine(
        h, al, ald, xp, xd, ald2, ald3, ald4, xd2, xd3, xd4, a1, a2, a3, a4, b1, b2, b3, b4
    )


@numba.njit(cache=True, error_model="numpy", inline="always")
def _holding_force(c, s, co, ald, xd, force):  # pragma: no cover - compiled
    """Force [N] that holds the cart at rest: :math:`m l_c \\cos\\alpha\\, r_\\alpha / J - r_x`."""
    r_a = fma(c[3], s, -(c[6] * ald))
    r_x = fma(c[2] * s * ald, ald, fma(-c[5], xd, force))
    return fma(c[2] * co, r_a * c[10], -r_x)


@numba.njit(cache=True, error_model="numpy")
def _select(c, s, co, ald, xd, force, landed, mem):  # pragma: no cover - compiled
    """Mode selection, as :func:`plants._pendulum_kernels._select` (same returns)."""
    if xd != 0.0:
        return (1.0 if xd > 0.0 else -1.0), False, SLIPPING, -1, 0.0
    hold = _holding_force(c, s, co, ald, xd, force)
    if abs(hold) - c[9] > 0.0:
        kind = REVERSAL if landed else SLIP
        return (-1.0 if hold > 0.0 else 1.0), False, SLIPPING, kind, hold
    kind = STICK if (landed or mem == SLIPPING) else -1
    return 0.0, True, STUCK, kind, hold


@numba.njit(cache=True, error_model="numpy")
def step(c, al, ald, xp, xd, force, t, dt, mem, ev, ne, i):  # pragma: no cover - compiled
    """One physics step; arguments and returns as :func:`plants._pendulum_kernels._step`.

    :func:`step_from` with the start angle's trigonometry by :func:`_trig`.
    """
    s, co = _trig(al)
    al, ald, xp, xd, mem, ne, code, t, _s, _c = step_from(
        c, al, ald, xp, xd, force, t, dt, mem, ev, ne, i, s, co
    )
    return al, ald, xp, xd, mem, ne, code, t


@numba.njit(cache=True, error_model="numpy", inline="always")
def carry(s, co, al, n0):  # pragma: no cover - compiled
    """``(sin, cos)`` of the step-end angle ``n0`` from those of the start angle ``al``.

    :func:`rotate` by ``n0 - al`` (the callers check ``|n0 - al| <= DELTA_MAX``).
    """
    return rotate(s, co, n0 - al)


@numba.njit(cache=True, error_model="numpy")
def step_from(c, al, ald, xp, xd, force, t, dt, mem, ev, ne, i, s, co):  # pragma: no cover
    """:func:`step` with ``s, co`` the sine and cosine of the start angle ``al`` given.

    Returns :func:`step`'s eight values and the sine and cosine of the end angle: carried by
    :func:`carry` when the step ended in its first RK4 with no event and an angle increment
    within :data:`~plants._fast_trig.DELTA_MAX` (the lane kernel's common case), else
    evaluated anew by :func:`_trig` (re-anchored: after an event, a velocity reversal, a
    large increment). A failed step returns its start state and ``s, co``.
    """
    remaining = dt
    landed = False
    for _ in range(MAX_EVENTS_PER_STEP):
        sign, held, mem, kind, hold = _select(c, s, co, ald, xd, force, landed, mem)
        ne = _record(ev, ne, i, t, kind, xp, hold)
        friction = -sign * c[8]
        n0, n1, n2, n3 = rk4(c, force, friction, held, al, s, co, ald, xp, xd, remaining)
        if not _finite(n0, n1, n2, n3):
            return al, ald, xp, xd, mem, ne, FAILED, t, s, co
        if held or sign * n3 > 0.0:
            if (not landed) and kind == -1 and abs(n0 - al) <= DELTA_MAX:
                se, ce = carry(s, co, al, n0)
            else:
                se, ce = _trig(n0)
            return n0, n1, n2, n3, mem, ne, OK, t, se, ce
        if xd == 0.0:
            # Released from rest this step and already back at zero: it barely moved.
            se, ce = _trig(n0)
            return n0, n1, n2, 0.0, mem, ne, OK, t, se, ce
        a, ga = 0.0, sign * xd
        b, gb = 1.0, sign * n3
        side = 0
        tau = 1.0
        y0, y1, y2, y3 = n0, n1, n2, n3
        for _ in range(CROSSING_ITERATIONS):
            tau = (a * gb - b * ga) / (gb - ga) if gb != ga else 0.5 * (a + b)
            y0, y1, y2, y3 = rk4(c, force, friction, held, al, s, co, ald, xp, xd, tau * remaining)
            gt = sign * y3
            if abs(gt) <= CROSSING_TOL or b - a <= 1e-14:
                break
            if gt > 0.0:
                a, ga = tau, gt
                if side == 1:
                    gb *= 0.5
                side = 1
            else:
                b, gb = tau, gt
                if side == -1:
                    ga *= 0.5
                side = -1
        al, ald, xp, xd = y0, y1, y2, 0.0
        t += tau * remaining
        remaining *= 1.0 - tau
        landed = True
        s, co = _trig(al)
        if remaining <= 1e-15 * dt:
            sign, held, mem, kind, hold = _select(c, s, co, ald, xd, force, landed, mem)
            ne = _record(ev, ne, i, t, kind, xp, hold)
            return al, ald, xp, xd, mem, ne, OK, t, s, co
    sign, held, mem, kind, hold = _select(c, s, co, ald, xd, force, landed, mem)
    ne = _record(ev, ne, i, t, kind, xp, hold)
    friction = -sign * c[8]
    n0, n1, n2, n3 = rk4(c, force, friction, held, al, s, co, ald, xp, xd, remaining)
    se, ce = _trig(n0)
    return n0, n1, n2, n3, mem, ne, TOO_MANY_EVENTS, t, se, ce


@numba.njit(cache=True, error_model="numpy")
def lane_constants(row):  # pragma: no cover - compiled
    """The 11-float constant tuple from a row of 10 kernel constants."""
    return (
        row[0], row[1], row[2], row[3], row[4], row[5], row[6], row[7], row[8], row[9],
        1.0 / row[0],
    )  # fmt: skip


@numba.njit(cache=True, error_model="numpy", inline="always")
def _constants(F, j):  # pragma: no cover - compiled
    """Lane ``j``'s 11 constants from the flat block ``F``."""
    W = LANE_WIDTH
    k = CONST0 * W + j
    return (
        F[k], F[k + W], F[k + 2 * W], F[k + 3 * W], F[k + 4 * W], F[k + 5 * W],
        F[k + 6 * W], F[k + 7 * W], F[k + 8 * W], F[k + 9 * W], F[k + 10 * W],
    )  # fmt: skip


@numba.njit(cache=True, error_model="numpy", inline="always")
def _frozen_mode(F, j, c):  # pragma: no cover - compiled
    """Lane ``j``'s ``(force, friction, held)`` for the step, from its start velocity.

    The common case's mode: sliding with the friction against the velocity, or held at rest.
    """
    xd = F[XD * LANE_WIDTH + j]
    sign = 1.0 if xd > 0.0 else (-1.0 if xd < 0.0 else 0.0)
    return F[FORCE * LANE_WIDTH + j], -sign * c[8], xd == 0.0


@numba.njit(cache=True, error_model="numpy", inline="always")
def _start(F, j):  # pragma: no cover - compiled
    """Lane ``j``'s step start: the start state kept, ``sincos`` of the angle, mode checks."""
    W = LANE_WIDTH
    al = F[AL * W + j]
    s, co = sincos(al)
    _start_with(F, j, s, co)
    F[IN_RANGE * W + j] = 1.0 if abs(al) <= ANGLE_MAX else 0.0


@numba.njit(cache=True, error_model="numpy", inline="always")
def _start_carried(F, j):  # pragma: no cover - compiled
    """:func:`_start` with the angle's sine and cosine carried from the last step (rows
    ``SK``, ``CK``, written by :func:`_stage_4` or the caller), accurate at any angle."""
    W = LANE_WIDTH
    _start_with(F, j, F[SK * W + j], F[CK * W + j])
    F[IN_RANGE * W + j] = 1.0


@numba.njit(cache=True, error_model="numpy", inline="always")
def _start_with(F, j, s, co):  # pragma: no cover - compiled
    """Lane ``j``'s step start with ``s, co`` the trigonometry of its angle."""
    W = LANE_WIDTH
    al, ald, xd = F[AL * W + j], F[ALD * W + j], F[XD * W + j]
    mem, force = F[MEM * W + j], F[FORCE * W + j]
    F[OLD * W + j] = al
    F[(OLD + 1) * W + j] = ald
    F[(OLD + 2) * W + j] = F[XP * W + j]
    F[(OLD + 3) * W + j] = xd
    F[(OLD + 4) * W + j] = mem
    c = _constants(F, j)
    hold = _holding_force(c, s, co, ald, xd, force)
    # Non-short-circuit & and |: with `and`/`or` LLVM branched and if-converted the
    # branches into masked stores of the results (vmaskmovpd, slow on AMD cores). A NaN
    # holding force makes `stays` False here (the lane is flagged either way: its results
    # are not finite).
    stays = (xd == 0.0) & (mem == STUCK) & (abs(hold) - c[9] <= 0.0)
    F[S0 * W + j] = s
    F[C0 * W + j] = co
    F[STAYS * W + j] = 1.0 if stays else 0.0


@numba.njit(cache=True, error_model="numpy", inline="always")
def _stage_1(F, j, hh):  # pragma: no cover - compiled
    """RK4 stage 1 of lane ``j`` (:func:`_rk4_core`'s operations): the rows of stage 2."""
    W = LANE_WIDTH
    c = _constants(F, j)
    force, friction, held = _frozen_mode(F, j, c)
    s, co = F[S0 * W + j], F[C0 * W + j]
    ald, xd = F[ALD * W + j], F[XD * W + j]
    a1, b1 = _acc(c, force, friction, held, s, co, ald, xd)
    d2 = hh * ald
    ald2, xd2 = fma(hh, a1, ald), fma(hh, b1, xd)
    s2, c2 = rotate(s, co, d2)
    F[SK * W + j], F[CK * W + j] = s2, c2
    F[ALDK * W + j], F[XDK * W + j] = ald2, xd2
    F[SUM_ALD * W + j] = fma(2.0, ald2, ald)
    F[SUM_XD * W + j] = fma(2.0, xd2, xd)
    F[SUM_A * W + j] = a1
    F[SUM_B * W + j] = b1
    F[D2 * W + j] = abs(d2)


@numba.njit(cache=True, error_model="numpy", inline="always")
def _stage_2(F, j, hh):  # pragma: no cover - compiled
    """RK4 stage 2 of lane ``j``: the rows of stage 3, the sums carried on."""
    W = LANE_WIDTH
    c = _constants(F, j)
    force, friction, held = _frozen_mode(F, j, c)
    s, co = F[S0 * W + j], F[C0 * W + j]
    ald, xd = F[ALD * W + j], F[XD * W + j]
    ald2, xd2 = F[ALDK * W + j], F[XDK * W + j]
    a2, b2 = _acc(c, force, friction, held, F[SK * W + j], F[CK * W + j], ald2, xd2)
    d3 = hh * ald2
    ald3, xd3 = fma(hh, a2, ald), fma(hh, b2, xd)
    s3, c3 = rotate(s, co, d3)
    F[SK * W + j], F[CK * W + j] = s3, c3
    F[ALDK * W + j], F[XDK * W + j] = ald3, xd3
    F[SUM_ALD * W + j] = fma(2.0, ald3, F[SUM_ALD * W + j])
    F[SUM_XD * W + j] = fma(2.0, xd3, F[SUM_XD * W + j])
    F[SUM_A * W + j] = fma(2.0, a2, F[SUM_A * W + j])
    F[SUM_B * W + j] = fma(2.0, b2, F[SUM_B * W + j])
    F[D3 * W + j] = abs(d3)


@numba.njit(cache=True, error_model="numpy", inline="always")
def _stage_3(F, j, h):  # pragma: no cover - compiled
    """RK4 stage 3 of lane ``j``: the rows of stage 4, the velocity sums completed."""
    W = LANE_WIDTH
    c = _constants(F, j)
    force, friction, held = _frozen_mode(F, j, c)
    s, co = F[S0 * W + j], F[C0 * W + j]
    ald, xd = F[ALD * W + j], F[XD * W + j]
    ald3, xd3 = F[ALDK * W + j], F[XDK * W + j]
    a3, b3 = _acc(c, force, friction, held, F[SK * W + j], F[CK * W + j], ald3, xd3)
    d4 = h * ald3
    ald4, xd4 = fma(h, a3, ald), fma(h, b3, xd)
    s4, c4 = rotate(s, co, d4)
    F[SK * W + j], F[CK * W + j] = s4, c4
    F[ALDK * W + j], F[XDK * W + j] = ald4, xd4
    F[SUM_ALD * W + j] = F[SUM_ALD * W + j] + ald4
    F[SUM_XD * W + j] = F[SUM_XD * W + j] + xd4
    F[SUM_A * W + j] = fma(2.0, a3, F[SUM_A * W + j])
    F[SUM_B * W + j] = fma(2.0, b3, F[SUM_B * W + j])
    F[D4 * W + j] = abs(d4)


@numba.njit(cache=True, error_model="numpy", inline="always")
def _stage_4(F, j, h6):  # pragma: no cover - compiled
    """RK4 stage 4 of lane ``j``, the update (:func:`_combine`), the checks, the store.

    Writes the new state and memory, the end angle's sine and cosine (:func:`carry`) into
    rows ``SK``, ``CK``, and ``F[SPECIAL]`` (1.0: flagged; also when the angle moved more
    than :data:`~plants._fast_trig.DELTA_MAX`, where :func:`step_from` re-anchors); returns
    1 if the lane is flagged, else 0.
    """
    W = LANE_WIDTH
    c = _constants(F, j)
    force, friction, held = _frozen_mode(F, j, c)
    al, ald, xp, xd = F[AL * W + j], F[ALD * W + j], F[XP * W + j], F[XD * W + j]
    a4, b4 = _acc(
        c, force, friction, held, F[SK * W + j], F[CK * W + j], F[ALDK * W + j], F[XDK * W + j]
    )
    n0 = fma(h6, F[SUM_ALD * W + j], al)
    n1 = fma(h6, F[SUM_A * W + j] + a4, ald)
    n2 = fma(h6, F[SUM_XD * W + j], xp)
    n3 = fma(h6, F[SUM_B * W + j] + b4, xd)
    moving = xd != 0.0
    sign = 1.0 if xd > 0.0 else (-1.0 if xd < 0.0 else 0.0)
    se, ce = carry(F[S0 * W + j], F[C0 * W + j], al, n0)
    ok = (
        (F[IN_RANGE * W + j] != 0.0)
        & (abs(n0 - al) <= DELTA_MAX)
        # max(|d2|, |d3|, |d4|) <= DELTA_MAX as three comparisons (with `max` LLVM did
        # not vectorise the loop); they differ only for a NaN increment, whose lane has a
        # non-finite n0 and is flagged either way.
        & (F[D2 * W + j] <= DELTA_MAX)
        & (F[D3 * W + j] <= DELTA_MAX)
        & (F[D4 * W + j] <= DELTA_MAX)
        & ((F[STAYS * W + j] != 0.0) | (moving & (sign * n3 > 0.0)))
        & math.isfinite(n0)
        & math.isfinite(n1)
        & math.isfinite(n2)
        & math.isfinite(n3)
    )
    F[AL * W + j] = n0
    F[ALD * W + j] = n1
    F[XP * W + j] = n2
    F[XD * W + j] = n3
    F[MEM * W + j] = SLIPPING if moving else STUCK
    F[SK * W + j] = se
    F[CK * W + j] = ce
    F[SPECIAL * W + j] = 0.0 if ok else 1.0
    return 0 if ok else 1


@numba.njit(cache=True, error_model="numpy")
def lane_step(L, dt):  # pragma: no cover - compiled
    """Advance every common-case lane of block ``L`` (shape (LANE_ROWS, LANE_WIDTH)) by ``dt``.

    A lane is common when it slides without its velocity reaching zero in the step, or sits
    stuck (``mem`` STUCK, velocity exactly 0) under a holding force within the break-away
    force; its state and memory are updated in place and ``L[SPECIAL]`` set to 0. Every
    other lane gets ``L[SPECIAL]`` = 1 and an undefined state: the caller re-steps it with
    :func:`step` from its start state, kept in rows ``OLD .. OLD + 4``. Returns the number
    of flagged lanes.

    Stage-major: one short loop over the lanes per part of the step (start and trigonometry,
    RK4 stages 1, 2, 3, stage 4 with the update and the store), each passing its results to
    the next through scratch rows of the block (all in L1: the block is 18 KiB). Each lane
    gets :func:`_rk4_core`'s operations in its order (the RK4 sums are carried in the order
    :func:`_combine` adds them), so its bits are :func:`step`'s. Why: one lane's whole step
    is a long dependent chain (sincos, four accelerations each with a division, three
    rotations); in one loop body per lane it was longer than the out-of-order window can
    overlap across lanes, and the loop ran at the chain's latency. A loop per part has short
    independent iterations the core overlaps. Measured (CPU time, one thread, a loaded
    2-core machine, A/B in alternating processes): a block stepped alone ~16 -> ~12.5 ns a
    lane step (min of 9 rounds, 6 pairs); inside the B = 1000 x 1 s closed-loop batch the
    kernel only ~22.3 -> ~21.6 ms (median of per-process minima, 6 pairs: within the noise),
    so there the lane step was not the latency-bound ~16 ns the single-loop version cost
    alone. The loops now run at ~110 vector instructions per 4 lanes (throughput-bound).

    The rows are written unconditionally: selecting between the new and the old value in
    place made LLVM emit masked stores, which are slow on AMD cores. The block has exactly
    :data:`LANE_WIDTH` lanes and is indexed flat with that compile-time width: every row's
    offset is then a constant, and the loops vectorise without the run-time alias checks
    the variable width needed (CPU per lane step against a width of ``L.shape[1]``: equal
    to ~10 % less, B = 1000, one thread, A/B on a loaded machine).
    """
    if L.shape[1] != LANE_WIDTH or L.shape[0] != LANE_ROWS:
        raise ValueError("lane_step: the block must have shape (LANE_ROWS, LANE_WIDTH)")
    return lane_step_flat(L.reshape(-1), dt)


@numba.njit(cache=True, error_model="numpy")
def lane_step_flat(F, dt):  # pragma: no cover - compiled
    """:func:`lane_step` on the block flattened (``F = L.reshape(-1)``, a view made once by
    the caller: the reshape is a library call, ~1 ns a lane step if made at every step)."""
    if F.shape[0] != LANE_ROWS * LANE_WIDTH:
        raise ValueError("lane_step_flat: the block must have LANE_ROWS * LANE_WIDTH values")
    W = LANE_WIDTH
    for j in range(W):
        _start(F, j)
    return _lane_stages(F, dt)


@numba.njit(cache=True, error_model="numpy")
def lane_step_carried_flat(F, dt):  # pragma: no cover - compiled
    """:func:`lane_step_flat` with each lane's start sine and cosine carried in rows ``SK``,
    ``CK`` (the end values of its last step: :func:`_stage_4`'s, or :func:`step_from`'s
    for a re-stepped lane) instead of a :func:`~plants._fast_trig.sincos` of the angle."""
    if F.shape[0] != LANE_ROWS * LANE_WIDTH:
        raise ValueError(
            "lane_step_carried_flat: the block must have LANE_ROWS * LANE_WIDTH values"
        )
    W = LANE_WIDTH
    for j in range(W):
        _start_carried(F, j)
    return _lane_stages(F, dt)


@numba.njit(cache=True, error_model="numpy", inline="always")
def _lane_stages(F, dt):  # pragma: no cover - compiled
    """RK4 stages 1-4 of every lane after a start loop; returns the number flagged."""
    W = LANE_WIDTH
    hh = 0.5 * dt
    h6 = dt / 6.0
    for j in range(W):
        _stage_1(F, j, hh)
    for j in range(W):
        _stage_2(F, j, hh)
    for j in range(W):
        _stage_3(F, j, dt)
    flagged = 0
    for j in range(W):
        flagged += _stage_4(F, j, h6)
    return flagged


@numba.njit(cache=True, error_model="numpy")
def advance_batch(P, X, U, D, t0, step0, n_steps, dt, mem, status):  # pragma: no cover
    """:func:`plants._pendulum_kernels.advance_batch` (same arguments and returns) with
    :func:`step`: the compiled physics without end stops."""
    B = X.shape[0]
    ev = np.empty((16, EVENT_COLUMNS))
    ne = 0
    for i in range(B):
        c = lane_constants(P[i])
        force = c[7] * U[i] + D[i]
        al, ald, xp, xd = X[i, 0], X[i, 1], X[i, 2], X[i, 3]
        m = mem[i]
        s_al, c_al = 0.0, 1.0  # sin, cos of al: anew every ANCHOR_STEPS steps, else carried
        done, crowded, t_note = 0, 0, -1.0
        for k in range(n_steps):
            if ne + EVENTS_PER_STEP_BOUND > ev.shape[0]:
                ev = _grow_room(ev, ne, EVENTS_PER_STEP_BOUND)
            t = t0 + (step0 + k) * dt
            if k % ANCHOR_STEPS == 0:
                s_al, c_al = _trig(al)
            al, ald, xp, xd, m, ne, code, t_code, s_al, c_al = step_from(
                c, al, ald, xp, xd, force, t, dt, m, ev, ne, i, s_al, c_al
            )
            if code == FAILED:
                t_note = t_code
                break
            if code == TOO_MANY_EVENTS:
                if crowded == 0:
                    t_note = t_code
                crowded += 1
            done += 1
        X[i, 0], X[i, 1], X[i, 2], X[i, 3] = al, ald, xp, xd
        mem[i] = m
        status[i, 0] = done
        status[i, 1] = crowded
        status[i, 2] = t_note
    return ev[:ne]
