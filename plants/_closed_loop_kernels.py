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
   stick–slip RK4: :mod:`plants._fast_pendulum_kernels` without end stops,
   :mod:`plants._end_stop_kernels` with them.

Batches without end stops run in blocks of trajectories stepped as vectorised lanes
(:func:`closed_loop_lanes`): the same operations per trajectory as :func:`_loop_one`, so the
same bits as one trajectory run alone (tested).

Imported only through :func:`plants._compiled_pendulum.kernels`-style lazy loading
(:mod:`plants._compiled_closed_loop`), because it imports numba.

numba's disk cache keys a kernel on its own source file only: after editing
:mod:`plants._fast_pendulum_kernels` or :mod:`plants._fast_trig`, touch this file too, or the
cached closed loop keeps the old physics.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from plants._end_stop_kernels import EVENTS_PER_STOP_STEP_BOUND, step_with_stops
from plants._fast_pendulum_kernels import (
    AL,
    ALD,
    ANCHOR_STEPS,
    C0,
    CK,
    CONST0,
    FORCE,
    LANE_ROWS,
    LANE_WIDTH,
    MEM,
    OLD,
    S0,
    SK,
    SPECIAL,
    XD,
    XP,
    _trig,
    lane_constants,
    lane_step_carried_flat,
    lane_step_flat,
    step_from,
)
from plants._pendulum_kernels import (
    EVENT_COLUMNS,
    EVENTS_PER_STEP_BOUND,
    FAILED,
    STUCK,
    TOO_MANY_EVENTS,
    UNKNOWN,
    _grow_room,
)

#: Status codes of one trajectory (column 0 of its status row).
RUN_OK, RUN_FAILED, RUN_NONFINITE_COMMAND, RUN_OVERFLOW = 0, 1, 2, 3
#: Status row: code, samples completed, time of the failure or first crowded step [s],
#: number of crowded steps, then the state (4) at the failure / the offending command (m).
STATUS_COLUMNS = 5


@intrinsic
def _fetch_add(typingctx, counter, value):  # type: ignore[no-untyped-def]  # pragma: no cover
    """``counter[0] += value`` atomically (sequentially consistent); returns the old value.

    ``counter`` is a 1-d int64 array shared by the threads of a ``prange``.
    """
    sig = types.int64(counter, types.int64)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        array_type = signature.args[0]
        array = context.make_array(array_type)(context, builder, args[0])
        zero = context.get_constant(types.intp, 0)
        ptr = cgutils.get_item_pointer(context, builder, array_type, array, [zero])
        return builder.atomic_rmw("add", ptr, args[1], "seq_cst")

    return sig, codegen


@numba.njit(cache=True, error_model="numpy", inline="always")
def _sample(
    i, k, s0, s1, s2, s3, xc, row, xn, dy, A, Bm, C, Dm, uoff, yoff, E, lo, hi, saturate,
    out_idx, gain, offset, std, quantum, Z, X, Y, U, Ur,
):  # fmt: skip  # pragma: no cover - compiled
    """Sample ``k`` of trajectory ``i`` at state ``(s0, s1, s2, s3)``.

    Arrays keep their batch axis and the function is inlined: a call with some thirty array
    arguments, or per-sample views of them, cost more than the sample's arithmetic. ``X[k, :, row], Y[k, :, row], U[k, :, row], Ur[k, :, row]`` are written (outputs laid out
    time, channel, trajectory: a block's lanes write neighbouring addresses) and
    the law's state ``xc[row]`` advanced (``xn``, ``dy`` are scratch). False if the requested
    command ``Ur[k, :, row]`` is not finite (then ``U[k, :, row]`` is not to be integrated).
    """
    nc = A.shape[1]
    p = Y.shape[1]
    m = U.shape[1]
    X[k, 0, row], X[k, 1, row], X[k, 2, row], X[k, 3, row] = s0, s1, s2, s3
    for j in range(p):
        src = out_idx[j]
        sj = s0 if src == 0 else (s1 if src == 1 else (s2 if src == 2 else s3))
        v = gain[j] * sj + offset[j]
        if std[j] > 0.0:
            v = v + std[j] * Z[i, k, j]
        if quantum[j] > 0.0:
            v = quantum[j] * np.rint(v / quantum[j])
        Y[k, j, row] = v
        dy[j] = v - yoff[i, j]
    if k == 0:
        for r in range(nc):
            acc = 0.0
            for j in range(p):
                acc += E[i, r, j] * dy[j]
            xc[row, r] = xc[row, r] + acc
    finite = True
    for r in range(m):
        acc_c = 0.0
        for j in range(nc):
            acc_c += C[i, r, j] * xc[row, j]
        acc_d = 0.0
        for j in range(p):
            acc_d += Dm[i, r, j] * dy[j]
        ur = (acc_c + acc_d) + uoff[i, r]
        Ur[k, r, row] = ur
        if not math.isfinite(ur):
            finite = False
        ua = ur
        if saturate:
            ua = min(max(ur, lo[i, r]), hi[i, r])
        U[k, r, row] = ua
    if not finite:
        return False
    for r in range(nc):
        acc = 0.0
        for j in range(nc):
            acc += A[i, r, j] * xc[row, j]
        for j in range(p):
            acc += Bm[i, r, j] * dy[j]
        xn[r] = acc
    for r in range(nc):
        xc[row, r] = xn[r]
    return True


