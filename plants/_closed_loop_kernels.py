"""Numba kernels of the compiled closed loop: pendulum physics + a linear sampled controller.

Per sample :math:`k` (time :math:`t_k = k N \\, dt`, ``N`` physics steps per sample), exactly as
:func:`plants.simulate` does it in Python:

1. sensors: :math:`\\tilde y = q\\,\\mathrm{rint}((g y + o + \\sigma z)/q)` per channel, with
   the standard normals ``z`` drawn beforehand from the run's :class:`numpy.random.Generator`
   in the order the Python path draws them (:mod:`plants._compiled_closed_loop`);
2. the linear law (:class:`plants.linear_law.LinearLaw`):
   :math:`u = (C x_c + D \\delta y) + u_{off}`, :math:`x_c \\leftarrow A x_c + B \\delta y`,
   :math:`\\delta y = \\tilde y - y_{off}` (at :math:`k = 0` first
   :math:`x_c \\leftarrow x_c + E \\delta y`);
3. a non-finite command stops the trajectory (status :data:`NONFINITE_COMMAND`; nothing
   non-finite is ever integrated), else it is saturated and held over ``N`` steps of the exact
   stick–slip RK4 of :mod:`plants._pendulum_kernels`.

Imported only through :func:`plants._compiled_pendulum.kernels`-style lazy loading
(:mod:`plants._compiled_closed_loop`), because it imports numba.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from plants._end_stop_kernels import EVENTS_PER_STOP_STEP_BOUND, step_with_stops
from plants._pendulum_kernels import (
    EVENT_COLUMNS,
    EVENTS_PER_STEP_BOUND,
    FAILED,
    TOO_MANY_EVENTS,
    UNKNOWN,
    _grow_room,
    _step,
)

#: Status codes of one trajectory (column 0 of its status row).
RUN_OK, RUN_FAILED, RUN_NONFINITE_COMMAND, RUN_OVERFLOW = 0, 1, 2, 3
#: Status row: code, samples completed, time of the failure or first crowded step [s],
#: number of crowded steps, then the state (4) at the failure / the offending command (m).
STATUS_COLUMNS = 5


@numba.njit(cache=True, error_model="numpy")
def _loop_one(
    i, c, x0, n_samples, per_sample, dt,
    A, Bm, C, Dm, uoff, yoff, xinit, E,
    lo, hi, saturate, out_idx, gain, offset, std, quantum, Z, dist, stop,
    X, Y, U, Ur, ev, grow, status, bad,
):  # fmt: skip  # pragma: no cover - compiled
    """One closed-loop trajectory; returns ``(ev, ne)`` (the event buffer may have grown).

    ``status`` (shape (STATUS_COLUMNS,)) and ``bad`` (the failing state, shape (4,), or the
    non-finite command in its first ``m`` entries) are written on exit. ``stop`` is empty
    (no end stops) or ``(lower, upper, restitution)`` of the cart
    (:mod:`plants._end_stop_kernels`).
    """
    has_stop = stop.shape[0] == 3
    bound = EVENTS_PER_STOP_STEP_BOUND if has_stop else EVENTS_PER_STEP_BOUND
    rows = X.shape[0]
    nc = A.shape[0]
    p = Y.shape[1]
    m = U.shape[1]
    s = np.empty(4)
    s[0], s[1], s[2], s[3] = x0[0], x0[1], x0[2], x0[3]
    xc = xinit.copy()
    xn = np.empty(nc)
    dy = np.empty(p)
    mem = UNKNOWN
    ne = 0
    crowded = 0
    t_note = -1.0
    code = RUN_OK
    done = 0
    for k in range(rows):
        X[k, 0], X[k, 1], X[k, 2], X[k, 3] = s[0], s[1], s[2], s[3]
        for j in range(p):
            v = gain[j] * s[out_idx[j]] + offset[j]
            if std[j] > 0.0:
                v = v + std[j] * Z[k, j]
            if quantum[j] > 0.0:
                v = quantum[j] * np.rint(v / quantum[j])
            Y[k, j] = v
            dy[j] = v - yoff[j]
        if k == 0:
            for r in range(nc):
                acc = 0.0
                for j in range(p):
                    acc += E[r, j] * dy[j]
                xc[r] = xc[r] + acc
        finite = True
        for r in range(m):
            acc_c = 0.0
            for j in range(nc):
                acc_c += C[r, j] * xc[j]
            acc_d = 0.0
            for j in range(p):
                acc_d += Dm[r, j] * dy[j]
            ur = (acc_c + acc_d) + uoff[r]
            Ur[k, r] = ur
            if not math.isfinite(ur):
                finite = False
            ua = ur
            if saturate:
                ua = min(max(ur, lo[r]), hi[r])
            U[k, r] = ua
        if not finite:
            code = RUN_NONFINITE_COMMAND
            t_note = k * per_sample * dt
            for r in range(m):
                bad[r] = Ur[k, r]
            break
        for r in range(nc):
            acc = 0.0
            for j in range(nc):
                acc += A[r, j] * xc[j]
            for j in range(p):
                acc += Bm[r, j] * dy[j]
            xn[r] = acc
        xc[:] = xn
        done = k + 1
        if k == n_samples:
            break
        force = c[7] * U[k, 0] + dist
        al, ald, xp, xd = s[0], s[1], s[2], s[3]
        failed = False
        for q in range(per_sample):
            if ne + bound > ev.shape[0]:
                if not grow:
                    code = RUN_OVERFLOW
                    failed = True
                    break
                ev = _grow_room(ev, ne, bound)
            t = (k * per_sample + q) * dt
            if has_stop:
                al, ald, xp, xd, mem, ne, st, t_st = step_with_stops(
                    c, al, ald, xp, xd, force, t, dt, mem, ev, ne, i, stop
                )
            else:
                al, ald, xp, xd, mem, ne, st, t_st = _step(
                    c, al, ald, xp, xd, force, t, dt, mem, ev, ne, i
                )
            if st == FAILED:
                code = RUN_FAILED
                t_note = t_st
                bad[0], bad[1], bad[2], bad[3] = al, ald, xp, xd
                failed = True
                break
            if st == TOO_MANY_EVENTS:
                if crowded == 0 and t_note < 0.0:
                    t_note = t_st
                crowded += 1
        s[0], s[1], s[2], s[3] = al, ald, xp, xd
        if failed:
            break
    status[0] = code
    status[1] = done
    status[2] = t_note
    status[3] = crowded
    status[4] = ne
    return ev, ne


@numba.njit(cache=True, error_model="numpy")
def closed_loop_serial(
    P, X0, n_samples, per_sample, dt,
    A, Bm, C, Dm, uoff, yoff, xinit, E,
    lo, hi, saturate, out_idx, gain, offset, std, quantum, Z, dist, stop,
    Xo, Yo, Uo, Uro, status, bad,
):  # fmt: skip  # pragma: no cover - compiled
    """``B`` closed-loop trajectories one after the other, events in one growing buffer.

    Arrays carry a leading batch axis ``B`` (laws ``A`` (B, nc, nc) ..., noise ``Z``
    (B, rows, p), outputs ``Xo`` (B, rows, 4), ``Yo`` (B, rows, p), ``Uo``/``Uro``
    (B, rows, m), ``status`` (B, STATUS_COLUMNS), ``bad`` (B, max(4, m))). Returns the event
    rows ``(trajectory, t [s], kind, x [m], holding force [N])`` grouped by trajectory.
    """
    B = X0.shape[0]
    ev = np.empty((64, EVENT_COLUMNS))
    ne = 0
    for i in range(B):
        row = P[i]
        c = (row[0], row[1], row[2], row[3], row[4], row[5], row[6], row[7], row[8], row[9])
        own, n_own = _loop_one(
            i, c, X0[i], n_samples, per_sample, dt,
            A[i], Bm[i], C[i], Dm[i], uoff[i], yoff[i], xinit[i], E[i],
            lo[i], hi[i], saturate, out_idx, gain, offset, std, quantum, Z[i], dist[i], stop,
            Xo[i], Yo[i], Uo[i], Uro[i], np.empty((64, EVENT_COLUMNS)), True, status[i], bad[i],
        )  # fmt: skip
        while ne + n_own > ev.shape[0]:
            ev = _grow_room(ev, ne, EVENTS_PER_STEP_BOUND)
        ev[ne : ne + n_own] = own[:n_own]
        ne += n_own
    return ev[:ne]


@numba.njit(parallel=True, cache=True, error_model="numpy")
def closed_loop_parallel(
    P, X0, n_samples, per_sample, dt,
    A, Bm, C, Dm, uoff, yoff, xinit, E,
    lo, hi, saturate, out_idx, gain, offset, std, quantum, Z, dist, stop,
    Xo, Yo, Uo, Uro, EV, status, bad,
):  # fmt: skip  # pragma: no cover - compiled
    """:func:`closed_loop_serial` with the trajectories spread over threads (``prange``).

    Each trajectory writes its events into its own fixed slice ``EV[i]`` (shape (cap, 5));
    one that would overflow it stops with :data:`RUN_OVERFLOW` and is re-run by
    :func:`closed_loop_serial` (same result: the noise is drawn beforehand).
    """
    B = X0.shape[0]
    for i in numba.prange(B):
        row = P[i]
        c = (row[0], row[1], row[2], row[3], row[4], row[5], row[6], row[7], row[8], row[9])
        _loop_one(
            i, c, X0[i], n_samples, per_sample, dt,
            A[i], Bm[i], C[i], Dm[i], uoff[i], yoff[i], xinit[i], E[i],
            lo[i], hi[i], saturate, out_idx, gain, offset, std, quantum, Z[i], dist[i], stop,
            Xo[i], Yo[i], Uo[i], Uro[i], EV[i], False, status[i], bad[i],
        )  # fmt: skip
