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
    TOO_MANY_EVENTS,
    _record,
    _step,
)

#: Event kind code of an impact (after STICK, SLIP, REVERSAL).
IMPACT = 3
#: As in plants.end_stops (kept equal: the compiled path follows the reference).
MAX_IMPACTS_PER_STEP = 8
LOCATE_TOL = 1e-13
LOCATE_ITERATIONS = 60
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
def step_with_stops(c, al, ald, xp, xd, force, t, dt, mem, ev, ne, i, stop):
    # pragma: no cover - compiled
    """One physics step with the cart's end stops; returns as ``_step`` does."""
    lower, upper, e = stop[0], stop[1], stop[2]
    remaining = dt
    status, t_status = 0, t
    for _ in range(MAX_IMPACTS_PER_STEP):
        ne0, mem0 = ne, mem
        n0, n1, n2, n3, mem, ne, status, t_status = _step(
            c, al, ald, xp, xd, force, t, remaining, mem, ev, ne, i
        )
        if status == FAILED or (lower <= n2 <= upper):
            return n0, n1, n2, n3, mem, ne, status, t_status
        ne, mem = ne0, mem0  # redo the step up to the impact
        limit = upper if n2 > upper else lower
        sign = 1.0 if limit == upper else -1.0
        tau = _locate(c, al, ald, xp, xd, force, t, remaining, mem, ev, ne, i, limit, sign, n2)
        if tau < 0.0:
            break
        if tau > 0.0:
            al, ald, xp, xd, mem, ne, status, t_status = _step(
                c, al, ald, xp, xd, force, t, tau * remaining, mem, ev, ne, i
            )
            if status == FAILED:
                return al, ald, xp, xd, mem, ne, status, t_status
        xp = limit
        mc = c[2] * math.cos(al)
        inv_det = 1.0 / (c[0] * c[1] - mc * mc)
        m01, m11 = -mc * inv_det, c[0] * inv_det
        v_before = xd
        impulse = -(1.0 + e) * v_before / m11
        ald = ald + m01 * impulse
        xd = -e * v_before
        t += tau * remaining
        ne = _record(ev, ne, i, t, IMPACT, xp, v_before)
        remaining *= 1.0 - tau
        if remaining <= 1e-15 * dt:
            return al, ald, xp, xd, mem, ne, 0, t
    n0, n1, n2, n3, mem, ne, status, t_status = _step(
        c, al, ald, xp, xd, force, t, remaining, mem, ev, ne, i
    )
    if n2 >= upper:
        n2, n3 = upper, min(n3, 0.0)
    elif n2 <= lower:
        n2, n3 = lower, max(n3, 0.0)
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
                ev = _grow_to(ev, ne, EVENTS_PER_STOP_STEP_BOUND)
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


@numba.njit(cache=True, error_model="numpy")
def _grow_to(ev, ne, room):  # pragma: no cover - compiled
    """A copy of the first ``ne`` event rows with room for at least ``room`` more."""
    bigger = np.empty((2 * ev.shape[0] + room, EVENT_COLUMNS))
    bigger[:ne] = ev[:ne]
    return bigger
