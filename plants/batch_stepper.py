"""Vectorised fixed-step RK4 with stick–slip for a batch of trajectories (leading batch axis).

The same algorithm as :mod:`plants.stick_slip`, on numpy arrays of shape ``(batch,)`` per state
component: mode selection (holding forces and break-away test) and the RK4 stages are
vectorised over the batch. The rare trajectories in which a slipping joint's velocity crosses
zero during a step are re-stepped one by one with the scalar :class:`StickSlipStepper`, which
locates the crossing exactly, so every trajectory follows the single-trajectory algorithm.
"""

from __future__ import annotations

from collections.abc import Sequence
from types import SimpleNamespace
from typing import Any

import numpy as np

from plants import _ops
from plants._validation import FloatArray
from plants.errors import StepperFailure
from plants.events import EventKind, StickSlipEvent
from plants.rig import Rig
from plants.stick_slip import StickSlipStepper

#: Mode memory codes (as in StickSlipStepper._stuck): unknown / slipping / stuck.
_UNKNOWN, _SLIPPING, _STUCK = -1, 0, 1


def stack_constants(rigs: Sequence[Rig]) -> SimpleNamespace:
    """Stack the rigs' derived constants into arrays of shape (batch,) (tuples elementwise)."""
    first = vars(rigs[0]._c)
    out: dict[str, Any] = {}
    for key, value in first.items():
        column = [vars(r._c)[key] for r in rigs]
        if isinstance(value, tuple):
            out[key] = tuple(
                np.array([c[i] for c in column], dtype=float) for i in range(len(value))
            )
        else:
            out[key] = np.array(column, dtype=float)
    return SimpleNamespace(**out)


