"""Numba kernel of the pendulum cart's hard end stops (the algorithm of :mod:`plants.end_stops`).

:func:`step_with_stops` is :class:`plants.end_stops.EndStopStepper.step` for the cart-pendulum
with one stop on the cart position: the stick–slip step of :mod:`plants._pendulum_kernels`
is taken over the rest of the step; if it ends past a stop, its events are dropped, the
crossing is located by Illinois regula falsi on the sub-step length (trial sub-steps whose
events are dropped too), the state advanced to it and the impulse applied
(:math:`\\dot x^+ = -e \\dot x^-`, :math:`\\dot\\alpha^+ = \\dot\\alpha^- + (M^{-1})_{\\alpha x} P`,
:math:`P = -(1+e)\\dot x^- / (M^{-1})_{xx}`), up to :data:`MAX_IMPACTS_PER_STEP` times, then
the cart rests at the stop. Impacts are event rows of kind :data:`IMPACT` whose last column
holds the impact velocity [m/s].

``stop`` is a float64 array ``(lower [m], upper [m], restitution)``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from plants._pendulum_kernels import (
    EVENT_COLUMNS,
    EVENTS_PER_STEP_BOUND,
    FAILED,
    OK,
    TOO_MANY_EVENTS,
    _grow_room,
    _holding_force,
    _record,
    _rk4,
    _step,
)

# One definition with the reference (the compiled path follows it exactly).
from plants.end_stops import LOCATE_ITERATIONS, LOCATE_TOL, MAX_IMPACTS_PER_STEP

#: Event kind code of an impact (after STICK, SLIP, REVERSAL).
IMPACT = 3
#: Event rows one physics step with stops can write (every sub-step's bound, plus impacts).
EVENTS_PER_STOP_STEP_BOUND = (MAX_IMPACTS_PER_STEP + 1) * EVENTS_PER_STEP_BOUND + (
    MAX_IMPACTS_PER_STEP
)


@numba.njit(cache=True, error_model="numpy")
def _trial_x(c, al, ald, xp, xd, force, t, h, mem, ev, ne, i):  # pragma: no cover - compiled
    """Cart position after a sub-step of ``h`` whose events and mode change are forgotten."""
    r = _step(c, al, ald, xp, xd, force, t, h, mem, ev, ne, i)
    return r[2]


@numba.njit(cache=True, error_model="numpy")
def _locate(c, al, ald, xp, xd, force, t, h, mem, ev, ne, i, limit, sign, x_end):
    # pragma: no cover - compiled
    """Step fraction where the cart reaches ``limit``; -1.0 when it never leaves the stop."""
    a, ga = 0.0, sign * (xp - limit)
    b, gb = 1.0, sign * (x_end - limit)
    if ga >= 0.0:
        if sign * xd > 0.0:
            return 0.0
        a = 0.5
        found = False
        for _ in range(40):
            ga = sign * (_trial_x(c, al, ald, xp, xd, force, t, a * h, mem, ev, ne, i) - limit)
            if ga < 0.0:
                found = True
                break
            a *= 0.5
        if not found:
            return -1.0
    side = 0
    tau = 1.0
    for _ in range(LOCATE_ITERATIONS):
        tau = (a * gb - b * ga) / (gb - ga) if gb != ga else 0.5 * (a + b)
        gt = sign * (_trial_x(c, al, ald, xp, xd, force, t, tau * h, mem, ev, ne, i) - limit)
        if abs(gt) <= LOCATE_TOL or b - a <= 1e-14:
            break
        if gt < 0.0:
            a, ga = tau, gt
            if side == 1:
                gb *= 0.5
            side = 1
        else:
            b, gb = tau, gt
            if side == -1:
                ga *= 0.5
            side = -1
    return tau


@numba.njit(cache=True, error_model="numpy")
def _pressed(c, al, ald, xp, xd, force, lower, upper):  # pragma: no cover - compiled
    """True when the cart rests on a stop and the force holding it there points inward."""
    if xd != 0.0:
        return False
    if xp >= upper:
        return _holding_force(c, al, ald, xd, force) < 0.0
    if xp <= lower:
        return _holding_force(c, al, ald, xd, force) > 0.0
    return False


@numba.njit(cache=True, error_model="numpy")
def _held(c, al, ald, xp, xd, force, t, h, mem, ne, lower, upper):  # pragma: no cover
    """A sub-step of ``h`` [s] in contact: the cart held at the stop (``_step``'s stuck mode)."""
    n0, n1, _, _ = _rk4(c, force, 0.0, True, al, ald, xp, xd, h)
    if not (math.isfinite(n0) and math.isfinite(n1)):
        return al, ald, xp, xd, mem, ne, FAILED, t
    return n0, n1, (upper if xp >= upper else lower), 0.0, mem, ne, OK, t


@numba.njit(cache=True, error_model="numpy")
def _impulse(c, al, ald, xd, e):  # pragma: no cover - compiled
    """Rod and cart velocities after the stop's impulse (restitution ``e``)."""
    mc = c[2] * math.cos(al)
    inv_det = 1.0 / (c[0] * c[1] - mc * mc)
    m01, m11 = -mc * inv_det, c[0] * inv_det
    impulse = -(1.0 + e) * xd / m11
    return ald + m01 * impulse, (-e * xd if e > 0.0 else 0.0)


@numba.njit(cache=True, error_model="numpy")
def _worse(status, t_status, code, t_code):  # pragma: no cover - compiled
    """The first TOO_MANY_EVENTS of a physics step survives its later, calmer sub-steps."""
    if status == OK and code != OK:
        return code, t_code
    return status, t_status


@numba.njit(cache=True, error_model="numpy")
def step_with_stops(c, al, ald, xp, xd, force, t, dt, mem, ev, ne, i, stop):
    # pragma: no cover - compiled
    """One physics step with the cart's end stops; returns as ``_step`` does."""
    lower, upper, e = stop[0], stop[1], stop[2]
    remaining = dt
    crowd, t_crowd = OK, t  # a TOO_MANY_EVENTS of a sub-step before an impact
    for _ in range(MAX_IMPACTS_PER_STEP):
        if _pressed(c, al, ald, xp, xd, force, lower, upper):
            r = _held(c, al, ald, xp, xd, force, t, remaining, mem, ne, lower, upper)
            code, t_code = _worse(crowd, t_crowd, r[6], r[7])
            return r[0], r[1], r[2], r[3], r[4], r[5], code, t_code
        ne0, mem0 = ne, mem
        n0, n1, n2, n3, mem, ne, status, t_status = _step(
            c, al, ald, xp, xd, force, t, remaining, mem, ev, ne, i
        )
        if status == FAILED or (lower <= n2 <= upper):
            status, t_status = _worse(crowd, t_crowd, status, t_status)
            return n0, n1, n2, n3, mem, ne, status, t_status
        ne, mem = ne0, mem0  # redo the step up to the impact
        limit = upper if n2 > upper else lower
        sign = 1.0 if limit == upper else -1.0
        tau = _locate(c, al, ald, xp, xd, force, t, remaining, mem, ev, ne, i, limit, sign, n2)
        if tau < 0.0:
            # At rest on the stop, pressed into it by the step's end: held for the rest.
            r = _held(c, al, ald, xp, xd, force, t, remaining, mem, ne, lower, upper)
            code, t_code = _worse(crowd, t_crowd, r[6], r[7])
            return r[0], r[1], r[2], r[3], r[4], r[5], code, t_code
        if tau > 0.0:
            al, ald, xp, xd, mem, ne, status, t_status = _step(
                c, al, ald, xp, xd, force, t, tau * remaining, mem, ev, ne, i
            )
            if status == FAILED:
                return al, ald, xp, xd, mem, ne, status, t_status
            crowd, t_crowd = _worse(crowd, t_crowd, status, t_status)
        xp = limit
        v_before = xd
        ald, xd = _impulse(c, al, ald, xd, e)
        t += tau * remaining
        ne = _record(ev, ne, i, t, IMPACT, xp, v_before)
        remaining *= 1.0 - tau
        if remaining <= 1e-15 * dt:
            return al, ald, xp, xd, mem, ne, crowd, t_crowd
    # Zeno (plants.end_stops): a perfectly inelastic impact ends the series, then contact.
    ald, xd = _impulse(c, al, ald, xd, 0.0)
    if _pressed(c, al, ald, xp, xd, force, lower, upper):
        r = _held(c, al, ald, xp, xd, force, t, remaining, mem, ne, lower, upper)
        code, t_code = _worse(crowd, t_crowd, r[6], r[7])
        return r[0], r[1], r[2], r[3], r[4], r[5], code, t_code
    n0, n1, n2, n3, mem, ne, status, t_status = _step(
        c, al, ald, xp, xd, force, t, remaining, mem, ev, ne, i
    )
    status, t_status = _worse(crowd, t_crowd, status, t_status)
    return n0, n1, n2, n3, mem, ne, status, t_status


@numba.njit(cache=True, error_model="numpy")
def advance_batch_stops(P, X, U, D, t0, step0, n_steps, dt, mem, status, stop):
    # pragma: no cover - compiled
    """:func:`plants._pendulum_kernels.advance_batch` with the cart's end stops."""
    B = X.shape[0]
    ev = np.empty((2 * EVENTS_PER_STOP_STEP_BOUND, EVENT_COLUMNS))
    ne = 0
    for i in range(B):
        row = P[i]
        c = (row[0], row[1], row[2], row[3], row[4], row[5], row[6], row[7], row[8], row[9])
        force = c[7] * U[i] + D[i]
        al, ald, xp, xd = X[i, 0], X[i, 1], X[i, 2], X[i, 3]
        m = mem[i]
        done, crowded, t_note = 0, 0, -1.0
        for k in range(n_steps):
            if ne + EVENTS_PER_STOP_STEP_BOUND > ev.shape[0]:
                ev = _grow_room(ev, ne, EVENTS_PER_STOP_STEP_BOUND)
            t = t0 + (step0 + k) * dt
            al, ald, xp, xd, m, ne, code, t_code = step_with_stops(
                c, al, ald, xp, xd, force, t, dt, m, ev, ne, i, stop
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
