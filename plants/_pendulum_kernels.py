"""Numba kernels of the cart-pendulum's exact stick–slip stepper (imported only if numba is).

The same algorithm, the same floating-point operations in the same order, as the pure-Python
reference: :class:`plants.stick_slip.StickSlipStepper` driving
:meth:`plants.CartPendulum._fused_rk4` (one friction joint, the cart). Per physics step:

1. mode selection at the step start: a moving cart slips (Coulomb force against its velocity);
   a cart at rest sticks unless the force that would hold it,
   :math:`f_h = -a_{0,x} / (M^{-1})_{xx}`, exceeds the break-away force, then it slips
   against :math:`f_h`;
2. RK4 with the mode frozen (stuck: :math:`\\ddot x = 0` exactly);
3. if the slipping cart's velocity changed sign, the crossing is located by Illinois regula
   falsi on the RK4 step length, the velocity set to exactly zero there and the rest of the step
   restarts at 1.

Every stick, slip and reversal is written as a row ``(trajectory, t [s], kind, x [m], f_h [N])``
of a float64 event buffer; :mod:`plants._compiled_pendulum` turns them into
:class:`~plants.events.StickSlipEvent`. This module imports numba at import time: import it
through :func:`plants._compiled_pendulum.kernels`, which falls back when numba is missing.

Kernels use ``error_model="numpy"`` (no Python zero-division checks, about 15 % faster): no
division here can meet zero for a physical pendulum (:math:`J M_t > m^2 l_c^2` for a rod on a
cart, and the regula falsi guards its denominator).

Constants ``p`` (float64, shape (10,)): ``J`` [kg m²], ``Mt`` [kg], ``mlc`` [kg m],
``mlc g`` [N m], ``J Mt`` [kg² m²], ``bx`` [N s/m], ``ba`` [N m s/rad], ``ku`` [N per input
unit], ``Fc`` [N], ``Fs`` [N] (the order of :data:`plants._compiled_pendulum.CONSTANT_NAMES`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: Event kind codes in the event buffer (column 2).
STICK, SLIP, REVERSAL = 0, 1, 2
#: Mode memory codes (as ``StickSlipStepper._stuck``: None / False / True).
UNKNOWN, SLIPPING, STUCK = -1, 0, 1
#: Step status codes.
OK, TOO_MANY_EVENTS, FAILED = 0, 1, 2

#: As in plants.stick_slip (kept equal: the compiled path must follow the reference exactly).
MAX_EVENTS_PER_STEP = 8
CROSSING_TOL = 1e-13
CROSSING_ITERATIONS = 60
#: Event rows one step can write: one per mode selection (MAX_EVENTS_PER_STEP + 1 of them).
EVENTS_PER_STEP_BOUND = MAX_EVENTS_PER_STEP + 2
EVENT_COLUMNS = 5


@numba.njit(cache=True, error_model="numpy")
def _acc(c, force, friction, held, al, ald, xd):  # pragma: no cover - compiled
    """Accelerations ``(alpha_ddot, x_ddot)`` with the mode frozen (``_fused_rk4``'s ``acc``).

    ``c`` is the constants as a tuple: tuples pass by value, arrays would cost reference
    counting on every call of this innermost function.
    """
    J, Mt, mlc, mlcg, JMt, bx, ba = c[0], c[1], c[2], c[3], c[4], c[5], c[6]
    s = math.sin(al)
    mc = mlc * math.cos(al)
    inv = 1.0 / (JMt - mc * mc)
    r_a = mlcg * s - ba * ald
    r_x = force + mlc * s * ald * ald - bx * xd
    m01 = -mc * inv
    if held:
        m11 = J * inv
        a0x = m01 * r_a + m11 * r_x
        return Mt * inv * r_a + m01 * r_x + m01 * (-a0x / m11), 0.0
    r_x += friction
    return Mt * inv * r_a + m01 * r_x, m01 * r_a + J * inv * r_x


@numba.njit(cache=True, error_model="numpy")
def _rk4(c, force, friction, held, al, ald, xp, xd, h):  # pragma: no cover - compiled
    """One RK4 step of length ``h`` [s] from ``(alpha, alpha_dot, x, x_dot)``, mode frozen."""
    hh = 0.5 * h
    a1, b1 = _acc(c, force, friction, held, al, ald, xd)
    a2, b2 = _acc(c, force, friction, held, al + hh * ald, ald + hh * a1, xd + hh * b1)
    al3, ald3, xd3 = al + hh * (ald + hh * a1), ald + hh * a2, xd + hh * b2
    a3, b3 = _acc(c, force, friction, held, al3, ald3, xd3)
    ald2, xd2 = ald + hh * a1, xd + hh * b1
    al4, ald4, xd4 = al + h * ald3, ald + h * a3, xd + h * b3
    a4, b4 = _acc(c, force, friction, held, al4, ald4, xd4)
    h6 = h / 6.0
    return (
        al + h6 * (ald + 2.0 * ald2 + 2.0 * ald3 + ald4),
        ald + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
        xp + h6 * (xd + 2.0 * xd2 + 2.0 * xd3 + xd4),
        xd + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
    )


@numba.njit(cache=True, error_model="numpy")
def _holding_force(c, al, ald, xd, force):  # pragma: no cover - compiled
    """Force [N] that holds the cart at rest: ``-a0[x] / Minv[x][x]`` (``_accelerations``)."""
    J, Mt, mlc, mlcg, bx, ba = c[0], c[1], c[2], c[3], c[5], c[6]
    s, co = math.sin(al), math.cos(al)
    mc = mlc * co
    inv_det = 1.0 / (J * Mt - mc * mc)
    r_a = mlcg * s - ba * ald
    r_x = force + mlc * s * ald * ald - bx * xd
    m01, m11 = -mc * inv_det, J * inv_det
    a0x = m01 * r_a + m11 * r_x
    return -a0x / m11


@numba.njit(cache=True, error_model="numpy")
def _select(c, al, ald, xd, force, landed, mem):  # pragma: no cover - compiled
    """Mode selection (``StickSlipStepper._select_modes`` for one joint).

    Returns ``(sign, held, mem, kind, hold)``: slip direction (+1, -1; 0 when held), the new
    mode memory, the event to record (-1 for none) and the holding force [N]. ``landed`` is
    True when a located crossing just set the velocity to zero (then a release is a reversal).
    """
    if xd != 0.0:  # the common case: moving
        return (1.0 if xd > 0.0 else -1.0), False, SLIPPING, -1, 0.0
    hold = _holding_force(c, al, ald, xd, force)
    if abs(hold) - c[9] > 0.0:
        kind = REVERSAL if landed else SLIP
        return (-1.0 if hold > 0.0 else 1.0), False, SLIPPING, kind, hold
    kind = STICK if (landed or mem == SLIPPING) else -1
    return 0.0, True, STUCK, kind, hold


@numba.njit(cache=True, error_model="numpy")
def _record(ev, ne, i, t, kind, position, hold):  # pragma: no cover - compiled
    """Write one event row (if ``kind >= 0``); the new event count."""
    if kind < 0:
        return ne
    ev[ne, 0] = i
    ev[ne, 1] = t
    ev[ne, 2] = kind
    ev[ne, 3] = position
    ev[ne, 4] = hold
    return ne + 1


@numba.njit(cache=True, error_model="numpy")
def _finite(al, ald, xp, xd):  # pragma: no cover - compiled
    return math.isfinite(al) and math.isfinite(ald) and math.isfinite(xp) and math.isfinite(xd)


@numba.njit(cache=True, error_model="numpy")
def _step(c, al, ald, xp, xd, force, t, dt, mem, ev, ne, i):  # pragma: no cover - compiled
    """One physics step of trajectory ``i`` from ``(al, ald, xp, xd)`` at ``t`` [s].

    Returns ``(al, ald, xp, xd, mem, ne, status, t_status)``: the new state and mode memory,
    the event count, and :data:`OK`, :data:`TOO_MANY_EVENTS` (the reference logs a warning) or
    :data:`FAILED` (non-finite; the state returned is then the failing sub-step's start, at
    ``t_status``).
    """
    remaining = dt
    landed = False
    for _ in range(MAX_EVENTS_PER_STEP):
        sign, held, mem, kind, hold = _select(c, al, ald, xd, force, landed, mem)
        ne = _record(ev, ne, i, t, kind, xp, hold)
        friction = -sign * c[8]
        n0, n1, n2, n3 = _rk4(c, force, friction, held, al, ald, xp, xd, remaining)
        if not _finite(n0, n1, n2, n3):
            return al, ald, xp, xd, mem, ne, FAILED, t
        if held or sign * n3 > 0.0:
            return n0, n1, n2, n3, mem, ne, OK, t
        if xd == 0.0:
            # Released from rest this step and already back at zero: it barely moved.
            return n0, n1, n2, 0.0, mem, ne, OK, t
        # Illinois regula falsi for the zero of sign * x_dot over the step fraction tau.
        a, ga = 0.0, sign * xd
        b, gb = 1.0, sign * n3
        side = 0
        tau = 1.0
        y0, y1, y2, y3 = n0, n1, n2, n3
        for _ in range(CROSSING_ITERATIONS):
            tau = (a * gb - b * ga) / (gb - ga) if gb != ga else 0.5 * (a + b)
            y0, y1, y2, y3 = _rk4(c, force, friction, held, al, ald, xp, xd, tau * remaining)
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
        if remaining <= 1e-15 * dt:
            sign, held, mem, kind, hold = _select(c, al, ald, xd, force, landed, mem)
            ne = _record(ev, ne, i, t, kind, xp, hold)
            return al, ald, xp, xd, mem, ne, OK, t
    sign, held, mem, kind, hold = _select(c, al, ald, xd, force, landed, mem)
    ne = _record(ev, ne, i, t, kind, xp, hold)
    friction = -sign * c[8]
    n0, n1, n2, n3 = _rk4(c, force, friction, held, al, ald, xp, xd, remaining)
    return n0, n1, n2, n3, mem, ne, TOO_MANY_EVENTS, t


@numba.njit(cache=True, error_model="numpy")
def _grow_room(ev, ne, room):  # pragma: no cover - compiled
    """A copy of the first ``ne`` event rows with room for at least ``room`` more."""
    bigger = np.empty((2 * ev.shape[0] + room, EVENT_COLUMNS))
    bigger[:ne] = ev[:ne]
    return bigger


@numba.njit(cache=True, error_model="numpy")
def advance_batch(P, X, U, D, t0, step0, n_steps, dt, mem, status):  # pragma: no cover
    """Advance ``B`` trajectories by ``n_steps`` physics steps with their inputs held.

    Parameters
    ----------
    P : float64 array, shape (B, 10)
        Per-trajectory constants (module docstring).
    X : float64 array, shape (B, 4)
        States ``(alpha, alpha_dot, x, x_dot)`` [rad, rad/s, m, m/s]; advanced in place.
    U, D : float64 array, shape (B,)
        Held input (its unit per ``ku``) and cart disturbance force [N].
    t0 : float
        Time offset [s]: step ``k`` starts at ``t = t0 + (step0 + k) dt`` (the reference
        computes ``(step0 + k) dt``, so ``t0 = 0`` keeps the times bit for bit).
    step0 : int
        Index of the first step.
    n_steps : int
        Number of physics steps.
    dt : float
        Physics step [s].
    mem : int64 array, shape (B,)
        Mode memory (:data:`UNKNOWN`, :data:`SLIPPING`, :data:`STUCK`); updated in place.
    status : float64 array, shape (B, 3)
        Written per trajectory: ``(steps completed, steps with too many events, t of the first
        of those or of the failure [s])``; a trajectory that fails stops with
        ``steps completed < n_steps`` and ``X`` at the failing sub-step's start.

    Returns
    -------
    float64 array, shape (n_events, 5)
        Event rows ``(trajectory, t [s], kind, x [m], holding force [N])``, grouped by
        trajectory, in time order within each.
    """
    B = X.shape[0]
    ev = np.empty((16, EVENT_COLUMNS))
    ne = 0
    for i in range(B):
        row = P[i]
        c = (row[0], row[1], row[2], row[3], row[4], row[5], row[6], row[7], row[8], row[9])
        force = c[7] * U[i] + D[i]
        al, ald, xp, xd = X[i, 0], X[i, 1], X[i, 2], X[i, 3]
        m = mem[i]
        done, crowded, t_note = 0, 0, -1.0
        for k in range(n_steps):
            if ne + EVENTS_PER_STEP_BOUND > ev.shape[0]:
                ev = _grow_room(ev, ne, EVENTS_PER_STEP_BOUND)
            t = t0 + (step0 + k) * dt
            al, ald, xp, xd, m, ne, code, t_code = _step(
                c, al, ald, xp, xd, force, t, dt, m, ev, ne, i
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