class BatchStickSlipStepper:
    """Advance ``batch`` states of one rig type (parameters may differ) by fixed steps.

    Parameters
    ----------
    rigs : sequence of Rig
        One rig per trajectory, all of the same class and variant.
    dt : float
        Physics step [s].

    Attributes
    ----------
    events : list of list of StickSlipEvent
        Per trajectory.
    """

    def __init__(self, rigs: Sequence[Rig], dt: float) -> None:
        self.rigs = list(rigs)
        base = self.rigs[0]
        self.base = base
        self.dt = dt
        self.B = len(self.rigs)
        self._c = stack_constants(self.rigs)
        self._fq = base.friction_coordinates
        self._fv = tuple(base.v_index[q] for q in self._fq)
        self._fx = tuple(base.q_index[q] for q in self._fq)
        self._nf = len(self._fq)
        self._breakaway = [np.asarray(base._breakaway(self._c, j), float) for j in range(self._nf)]
        self._memory = np.full((self.B, self._nf), _UNKNOWN, dtype=int)
        self._scalar: dict[int, StickSlipStepper] = {}
        #: Events of the current step, committed unless the trajectory is re-stepped exactly.
        self._pending: dict[int, list[StickSlipEvent]] = {}
        self._parts: tuple[list[Any], list[list[Any]]] | None = None
        self.events: list[list[StickSlipEvent]] = [[] for _ in range(self.B)]

    # -------------------------------------------------------------- forces
    def _forces(
        self,
        X: list[FloatArray],
        a0: list[Any],
        Minv: list[list[Any]],
        dirs: Any,
        stuck: Any,
    ) -> list[FloatArray]:
        """Kinetic friction on slipping joints, holding forces on stuck ones (vectorised).

        Solves :math:`A f = b` per trajectory with, for a stuck joint j, row
        :math:`A_{jk} = (M^{-1})_{q_j q_k}`, :math:`b_j = -a_{0,q_j}`, and for a slipping joint
        the identity row with :math:`b_j` its kinetic friction.
        """
        nf, fq, c = self._nf, self._fq, self._c
        kin = [
            -dirs[:, j] * self.base._kinetic_magnitude(c, j, np.abs(X[self._fv[j]]), _ops.ARRAY)
            for j in range(nf)
        ]
        if nf == 1:
            s = stuck[:, 0]
            return [np.where(s, -a0[fq[0]] / Minv[fq[0]][fq[0]], kin[0])]
        A: list[list[Any]] = [[0.0] * nf for _ in range(nf)]
        b: list[Any] = [0.0] * nf
        for j in range(nf):
            s = stuck[:, j]
            for k in range(nf):
                A[j][k] = np.where(s, Minv[fq[j]][fq[k]], 1.0 if j == k else 0.0)
            b[j] = np.where(s, -a0[fq[j]], kin[j])
        if nf == 2:
            det = A[0][0] * A[1][1] - A[0][1] * A[1][0]
            f0 = (A[1][1] * b[0] - A[0][1] * b[1]) / det
            f1 = (A[0][0] * b[1] - A[1][0] * b[0]) / det
            # Same floating-point path as the scalar solver where only one joint is stuck.
            only0 = stuck[:, 0] & ~stuck[:, 1]
            only1 = stuck[:, 1] & ~stuck[:, 0]
            r0 = -a0[fq[0]] - Minv[fq[0]][fq[1]] * kin[1]
            r1 = -a0[fq[1]] - Minv[fq[1]][fq[0]] * kin[0]
            f0 = np.where(only0, r0 / Minv[fq[0]][fq[0]], np.where(stuck[:, 0], f0, kin[0]))
            f1 = np.where(only1, r1 / Minv[fq[1]][fq[1]], np.where(stuck[:, 1], f1, kin[1]))
            return [f0, f1]
        M = np.stack(
            [
                np.stack([np.broadcast_to(A[j][k], (self.B,)) for k in range(nf)], -1)
                for j in range(nf)
            ],
            -2,
        )
        rhs = np.stack([np.broadcast_to(b[j], (self.B,)) for j in range(nf)], -1)
        sol = np.linalg.solve(M, rhs[..., None])[..., 0]
        return [sol[:, j] for j in range(nf)]

    def _select_modes(
        self, t: float, X: list[FloatArray], U: list[FloatArray], D: list[FloatArray]
    ) -> tuple[Any, Any]:
        nf = self._nf
        V = np.stack([X[i] for i in self._fv], axis=-1)
        dirs = np.sign(V)
        stuck = V == 0.0
        self._parts = None
        if stuck.any():
            a0, Minv = self.base._accelerations(self._c, X, U, D, _ops.ARRAY)
            self._parts = (a0, Minv)  # the first RK4 stage is at the same point: reuse
            for _ in range(nf):
                f = np.stack(self._forces(X, a0, Minv, dirs, stuck), axis=-1)
                excess = np.where(stuck, np.abs(f) - np.stack(self._breakaway, -1), -np.inf)
                worst = np.argmax(excess, axis=-1)
                rows = np.nonzero(excess[np.arange(self.B), worst] > 0.0)[0]
                if rows.size == 0:
                    break
                cols = worst[rows]
                stuck[rows, cols] = False
                dirs[rows, cols] = np.where(f[rows, cols] > 0, -1.0, 1.0)
                for i, j in zip(rows.tolist(), cols.tolist(), strict=True):
                    self._record(i, t, j, EventKind.SLIP, X, float(f[i, j]))
            else:
                f = np.stack(self._forces(X, a0, Minv, dirs, stuck), axis=-1)
            newly = stuck & (self._memory == _SLIPPING)
            for i, j in zip(*np.nonzero(newly), strict=True):
                self._record(int(i), t, int(j), EventKind.STICK, X, float(f[i, j]))
        self._memory = np.where(stuck, _STUCK, _SLIPPING)
        return dirs, stuck

    def _record(
        self, i: int, t: float, j: int, kind: EventKind, X: list[FloatArray], f: float
    ) -> None:
        name = self.base.friction_joint_names[j]
        event = StickSlipEvent(t, name, kind, float(X[self._fx[j]][i]), f)
        self._pending.setdefault(i, []).append(event)

    # ---------------------------------------------------------- integration
    def _rhs(
        self,
        X: list[FloatArray],
        U: list[FloatArray],
        D: list[FloatArray],
        dirs: Any,
        stuck: Any,
        parts: tuple[list[Any], list[list[Any]]] | None = None,
    ) -> list[FloatArray]:
        base = self.base
        a0, Minv = parts or base._accelerations(self._c, X, U, D, _ops.ARRAY)
        xdot: list[Any] = [None] * base.n_states
        f = self._forces(X, a0, Minv, dirs, stuck) if self._nf else []
        for i in range(base.n_q):
            acc = a0[i]
            for j, qj in enumerate(self._fq):
                acc = acc + Minv[i][qj] * f[j]
            xdot[base.v_index[i]] = acc
            xdot[base.q_index[i]] = X[base.v_index[i]]
        for j in range(self._nf):
            xdot[self._fv[j]] = np.where(stuck[:, j], 0.0, xdot[self._fv[j]])
        shape = (self.B,)
        return [v if np.shape(v) == shape else np.broadcast_to(v, shape) for v in xdot]

    def _rk4(
        self,
        X: list[FloatArray],
        U: list[FloatArray],
        D: list[FloatArray],
        dirs: Any,
        stuck: Any,
        h: float,
        parts: tuple[list[Any], list[list[Any]]] | None = None,
    ) -> list[FloatArray]:
        k1 = self._rhs(X, U, D, dirs, stuck, parts)
        k2 = self._rhs([x + 0.5 * h * k for x, k in zip(X, k1, strict=True)], U, D, dirs, stuck)
        k3 = self._rhs([x + 0.5 * h * k for x, k in zip(X, k2, strict=True)], U, D, dirs, stuck)
        k4 = self._rhs([x + h * k for x, k in zip(X, k3, strict=True)], U, D, dirs, stuck)
        h6 = h / 6.0
        return [
            x + h6 * (a + 2.0 * b + 2.0 * c + d)
            for x, a, b, c, d in zip(X, k1, k2, k3, k4, strict=True)
        ]

    def _scalar_stepper(self, i: int) -> StickSlipStepper:
        if i not in self._scalar:
            self._scalar[i] = StickSlipStepper(self.rigs[i], self.dt)
        return self._scalar[i]

    def advance(
        self, step0: int, X: FloatArray, U: FloatArray, D: FloatArray, n_steps: int
    ) -> FloatArray:
        """``n_steps`` steps from step index ``step0`` (``t = (step0 + k) dt``), inputs held.

        ``X`` (batch, n_states), ``U`` (batch, m), ``D`` (batch, q); returns the new states. The
        compiled pendulum batch (:mod:`plants._compiled_pendulum`) offers the same method.
        """
        for k in range(n_steps):
            X = self.step((step0 + k) * self.dt, X, U, D)
        return X

    def step(self, t: float, X: FloatArray, U: FloatArray, D: FloatArray) -> FloatArray:
        """Advance ``X`` (batch, n_states) by one step with ``U`` (batch, m), ``D`` (batch, q)."""
        Xc = [np.ascontiguousarray(X[:, k]) for k in range(X.shape[1])]
        Uc = [U[:, k] for k in range(U.shape[1])]
        Dc = [D[:, k] for k in range(D.shape[1])]
        if not self._nf:
            out = np.stack(self._rk4(Xc, Uc, Dc, None, None, self.dt), axis=-1)
            if not np.all(np.isfinite(out)):
                bad = int(np.nonzero(~np.isfinite(out).all(axis=1))[0][0])
                raise StepperFailure(t, X[bad])
            return out
        memory_before = self._memory.copy()
        self._pending = {}
        dirs, stuck = self._select_modes(t, Xc, Uc, Dc)
        out = np.stack(self._rk4(Xc, Uc, Dc, dirs, stuck, self.dt, self._parts), axis=-1)
        V_new = out[:, list(self._fv)]
        crossed = (~stuck) & (dirs * V_new <= 0.0)
        redo = np.nonzero(crossed.any(axis=1) | ~np.isfinite(out).all(axis=1))[0].tolist()
        for i in redo:
            # The scalar stepper redoes this step exactly (mode selection, event location).
            self._pending.pop(i, None)
            stepper = self._scalar_stepper(i)
            stepper._stuck = [None if m == _UNKNOWN else m == _STUCK for m in memory_before[i]]
            n_before = len(stepper.events)
            out[i] = stepper.step(t, X[i].tolist(), U[i].tolist(), D[i].tolist())
            self.events[i].extend(stepper.events[n_before:])
            self._memory[i] = [
                _UNKNOWN if m is None else (_STUCK if m else _SLIPPING) for m in stepper._stuck
            ]
        for i, events in self._pending.items():
            self.events[i].extend(events)
        return out
