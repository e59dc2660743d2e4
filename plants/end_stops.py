"""Hard end stops: the pendulum cart's track ends, MACHA's beam ends, the TORA cart's travel.

Opt-in (``end_stops=True`` on :class:`plants.RigSimulation`, :func:`plants.simulate`). A stop
is a position coordinate :math:`q_j` with limits :math:`[q_{lo}, q_{hi}]` (the rig's
``state_limits``) and a coefficient of restitution :math:`e`. When a physics step would carry
:math:`q_j` past a limit, the crossing inside the step is located (Illinois regula falsi on
the step length, as the stick–slip reversals are), the state is advanced to it, and an
inelastic impact is applied there: a generalised impulse :math:`P` on coordinate :math:`j`,

.. math::

    \\Delta\\dot q = M^{-1} e_j P,\\qquad P = -\\frac{(1 + e)\\,\\dot q_j^-}{(M^{-1})_{jj}},

so :math:`\\dot q_j^+ = -e\\,\\dot q_j^-` and the other coordinates (the pendulum's rod) take
the reaction the impulse gives them. The kinetic energy drops by
:math:`\\tfrac12 (1 - e^2)(\\dot q_j^-)^2/(M^{-1})_{jj}` (none for :math:`e = 1`). The rest
of the step then continues from the stop. Each impact is an event of kind
:attr:`plants.events.EventKind.IMPACT` (``position`` = the stop, ``impact_velocity`` =
:math:`\\dot q_j^-`).

**Contact.** A body resting on its stop (at the limit, zero velocity) and pressed into it (the
force that holds it at rest points away from the stop: a stop pushes, never pulls) is held by
it as a constraint for the step: the stop's coordinate has zero acceleration exactly and the
others move under its reaction (the stick–slip stepper's stuck mode, or
:meth:`~plants.stick_slip.StickSlipStepper.held_rhs` on a rig without dry friction). It is
released at the first step start where that force turns outward, as a stuck joint breaks
away (then friction may still hold it). A body pressed into its stop bounces ever shorter
(Zeno); after :data:`MAX_IMPACTS_PER_STEP` impacts in one step the rest of the series (which
lasts less than the bounces already taken) is ended by a perfectly inelastic impact, then
contact as above.

The coefficient :data:`DEFAULT_RESTITUTION` is an assumption (the papers give none): carts
stopped by elastomer bumpers typically rebound with :math:`e \\approx 0.3`–0.6.

:class:`EndStopStepper` runs them on the pure-Python reference stepper
(:class:`plants.stick_slip.StickSlipStepper`) for every rig; the compiled pendulum path runs
the same algorithm for the cart's stop (:mod:`plants._end_stop_kernels`, tested equal), also
in the compiled closed loop and in :func:`plants.simulate_batch`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from plants import _ops
from plants._validation import FloatArray
from plants.errors import InvalidSignal
from plants.events import EventKind, StickSlipEvent
from plants.rig import Rig
from plants.stick_slip import StickSlipStepper, illinois

#: Coefficient of restitution of every stop unless given (assumption: elastomer bumpers).
DEFAULT_RESTITUTION = 0.4
#: Impacts handled in one physics step before the body is left resting at the stop.
MAX_IMPACTS_PER_STEP = 8
#: Which position state each rig's stops limit (the limits come from ``rig.state_limits``).
STOP_STATES = {"pendulum": "x", "macha": "x", "tora": "e"}
#: Crossing tolerance [m] and iteration cap of the stop location (the compiled kernels
#: of :mod:`plants._end_stop_kernels` import these).
LOCATE_TOL = 1e-13
LOCATE_ITERATIONS = 60


@dataclass(frozen=True)
class EndStop:
    """A hard stop on one position coordinate.

    Attributes
    ----------
    state : str
        Position state name (``"x"``).
    lower, upper : float
        Limits [m].
    restitution : float
        Coefficient of restitution in [0, 1].
    """

    state: str
    lower: float
    upper: float
    restitution: float = DEFAULT_RESTITUTION

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lower) and math.isfinite(self.upper)) or (
            self.lower >= self.upper
        ):
            raise InvalidSignal(
                "EndStop limits", "finite lower < upper", f"{self.lower}, {self.upper}"
            )
        if not 0.0 <= self.restitution <= 1.0:
            raise InvalidSignal("restitution", "a number in [0, 1]", repr(self.restitution))


def rig_end_stops(rig: Rig, restitution: float = DEFAULT_RESTITUTION) -> tuple[EndStop, ...]:
    """The rig's hard stops (:data:`STOP_STATES`, limits from ``rig.state_limits``)."""
    state = STOP_STATES.get(rig.name)
    if state is None:
        raise InvalidSignal("rig", f"one of {sorted(STOP_STATES)}", repr(rig.name))
    lo, hi = rig.state_limits[state]
    return (EndStop(state, float(lo), float(hi), float(restitution)),)


