"""Fixed-step RK4 integration with exact stick–slip friction, for one trajectory.

The rigs are affine in the dry friction forces :math:`f` at their friction coordinates,
:math:`\\ddot q = a_0 + M^{-1} S f` (:mod:`plants.rig`). Each physics step:

1. **Mode selection** at the start of the step. A friction joint that moves (:math:`v \\ne 0`)
   slips, with kinetic friction :math:`f_j = -\\operatorname{sgn}(v_j) F_{k,j}(|v_j|)`. The joints
   at rest (:math:`v = 0` exactly) are first assumed stuck; the forces that hold them,
   :math:`f_S`, solve :math:`(M^{-1})_{SS} f_S = -(a_0 + M^{-1} S f_{\\bar S})_S` (their
   accelerations vanish). If every :math:`|f_{S,j}| \\le F_{s,j}` (break-away) they stick;
   otherwise the joint with the largest excess is released, moving opposite to the force
   that would have held it, and the rest are re-solved. A stuck joint keeps its velocity and
   acceleration at *exactly* zero, so its position does not creep.
2. **RK4** over the step with these modes frozen (a slipping joint's friction keeps its sign
   through the stages, so its velocity may pass through zero smoothly).
3. **Event location**. If a slipping joint's velocity changed sign, the crossing time within the
   step is found by Illinois regula falsi on the RK4 step length; the state is advanced to it,
   that velocity set to exactly zero, and the rest of the step restarts at 1. (stick, or a
   reversal if static friction cannot hold).

Input ``u`` and disturbance ``d`` are held over each step. Break-away is tested at step starts
only. With ``u`` and ``d`` held, the force on a stuck joint changes inside a step only through
the state of the *other* coordinates (a pendulum swinging on a stuck cart), so if it crosses the
break-away force at :math:`t^*` inside a step, the joint releases at the next step start
:math:`t_k`: :math:`0 \\le t_k - t^* < dt` (tested: the pendulum's rod falling on a stuck cart,
``tests/plants/test_stick_slip.py::test_release_is_late_by_less_than_one_step``, t* = 0.45109 s,
late by 0.41 ms at dt = 0.5 ms and 0.91 ms at 1 ms). During that lag the joint is held by a
force slightly above break-away; the error in the trajectory is O(dt) and vanishes with dt.
Locating the crossing inside the step (as velocity reversals are) would change every golden
trajectory, so it is left as this documented bound.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from plants import _ops
from plants.errors import StepperFailure
from plants.events import EventKind, StickSlipEvent
from plants.rig import Rig

_log = logging.getLogger(__name__)

#: Most zero-crossing events handled inside one physics step before the rest is taken plainly.
_MAX_EVENTS_PER_STEP = 8
#: Velocity tolerance of the event location [m/s or rad/s].
_CROSSING_TOL = 1e-13
_CROSSING_ITERATIONS = 60


def solve_holding_forces(Minv_SS: Sequence[Sequence[float]], rhs: Sequence[float]) -> list[float]:
    """Solve the small system :math:`(M^{-1})_{SS} f_S = r` (1×1 and 2×2 in closed form)."""
    n = len(rhs)
    if n == 1:
        return [rhs[0] / Minv_SS[0][0]]
    if n == 2:
        (a, b), (c, e) = Minv_SS
        det = a * e - b * c
        return [(e * rhs[0] - b * rhs[1]) / det, (a * rhs[1] - c * rhs[0]) / det]
    return [float(v) for v in np.linalg.solve(np.asarray(Minv_SS), np.asarray(rhs))]


def _kinetic_law(rig: Rig, j: int) -> Callable[[float], float]:
    """Dry kinetic friction magnitude of friction joint ``j`` as a function of speed."""
    c = rig._c

    def magnitude(speed: float) -> float:
        return float(rig._kinetic_magnitude(c, j, speed, _ops.SCALAR))

    return magnitude


def illinois(
    g: Callable[[float], float],
    start: tuple[float, float],
    end: tuple[float, float],
    *,
    iterations: int,
    tol: float,
) -> float:
    """Illinois regula falsi for the step fraction where ``g`` changes sign.

    Parameters
    ----------
    g : callable
        ``g(tau)`` for a step fraction ``tau`` in [0, 1]; negative on the start's side.
    start, end : tuple of float
        Bracket ends ``(tau, g(tau))``: the start side with ``g < 0``, the end with ``g >= 0``.
    iterations : int
        Most evaluations of ``g``.
    tol : float
        Stop once ``|g(tau)| <= tol`` (``g``'s unit) or the bracket is narrower than 1e-14.

    Returns
    -------
    float
        The last iterate ``tau`` (1.0 when ``iterations`` is 0); the last call of ``g`` was at it.
    """
    a, ga = start
    b, gb = end
    side = 0
    tau = 1.0
    for _ in range(iterations):
        tau = (a * gb - b * ga) / (gb - ga) if gb != ga else 0.5 * (a + b)
        gt = g(tau)
        if abs(gt) <= tol or b - a <= 1e-14:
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


class StickSlipStepper:
    """Advance one rig state by fixed physics steps with exact stick–slip.

    Parameters
    ----------
    rig : Rig
        The rig model.
    dt : float
        Physics step [s].

    Attributes
    ----------
    events : list of StickSlipEvent
        Every stick, slip and reversal so far.
    """

    def __init__(self, rig: Rig, dt: float) -> None:
        self.rig = rig
        self.dt = dt
        c = rig._c
        self._c = c
        self._nq = rig.n_q
        self._n = rig.n_states
        self._qi = rig.q_index
        self._vi = rig.v_index
        self._fq = rig.friction_coordinates
        self._fv = tuple(rig.v_index[q] for q in self._fq)
        self._fx = tuple(rig.q_index[q] for q in self._fq)
        self._nf = len(self._fq)
        self._names = rig.friction_joint_names
        self._breakaway = [float(rig._breakaway(c, j)) for j in range(self._nf)]
        self._kinetic = [_kinetic_law(rig, j) for j in range(self._nf)]
        self._accel = rig._accelerations
        #: Mode memory: True stuck, False slipping, None not yet classified (start of run).
        self._stuck: list[bool | None] = [None] * self._nf
        self.events: list[StickSlipEvent] = []
        self._cached_key: tuple[Any, ...] | None = None
        self._cached_integrator: Callable[[list[float], float], list[float]] | None = None

    # ------------------------------------------------------------------ modes
    def _forces(
        self,
        x: Sequence[float],
        a0: list[Any],
        Minv: list[list[Any]],
        dirs: list[int],
        stuck: list[bool],
    ) -> list[float]:
        """Friction forces: kinetic on slipping joints, holding forces on stuck ones."""
        f = [0.0] * self._nf
        S = []
        for j in range(self._nf):
            if stuck[j]:
                S.append(j)
            else:
                f[j] = -dirs[j] * self._kinetic[j](abs(x[self._fv[j]]))
        if S:
            fq = self._fq
            rhs = []
            for j in S:
                r = -a0[fq[j]]
                for k in range(self._nf):
                    if not stuck[k]:
                        r -= Minv[fq[j]][fq[k]] * f[k]
                rhs.append(r)
            hold = solve_holding_forces([[Minv[fq[j]][fq[k]] for k in S] for j in S], rhs)
            for j, fj in zip(S, hold, strict=True):
                f[j] = fj
        return f

    def _select_modes(
        self,
        t: float,
        x: list[float],
        u: Sequence[float],
        d: Sequence[float],
        landed: int,
        held: int = -1,
    ) -> tuple[list[int], list[bool]]:
        """Friction modes at the step start: slip directions and stuck flags per joint.

        ``held`` (a friction joint index, -1 for none) is held at rest by an outside
        constraint (an end stop the body is pressed into): stuck whatever its holding force,
        with no event and its mode memory left as it was.
        """
        nf = self._nf
        if held >= 0 and nf == 1:
            return [0], [True]
        if nf == 1:
            v = x[self._fv[0]]
            if v != 0.0:  # the common case: one joint, moving
                self._stuck[0] = False
                return [1 if v > 0.0 else -1], [False]
            a0, Minv = self._accel(self._c, x, u, d, _ops.SCALAR)
            q0 = self._fq[0]
            hold = -a0[q0] / Minv[q0][q0]
            if abs(hold) - self._breakaway[0] > 0.0:
                kind = EventKind.REVERSAL if landed == 0 else EventKind.SLIP
                self._record(t, 0, kind, x, hold)
                self._stuck[0] = False
                return [-1 if hold > 0.0 else 1], [False]
            if landed == 0 or self._stuck[0] is False:
                self._record(t, 0, EventKind.STICK, x, hold)
            self._stuck[0] = True
            return [0], [True]
        dirs = [0] * nf
        stuck = [False] * nf
        for j in range(nf):
            v = x[self._fv[j]]
            if v > 0.0:
                dirs[j] = 1
            elif v < 0.0:
                dirs[j] = -1
            else:
                stuck[j] = True
        if held >= 0:
            dirs[held], stuck[held] = 0, True
        if any(stuck):
            a0, Minv = self._accel(self._c, x, u, d, _ops.SCALAR)
            while True:
                f = self._forces(x, a0, Minv, dirs, stuck)
                worst, excess = -1, 0.0
                for j in range(nf):
                    if j == held:
                        continue
                    if stuck[j] and abs(f[j]) - self._breakaway[j] > excess:
                        worst, excess = j, abs(f[j]) - self._breakaway[j]
                if worst < 0:
                    break
                stuck[worst] = False
                dirs[worst] = -1 if f[worst] > 0 else 1
                kind = EventKind.REVERSAL if worst == landed else EventKind.SLIP
                self._record(t, worst, kind, x, f[worst])
            for j in range(nf):
                if j != held and stuck[j] and (j == landed or self._stuck[j] is False):
                    self._record(t, j, EventKind.STICK, x, f[j])
        for j in range(nf):
            if j != held:
                self._stuck[j] = stuck[j]
        return dirs, stuck

    def _record(self, t: float, j: int, kind: EventKind, x: Sequence[float], f: float) -> None:
        self.events.append(StickSlipEvent(t, self._names[j], kind, float(x[self._fx[j]]), float(f)))
        _log.debug("t=%.6f s %s %s", t, self._names[j], kind.value)

    # ------------------------------------------------------------ integration
    def _make_rhs(
        self, u: Sequence[float], d: Sequence[float], dirs: list[int], stuck: list[bool]
    ) -> Callable[[list[float]], list[float]]:
        """The state derivative with the friction modes, ``u`` and ``d`` frozen.

        A closure specialised to the modes: the hot loop of the simulator, so it avoids
        allocations and generic loops where it can (one friction joint is the common case).
        """
        accel, c, ops = self._accel, self._c, _ops.SCALAR
        n, nq, qi, vi = self._n, self._nq, self._qi, self._vi
        pairs = tuple(zip(qi, vi, strict=True))
        if not self._nf:

            def rhs_free(x: list[float]) -> list[float]:
                a0, _ = accel(c, x, u, d, ops)
                xdot = [0.0] * n
                for i, (p, v) in enumerate(pairs):
                    xdot[p] = x[v]
                    xdot[v] = a0[i]
                return xdot

            return rhs_free
        if self._nf == 1:
            j0, v0 = self._fq[0], self._fv[0]
            if stuck[0]:
                return self.held_rhs(u, d, j0)
            kinetic, sign = self._kinetic[0], dirs[0]

            def rhs_slip(x: list[float]) -> list[float]:
                a0, Minv = accel(c, x, u, d, ops)
                f = -sign * kinetic(abs(x[v0]))
                xdot = [0.0] * n
                for i, (p, v) in enumerate(pairs):
                    xdot[p] = x[v]
                    xdot[v] = a0[i] + Minv[i][j0] * f
                return xdot

            return rhs_slip
        fq, fv, nf = self._fq, self._fv, self._nf

        def rhs(x: list[float]) -> list[float]:
            a0, Minv = accel(c, x, u, d, ops)
            f = self._forces(x, a0, Minv, dirs, stuck)
            xdot = [0.0] * n
            for i in range(nq):
                row = Minv[i]
                acc = a0[i]
                for j in range(nf):
                    acc += row[fq[j]] * f[j]
                xdot[vi[i]] = acc
                xdot[qi[i]] = x[vi[i]]
            for j in range(nf):
                if stuck[j]:
                    xdot[fv[j]] = 0.0
            return xdot

        return rhs

    def held_rhs(
        self, u: Sequence[float], d: Sequence[float], j: int
    ) -> Callable[[list[float]], list[float]]:
        """The state derivative with coordinate ``j`` held at rest and no other dry friction.

        The holding force :math:`f = -a_{0,j} / (M^{-1})_{jj}` on coordinate ``j`` makes its
        acceleration vanish; the other coordinates take its reaction (:math:`M^{-1}_{ij} f`).
        A stuck friction joint (one joint) and a body pressed into an end stop
        (:mod:`plants.end_stops`) both move like this.
        """
        accel, c, ops = self._accel, self._c, _ops.SCALAR
        n = self._n
        pairs = tuple(zip(self._qi, self._vi, strict=True))
        vj = self._vi[j]

        def rhs_held(x: list[float]) -> list[float]:
            a0, Minv = accel(c, x, u, d, ops)
            f = -a0[j] / Minv[j][j]
            xdot = [0.0] * n
            for i, (p, v) in enumerate(pairs):
                xdot[p] = x[v]
                xdot[v] = a0[i] + Minv[i][j] * f
            xdot[vj] = 0.0
            return xdot

        return rhs_held

    def _integrator(
        self, u: Sequence[float], d: Sequence[float], dirs: list[int], stuck: list[bool]
    ) -> Callable[[list[float], float], list[float]]:
        """``integrate(x, h)``: one RK4 step of length ``h`` with the modes frozen.

        A rig may provide a fused scalar RK4 (``_fused_rk4``, the pendulum does) for speed; it
        must agree with the generic path to rounding (tested).
        """
        key = (*u, *d, *dirs, *stuck)
        if key == self._cached_key and self._cached_integrator is not None:
            return self._cached_integrator
        fused = self.rig._fused_rk4(self._c, u, d, dirs, stuck)
        if fused is None:
            rhs = self._make_rhs(u, d, dirs, stuck)
            rk4 = self._rk4

            def fused(x: list[float], h: float) -> list[float]:
                return rk4(rhs, x, h)

        # u and d are held over many steps: reuse the integrator while the modes persist.
        self._cached_key, self._cached_integrator = key, fused
        return fused

    @staticmethod
    def _rk4(f: Callable[[list[float]], list[float]], x: list[float], h: float) -> list[float]:
        """One classical Runge–Kutta step of length ``h`` for ``x' = f(x)``."""
        hh = 0.5 * h
        k1 = f(x)
        k2 = f([a + hh * b for a, b in zip(x, k1, strict=True)])
        k3 = f([a + hh * b for a, b in zip(x, k2, strict=True)])
        k4 = f([a + h * b for a, b in zip(x, k3, strict=True)])
        h6 = h / 6.0
        return [
            a + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
            for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4, strict=True)
        ]

    def _locate(
        self,
        integrate: Callable[[list[float], float], list[float]],
        x: list[float],
        dirs: list[int],
        h: float,
        j: int,
        v_end: float,
    ) -> tuple[float, list[float]]:
        """Fraction ``tau`` of the step where joint ``j``'s velocity crosses zero, and x there."""
        vi, s = self._fv[j], dirs[j]
        last: list[list[float]] = [[]]

        def reversed_velocity(tau: float) -> float:
            # Negated so the start side is negative (negation is exact: same iterates).
            last[0] = integrate(x, tau * h)
            return -(s * last[0][vi])

        tau = illinois(
            reversed_velocity,
            (0.0, -(s * x[vi])),
            (1.0, -(s * v_end)),
            iterations=_CROSSING_ITERATIONS,
            tol=_CROSSING_TOL,
        )
        return tau, last[0]

    def advance(
        self,
        step0: int,
        x: list[float],
        u: Sequence[float],
        d: Sequence[float],
        n_steps: int,
    ) -> list[float]:
        """``n_steps`` physics steps from step index ``step0`` with ``u`` and ``d`` held.

        Step ``k`` starts at ``t = (step0 + k) dt`` [s]. The compiled pendulum stepper
        (:mod:`plants._compiled_pendulum`) offers the same method.

        Parameters
        ----------
        step0 : int
            Index of the first step.
        x : list of float, length n_states
            The state (SI units).
        u : sequence of float, length n_inputs
            Held input.
        d : sequence of float, length n_disturbances
            Held disturbance.
        n_steps : int
            Number of steps.

        Returns
        -------
        list of float
            The state after the steps.
        """
        dt = self.dt
        for k in range(n_steps):
            x = self.step((step0 + k) * dt, x, u, d)
        return x

    def step(self, t: float, x: list[float], u: Sequence[float], d: Sequence[float]) -> list[float]:
        """Advance the state ``x`` by one physics step; see :meth:`_step`.

        Raises
        ------
        StepperFailure
            If the state stops being finite (also when a stage overflows inside ``math``).
        """
        try:
            return self._step(t, x, u, d)
        except (ValueError, OverflowError) as exc:
            raise StepperFailure(t, x) from exc

    def _sub_step(
        self,
        t: float,
        x: list[float],
        u: Sequence[float],
        d: Sequence[float],
        h: float,
        held: int = -1,
    ) -> list[float]:
        """:meth:`step` over a length ``h`` [s] instead of ``dt`` (the end stops split steps).

        ``held``: friction joint held at rest by an end stop (:meth:`_select_modes`).
        """
        try:
            return self._step(t, x, u, d, h, held)
        except (ValueError, OverflowError) as exc:
            raise StepperFailure(t, x) from exc

    def _step(
        self,
        t: float,
        x: list[float],
        u: Sequence[float],
        d: Sequence[float],
        h: float | None = None,
        held: int = -1,
    ) -> list[float]:
        """Advance the state ``x`` (list of floats) from time ``t`` by one physics step.

        ``held``: friction joint held at rest by an end stop (:meth:`_select_modes`).

        Returns
        -------
        list of float
            The state at ``t + dt`` (``t + h`` when ``h`` is given).
        """
        length = self.dt if h is None else h
        if not self._nf:
            xn = self._integrator(u, d, [], [])(x, length)
            if not all(map(math.isfinite, xn)):
                raise StepperFailure(t, x)
            return xn
        remaining, landed = length, -1
        for _ in range(_MAX_EVENTS_PER_STEP):
            dirs, stuck = self._select_modes(t, x, u, d, landed, held)
            integrate = self._integrator(u, d, dirs, stuck)
            xn = integrate(x, remaining)
            if not all(map(math.isfinite, xn)):
                raise StepperFailure(t, x)
            first_tau, first_j, first_x = 2.0, -1, xn
            for j in range(self._nf):
                if stuck[j]:
                    continue
                vi = self._fv[j]
                if dirs[j] * xn[vi] > 0.0:
                    continue
                if x[vi] == 0.0:
                    # Released from rest this step and already back at zero: it barely moved.
                    xn[vi] = 0.0
                    continue
                tau, xt = self._locate(integrate, x, dirs, remaining, j, xn[vi])
                if tau < first_tau:
                    first_tau, first_j, first_x = tau, j, xt
            if first_j < 0:
                return xn
            x = list(first_x)
            x[self._fv[first_j]] = 0.0
            t += first_tau * remaining
            remaining *= 1.0 - first_tau
            landed = first_j
            if remaining <= 1e-15 * self.dt:
                self._select_modes(t, x, u, d, landed, held)
                return x
        dirs, stuck = self._select_modes(t, x, u, d, landed, held)
        _log.warning(
            "more than %d stick-slip events in one step at t=%.6f s", _MAX_EVENTS_PER_STEP, t
        )
        return self._integrator(u, d, dirs, stuck)(x, remaining)