@numba.njit(cache=True, error_model="numpy")
def _loop_one(
    i, P, X0, n_samples, per_sample, dt,
    A, Bm, C, Dm, uoff, yoff, xinit, E,
    lo, hi, saturate, out_idx, gain, offset, std, quantum, Z, dist, stop,
    X, Y, U, Ur, ev, grow, status, bad,
):  # fmt: skip  # pragma: no cover - compiled
    """Closed-loop trajectory ``i`` of the batch arrays; returns ``(ev, ne)`` (the event
    buffer ``ev`` may have grown).

    ``status[i]`` (STATUS_COLUMNS) and ``bad[i]`` (the failing state, 4 entries, or the
    non-finite command in its first ``m`` entries) are written on exit. ``stop`` is empty (no end stops: the fast step of
    :mod:`plants._fast_pendulum_kernels`) or ``(lower, upper, restitution)`` of the cart
    (:mod:`plants._end_stop_kernels`, the exact step).
    """
    row = P[i]
    c = (row[0], row[1], row[2], row[3], row[4], row[5], row[6], row[7], row[8], row[9])
    cf = lane_constants(row)
    has_stop = stop.shape[0] == 3
    bound = EVENTS_PER_STOP_STEP_BOUND if has_stop else EVENTS_PER_STEP_BOUND
    rows = X.shape[1]
    nc = A.shape[1]
    p = Y.shape[2]
    m = U.shape[2]
    al, ald, xp, xd = X0[i, 0], X0[i, 1], X0[i, 2], X0[i, 3]
    s_al, c_al = 0.0, 1.0  # sin, cos of al: anew every ANCHOR_STEPS steps of a sample
    xc = np.empty((1, nc))
    xc[0, :] = xinit[i]
    Xb, Yb = np.empty((rows, 4, 1)), np.empty((rows, p, 1))
    Ub, Urb = np.empty((rows, m, 1)), np.empty((rows, m, 1))
    xn = np.empty(nc)
    dy = np.empty(p)
    mem = UNKNOWN
    ne = 0
    crowded = 0
    t_note = -1.0
    code = RUN_OK
    done = 0
    for k in range(rows):
        finite = _sample(
            i, k, al, ald, xp, xd, xc, 0, xn, dy, A, Bm, C, Dm, uoff, yoff, E, lo, hi,
            saturate, out_idx, gain, offset, std, quantum, Z, Xb, Yb, Ub, Urb,
        )  # fmt: skip
        if not finite:
            code = RUN_NONFINITE_COMMAND
            t_note = k * per_sample * dt
            for r in range(m):
                bad[i, r] = Urb[k, r, 0]
            break
        done = k + 1
        if k == n_samples:
            break
        force = c[7] * Ub[k, 0, 0] + dist[i]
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
                if q % ANCHOR_STEPS == 0:
                    s_al, c_al = _trig(al)
                al, ald, xp, xd, mem, ne, st, t_st, s_al, c_al = step_from(
                    cf, al, ald, xp, xd, force, t, dt, mem, ev, ne, i, s_al, c_al
                )
            if st == FAILED:
                code = RUN_FAILED
                t_note = t_st
                bad[i, 0], bad[i, 1], bad[i, 2], bad[i, 3] = al, ald, xp, xd
                failed = True
                break
            if st == TOO_MANY_EVENTS:
                if crowded == 0 and t_note < 0.0:
                    t_note = t_st
                crowded += 1
        if failed:
            break
    X[i] = Xb[:, :, 0]
    Y[i] = Yb[:, :, 0]
    U[i] = Ub[:, :, 0]
    Ur[i] = Urb[:, :, 0]
    status[i, 0] = code
    status[i, 1] = done
    status[i, 2] = t_note
    status[i, 3] = crowded
    status[i, 4] = ne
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
        own, n_own = _loop_one(
            i, P, X0, n_samples, per_sample, dt,
            A, Bm, C, Dm, uoff, yoff, xinit, E,
            lo, hi, saturate, out_idx, gain, offset, std, quantum, Z, dist, stop,
            Xo, Yo, Uo, Uro, np.empty((64, EVENT_COLUMNS)), True, status, bad,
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
        _loop_one(
            i, P, X0, n_samples, per_sample, dt,
            A, Bm, C, Dm, uoff, yoff, xinit, E,
            lo, hi, saturate, out_idx, gain, offset, std, quantum, Z, dist, stop,
            Xo, Yo, Uo, Uro, EV[i], False, status, bad,
        )  # fmt: skip


@numba.njit(cache=True, error_model="numpy")
def _lane_sample(
    k, b0, L, xc, xn, dy, acc, AT, BT, CT, DT, uoffT, yoffT, ET, loT, hiT, saturate,
    out_idx, gain, offset, std, quantum, Z, Xb, Yb, Ub, Urb,
):  # fmt: skip  # pragma: no cover - compiled
    """:func:`_sample` for every lane of a block at once, the lane index innermost.

    The outputs are the whole batch's, time-major (``Xb[k, c, b0 + j]`` is trajectory
    ``b0 + j``'s ``x[k, c]``): a sample's writes from all lanes are a few contiguous runs.
    The block's law matrices are laid out lane-fastest (``AT[r, c, j]`` is trajectory
    ``b0 + j``'s ``A[r, c]``; ``xc``, ``xn``, ``dy`` likewise, ``acc`` is scratch of length
    ``nb``), so the loops over lanes vectorise. Per lane the operations and their order are
    :func:`_sample`'s: the same bits. Every lane is computed (a stopped one harmlessly); the
    caller checks the commands' finiteness.
    """
    nb = acc.shape[0]
    nc = AT.shape[0]
    p = Yb.shape[1]
    m = Ub.shape[1]
    for c in range(4):
        for j in range(nb):
            Xb[k, c, b0 + j] = L[c, j]
    for ch in range(p):
        src = out_idx[ch]
        g, o, sd, q = gain[ch], offset[ch], std[ch], quantum[ch]
        for j in range(nb):
            v = g * L[src, j] + o
            if sd > 0.0:
                v = v + sd * Z[b0 + j, k, ch]
            if q > 0.0:
                v = q * np.rint(v / q)
            Yb[k, ch, b0 + j] = v
            dy[ch, j] = v - yoffT[ch, j]
    if k == 0:
        for r in range(nc):
            for j in range(nb):
                acc[j] = 0.0
            for ch in range(p):
                for j in range(nb):
                    acc[j] += ET[r, ch, j] * dy[ch, j]
            for j in range(nb):
                xc[r, j] = xc[r, j] + acc[j]
    for r in range(m):
        for j in range(nb):
            acc[j] = 0.0
        for c in range(nc):
            for j in range(nb):
                acc[j] += CT[r, c, j] * xc[c, j]
        for j in range(nb):
            Urb[k, r, b0 + j] = acc[j]  # acc_c, for the moment
            acc[j] = 0.0
        for ch in range(p):
            for j in range(nb):
                acc[j] += DT[r, ch, j] * dy[ch, j]
        for j in range(nb):
            ur = (Urb[k, r, b0 + j] + acc[j]) + uoffT[r, j]
            Urb[k, r, b0 + j] = ur
            ua = ur
            if saturate:
                ua = min(max(ur, loT[r, j]), hiT[r, j])
            Ub[k, r, b0 + j] = ua
    for r in range(nc):
        for j in range(nb):
            acc[j] = 0.0
        for c in range(nc):
            for j in range(nb):
                acc[j] += AT[r, c, j] * xc[c, j]
        for ch in range(p):
            for j in range(nb):
                acc[j] += BT[r, ch, j] * dy[ch, j]
        for j in range(nb):
            xn[r, j] = acc[j]
    for r in range(nc):
        for j in range(nb):
            xc[r, j] = xn[r, j]


@numba.njit(cache=True, error_model="numpy")
def _loop_block(
    b0, nb, P, X0, n_samples, per_sample, dt,
    A, Bm, C, Dm, uoff, yoff, xinit, E,
    lo, hi, saturate, out_idx, gain, offset, std, quantum, Z, dist,
    Xo, Yo, Uo, Uro, EV, status, bad,
):  # fmt: skip  # pragma: no cover - compiled
    """Trajectories ``b0 .. b0 + nb - 1`` (no end stops) stepped together as lanes.

    The physics of the block lives in one structure-of-arrays block
    (:data:`~plants._fast_pendulum_kernels.LANE_ROWS`, :data:`~plants._fast_pendulum_kernels.LANE_WIDTH`): each physics step is one
    vectorised :func:`~plants._fast_pendulum_kernels.lane_step` over the lanes, then the
    scalar :func:`~plants._fast_pendulum_kernels.step` for each lane it flagged (events,
    reversals, first steps), so every trajectory gets the bits of :func:`_loop_one`. Lanes
    that stop (non-finite command, failure, a full event slice) are left out from then on.
    """
    # Always LANE_WIDTH lanes (lane_step's compile-time width); lanes nb.. are padding that
    # sits exactly at rest (angle 0, stuck, no force: never flagged) and is never read.
    L = np.zeros((LANE_ROWS, LANE_WIDTH))
    Lf = L.reshape(-1)  # the same memory, flat, for lane_step_flat
    # The outputs are time-major, (rows, channels, B): a sample's writes from all lanes land
    # in a few contiguous runs, each value written once (into (B, rows, .) directly they
    # were ~100 ns per lane and sample of scattered stores; into a per-block buffer copied
    # out at the end ~1.4 ms CPU of a B = 1000 x 1 s batch for the copy).
    Xb, Yb, Ub, Urb = Xo, Yo, Uo, Uro
    nc = A.shape[1]
    p = Yo.shape[1]
    m = Uo.shape[1]
    rows = Xo.shape[0]
    xc = np.empty((nc, nb))
    xn = np.empty((nc, nb))
    dy = np.empty((p, nb))
    acc = np.empty(nb)
    # The block's laws, lane index fastest (for _lane_sample).
    AT = np.empty((nc, nc, nb))
    BT = np.empty((nc, p, nb))
    CT = np.empty((m, nc, nb))
    DT = np.empty((m, p, nb))
    ET = np.empty((nc, p, nb))
    uoffT, yoffT = np.empty((m, nb)), np.empty((p, nb))
    loT, hiT = np.empty((m, nb)), np.empty((m, nb))
    for j in range(nb):
        i = b0 + j
        AT[:, :, j] = A[i]
        BT[:, :, j] = Bm[i]
        CT[:, :, j] = C[i]
        DT[:, :, j] = Dm[i]
        ET[:, :, j] = E[i]
        uoffT[:, j] = uoff[i]
        yoffT[:, j] = yoff[i]
        loT[:, j] = lo[i]
        hiT[:, j] = hi[i]
        xc[:, j] = xinit[i]
    ne = np.zeros(nb, dtype=np.int64)
    crowded = np.zeros(nb, dtype=np.int64)
    t_note = np.full(nb, -1.0)
    code = np.zeros(nb, dtype=np.int64)
    done = np.zeros(nb, dtype=np.int64)
    active = np.ones(nb, dtype=np.bool_)
    cap = EV.shape[0]
    for j in range(nb):
        i = b0 + j
        cf = lane_constants(P[i])
        for r in range(11):
            L[CONST0 + r, j] = cf[r]
        L[AL, j], L[ALD, j], L[XP, j], L[XD, j] = X0[i, 0], X0[i, 1], X0[i, 2], X0[i, 3]
        L[MEM, j] = UNKNOWN
    for j in range(nb, LANE_WIDTH):
        for r in range(11):
            L[CONST0 + r, j] = L[CONST0 + r, 0]
        L[MEM, j] = STUCK
    n_active = nb
    k_done = 0
    for k in range(rows):
        _lane_sample(
            k, b0, L, xc, xn, dy, acc, AT, BT, CT, DT, uoffT, yoffT, ET, loT, hiT, saturate,
            out_idx, gain, offset, std, quantum, Z, Xb, Yb, Ub, Urb,
        )  # fmt: skip
        # One vectorised pass: every lane's held force (a stopped lane's is never used: its
        # physics is never re-stepped nor read) and a count of non-finite commands.
        n_bad = 0
        for j in range(nb):
            Lf[FORCE * LANE_WIDTH + j] = (
                Lf[(CONST0 + 7) * LANE_WIDTH + j] * Ub[k, 0, b0 + j] + dist[b0 + j]
            )
            n_bad += not math.isfinite(Urb[k, 0, b0 + j])
        for r in range(1, m):
            for j in range(nb):
                n_bad += not math.isfinite(Urb[k, r, b0 + j])
        if n_bad:
            for j in range(nb):
                if not active[j]:
                    continue
                finite = True
                for r in range(m):
                    if not math.isfinite(Urb[k, r, b0 + j]):
                        finite = False
                if finite:
                    continue
                i = b0 + j
                code[j] = RUN_NONFINITE_COMMAND
                t_note[j] = k * per_sample * dt
                for r in range(m):
                    bad[i, r] = Urb[k, r, b0 + j]
                done[j] = k
                active[j] = False
                n_active -= 1
        k_done = k + 1  # samples completed by every lane still active
        if k == n_samples or n_active == 0:
            break
        for q in range(per_sample):
            # The start angle's sine and cosine: anew (sincos) at each sample's first step
            # and every ANCHOR_STEPS steps, carried from the last step's end (one rotate) at
            # the others; _loop_one does the same, so the bits stay a lone trajectory's.
            if q % ANCHOR_STEPS == 0:
                flagged = lane_step_flat(Lf, dt)
            else:
                flagged = lane_step_carried_flat(Lf, dt)
            if flagged == 0:
                continue
            t = (k * per_sample + q) * dt
            for j in range(nb):
                if L[SPECIAL, j] == 0.0 or not active[j]:
                    continue
                i = b0 + j
                if ne[j] + EVENTS_PER_STEP_BOUND > cap:
                    code[j] = RUN_OVERFLOW
                    done[j] = k_done
                    active[j] = False
                    n_active -= 1
                    continue
                cf = (
                    L[CONST0, j], L[CONST0 + 1, j], L[CONST0 + 2, j], L[CONST0 + 3, j],
                    L[CONST0 + 4, j], L[CONST0 + 5, j], L[CONST0 + 6, j], L[CONST0 + 7, j],
                    L[CONST0 + 8, j], L[CONST0 + 9, j], L[CONST0 + 10, j],
                )  # fmt: skip
                if q % ANCHOR_STEPS == 0:
                    s_al, c_al = _trig(L[OLD, j])
                else:
                    s_al, c_al = L[S0, j], L[C0, j]
                al, ald, xp, xd, mem, n_ev, st, t_st, s_end, c_end = step_from(
                    cf, L[OLD, j], L[OLD + 1, j], L[OLD + 2, j], L[OLD + 3, j], L[FORCE, j],
                    t, dt, int(L[OLD + 4, j]), EV[:, i], ne[j], i, s_al, c_al,
                )  # fmt: skip
                ne[j] = n_ev
                if st == FAILED:
                    code[j] = RUN_FAILED
                    t_note[j] = t_st
                    bad[i, 0], bad[i, 1], bad[i, 2], bad[i, 3] = al, ald, xp, xd
                    done[j] = k_done
                    active[j] = False
                    n_active -= 1
                    continue
                if st == TOO_MANY_EVENTS:
                    if crowded[j] == 0 and t_note[j] < 0.0:
                        t_note[j] = t_st
                    crowded[j] += 1
                L[AL, j], L[ALD, j], L[XP, j], L[XD, j], L[MEM, j] = al, ald, xp, xd, mem
                L[SK, j], L[CK, j] = s_end, c_end
        if n_active == 0:
            break
    for j in range(nb):
        i = b0 + j
        status[i, 0] = code[j]
        status[i, 1] = done[j] if not active[j] else k_done
        status[i, 2] = t_note[j]
        status[i, 3] = crowded[j]
        status[i, 4] = ne[j]


@numba.njit(parallel=True, cache=True, error_model="numpy")
def closed_loop_lanes(
    P, X0, n_samples, per_sample, dt,
    A, Bm, C, Dm, uoff, yoff, xinit, E,
    lo, hi, saturate, out_idx, gain, offset, std, quantum, Z, dist, width,
    Xo, Yo, Uo, Uro, EV, status, bad,
):  # fmt: skip  # pragma: no cover - compiled
    """:func:`closed_loop_parallel` (no end stops) with blocks of ``width`` trajectories
    stepped as vectorised lanes (:func:`_loop_block`), the blocks spread over threads.

    Same arguments as :func:`closed_loop_parallel` without ``stop``, plus ``width``; the same
    results, bit for bit (each lane runs :func:`_loop_one`'s operations). The outputs are
    time-major: ``Xo`` (rows, 4, B), ``Yo`` (rows, p, B), ``Uo``/``Uro`` (rows, m, B)
    (:func:`_loop_block` writes each value once, contiguous across a block's lanes). And:
    the event slices are laid out row-major over the batch, ``EV`` shape (cap, B, 5) with
    trajectory ``i``'s rows ``EV[:, i]``, so that the first few events of all trajectories
    share a few pages (``(B, cap, 5)`` put every trajectory's first row on its own page: a
    page fault per trajectory on a fresh buffer, ~1,000 of them for B = 1000).

    The blocks are handed out one at a time to whichever thread is free, from an atomic
    counter (:func:`_fetch_add`): which thread runs a block changes nothing in its results.
    Measured against numba's static split (B = 1000 x 1 s, 2 threads, kernel alone, in one
    process alternating, shared 2-vCPU VM): in quiet moments the static split was as fast
    or up to ~1.2 ms (~15 %) faster (minimum 7.2 vs 8.5 ms in two of five runs, 6.7 vs 6.9
    in three; cause not settled: the blocks of both threads interleave in memory); under
    other sessions' load the hand-out with pinned workers
    (:mod:`plants._thread_pinning`) had medians of 10.5-13.3 ms against 12-16.4 ms for
    the static split pinned (a pinned thread on a busy CPU held its whole chunk).
    Again with the library's default (workers unpinned), one process alternating every call,
    8 runs of 80-120 calls each at load 2-4.6: 2-thread medians equal (within 0.1 ms) in
    quiet minutes, the hand-out ~1.8-2.2 ms (~10 %) lower in 4 of the 8 under load; minima
    mixed (static up to 3 ms lower in three runs, the hand-out up to 5 ms lower in three).
    Pinned and quiet the static split's median was ~0.15 ms (2 %) lower. Kept: the median
    is what a caller gets. A variant handing blocks out from both ends (each thread's
    blocks contiguous in memory) measured as the hand-out.
    """
    B = X0.shape[0]
    n_blocks = (B + width - 1) // width
    # Blocks handed out one at a time from a shared counter, not numba's static split into
    # one equal chunk per thread: on a shared machine a thread whose core is busy with other
    # work then takes fewer blocks instead of making every other thread wait for its chunk.
    # Each thread's first iteration takes blocks until none are left; its other iterations
    # find none (numba.get_num_threads() here would keep the kernel out of numba's disk
    # cache: it is a ctypes call).
    next_block = np.zeros(1, dtype=np.int64)
    for _ in numba.prange(n_blocks):
        while True:
            b = _fetch_add(next_block, 1)
            if b >= n_blocks:
                break
            b0 = b * width
            nb = min(width, B - b0)
            _loop_block(
                b0, nb, P, X0, n_samples, per_sample, dt,
                A, Bm, C, Dm, uoff, yoff, xinit, E,
                lo, hi, saturate, out_idx, gain, offset, std, quantum, Z, dist,
                Xo, Yo, Uo, Uro, EV, status, bad,
            )  # fmt: skip