def kernel_stop(stop: EndStop) -> FloatArray:
    """The stop as the compiled kernels take it: float64 ``(lower [m], upper [m], e)``, (3,)."""
    return np.array([stop.lower, stop.upper, stop.restitution], dtype=float)


class EndStopStepper:
    """:class:`StickSlipStepper` with hard end stops (same ``step``/``advance``/``events``).

    Parameters
    ----------
    rig : Rig
        The rig model.
    dt : float
        Physics step [s].
    stops : sequence of EndStop
        The stops.
    """

    def __init__(self, rig: Rig, dt: float, stops: Sequence[EndStop]) -> None:
        self.rig = rig
        self.dt = dt
        self.base = StickSlipStepper(rig, dt)
        self.stops = tuple(stops)
        self._stop_index: list[tuple[int, int, int]] = []
        self._held_joint: list[int] = []
        for s in self.stops:
            if s.state not in rig.state_names:
                raise InvalidSignal("EndStop.state", f"one of {rig.state_names}", repr(s.state))
            p = rig.state_names.index(s.state)
            if p not in rig.q_index:
                raise InvalidSignal("EndStop.state", "a position state", repr(s.state))
            j = rig.q_index.index(p)
            self._stop_index.append((p, rig.v_index[j], j))
            # The friction joint on the stop's coordinate (held in contact), or -1.
            fq = rig.friction_coordinates
            k = fq.index(j) if j in fq else -1
            if k < 0 and fq:
                raise InvalidSignal(
                    "EndStop.state",
                    "a friction coordinate of a rig with dry friction (the contact holds it)",
                    repr(s.state),
                )
            self._held_joint.append(k)

    @property
    def events(self) -> list[StickSlipEvent]:
        """Stick–slip and impact events so far."""
        return self.base.events

    def advance(
        self, step0: int, x: list[float], u: Sequence[float], d: Sequence[float], n_steps: int
    ) -> list[float]:
        """``n_steps`` physics steps from step index ``step0`` with ``u`` and ``d`` held."""
        for k in range(n_steps):
            x = self.step((step0 + k) * self.dt, x, u, d)
        return x

    def _penetration(self, x: Sequence[float]) -> tuple[int, float]:
        """The most violated stop and by how much [m] (> 0 beyond it), or (-1, 0)."""
        worst, depth = -1, 0.0
        for i, s in enumerate(self.stops):
            q = x[self._stop_index[i][0]]
            over = max(q - s.upper, s.lower - q)
            if over > depth:
                worst, depth = i, over
        return worst, depth

    def _trial(self, t: float, x: list[float], u: Any, d: Any, h: float) -> list[float]:
        """A sub-step of length ``h`` whose events and mode changes are then forgotten."""
        base = self.base
        n_events, stuck = len(base.events), list(base._stuck)
        out = base._sub_step(t, x, u, d, h)
        del base.events[n_events:]
        base._stuck = stuck
        return out

    def step(self, t: float, x: list[float], u: Sequence[float], d: Sequence[float]) -> list[float]:
        """Advance ``x`` by one physics step, with impacts at the stops and contact on them."""
        base = self.base
        remaining = self.dt
        for _ in range(MAX_IMPACTS_PER_STEP):
            i = self._pressed(t, x, u, d)
            if i >= 0:
                return self._held_step(t, x, u, d, remaining, i)
            n_events, stuck = len(base.events), list(base._stuck)
            xn = base._sub_step(t, x, u, d, remaining)
            i, _ = self._penetration(xn)
            if i < 0:
                return xn
            del base.events[n_events:]  # redo the step up to the impact
            base._stuck = stuck
            s = self.stops[i]
            p, v, j = self._stop_index[i]
            limit = s.upper if xn[p] > s.upper else s.lower
            sign = 1.0 if limit == s.upper else -1.0  # g = sign (q - limit) > 0 beyond
            tau = self._locate(t, x, u, d, remaining, p, v, limit, sign, xn)
            if tau is None:
                # At rest on the stop, not pressed into it at the step start but by its end
                # (the rod's swing turned the contact force): held for the rest of the step.
                return self._held_step(t, x, u, d, remaining, i)
            xt = base._sub_step(t, x, u, d, tau * remaining) if tau > 0 else list(x)
            xt[p] = limit
            x = self._impact(xt, u, d, j, v, s.restitution, t + tau * remaining, i)
            t += tau * remaining
            remaining *= 1.0 - tau
            if remaining <= 1e-15 * self.dt:
                return x
        # Zeno: the bounces of a body pressed into its stop shorten geometrically, and the rest
        # of the series lasts less than the bounces already taken: it ends here, in a
        # perfectly inelastic impact (no event), then contact or a free step.
        for i, s in enumerate(self.stops):
            p, v, j = self._stop_index[i]
            if x[p] == s.upper or x[p] == s.lower:
                x = self._impact(x, u, d, j, v, 0.0, t, i, record=False)
        i = self._pressed(t, x, u, d)
        if i >= 0:
            return self._held_step(t, x, u, d, remaining, i)
        return base._sub_step(t, x, u, d, remaining)

    def _contact_force(
        self, t: float, x: list[float], u: Sequence[float], d: Sequence[float], i: int
    ) -> float:
        """Generalised force [N or N m] on stop ``i``'s coordinate that holds the body at rest.

        With the other friction joints in the modes they take at ``t`` (their events and mode
        changes are forgotten: this is a query).
        """
        rig, base = self.rig, self.base
        j, k = self._stop_index[i][2], self._held_joint[i]
        a0, Minv = rig._accelerations(rig._c, x, u, d, _ops.SCALAR)
        if base._nf <= 1:  # no other friction joint: -a0_j / Minv_jj as the stepper holds it
            return float(-a0[j] / Minv[j][j])
        n_events, stuck = len(base.events), list(base._stuck)
        dirs, held = base._select_modes(t, x, u, d, -1, k)
        del base.events[n_events:]
        base._stuck = stuck
        return float(base._forces(x, a0, Minv, dirs, held)[k])

    def _pressed(self, t: float, x: list[float], u: Sequence[float], d: Sequence[float]) -> int:
        """The stop the body rests on and is pressed into (contact force inward), or -1.

        Resting: at the limit with zero velocity. Pressed: the force that holds it there
        points away from the stop (the stop can push, not pull); otherwise the body is
        free to leave (as a stuck joint breaks away, tested at step starts).
        """
        for i, s in enumerate(self.stops):
            p, v, _ = self._stop_index[i]
            if x[v] != 0.0:
                continue
            if x[p] >= s.upper:
                if self._contact_force(t, x, u, d, i) < 0.0:
                    return i
            elif x[p] <= s.lower and self._contact_force(t, x, u, d, i) > 0.0:
                return i
        return -1

    def _held_step(
        self, t: float, x: list[float], u: Sequence[float], d: Sequence[float], h: float, i: int
    ) -> list[float]:
        """A sub-step of ``h`` [s] in contact with stop ``i``: its coordinate held at rest.

        The contact is a constraint: the stop's coordinate has zero acceleration, the others
        move under its reaction (the stepper's stuck mode, or :meth:`StickSlipStepper.held_rhs`
        on a rig without dry friction).
        """
        base = self.base
        p, v, j = self._stop_index[i]
        k = self._held_joint[i]
        if k >= 0:
            xn = base._sub_step(t, x, u, d, h, held=k)
        else:
            xn = base._rk4(base.held_rhs(u, d, j), list(x), h)
        s = self.stops[i]
        xn[p] = s.upper if x[p] >= s.upper else s.lower
        xn[v] = 0.0
        return xn

    def _locate(
        self,
        t: float,
        x: list[float],
        u: Any,
        d: Any,
        h: float,
        p: int,
        v: int,
        limit: float,
        sign: float,
        x_end: list[float],
    ) -> float | None:
        """Fraction of the step where coordinate ``p`` reaches ``limit`` (Illinois).

        None when the body starts at the stop and never leaves it inward in this step.
        """
        a, ga = 0.0, sign * (x[p] - limit)
        b, gb = 1.0, sign * (x_end[p] - limit)
        if ga >= 0.0:
            if sign * x[v] > 0.0:
                return 0.0  # at the stop, moving into it: the impact is now
            # At the stop moving away (or at rest): find a point inside to bracket from.
            a = 0.5
            for _ in range(40):
                ga = sign * (self._trial(t, x, u, d, a * h)[p] - limit)
                if ga < 0.0:
                    break
                a *= 0.5
            else:
                return None
        return illinois(
            lambda tau: sign * (self._trial(t, x, u, d, tau * h)[p] - limit),
            (a, ga),
            (b, gb),
            iterations=LOCATE_ITERATIONS,
            tol=LOCATE_TOL,
        )

    def _impact(
        self,
        x: list[float],
        u: Any,
        d: Any,
        j: int,
        v: int,
        e: float,
        t: float,
        i: int,
        record: bool = True,
    ) -> list[float]:
        """Apply the impulse that reverses velocity ``v`` (coordinate ``j``) by ``-e``."""
        rig = self.rig
        _, Minv = rig._accelerations(rig._c, x, u, d, _ops.SCALAR)
        v_before = x[v]
        impulse = -(1.0 + e) * v_before / Minv[j][j]
        out = list(x)
        for k, vk in enumerate(rig.v_index):
            out[vk] = x[vk] + Minv[k][j] * impulse
        out[v] = -e * v_before if e > 0.0 else 0.0  # exactly, not through the loop's rounding
        if not record:
            return out
        s = self.stops[i]
        self.base.events.append(
            StickSlipEvent(t, s.state, EventKind.IMPACT, x[self._stop_index[i][0]], 0.0, v_before)
        )
        return out
