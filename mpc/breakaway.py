"""Dead-band-aware break-away integral: stiction compensation for a joint the MPC cannot push.

A body held by stiction (break-away force ``f_s``) stops wherever the force a linear law asks
for falls below ``f_s``: a dead band in position around the reference. When the body is not
actuated directly (MACHA's cart moves only by the beam's tilt), no feedforward on the actuator
can cancel its friction, but the prediction model can carry it: the MPC is given a known force
``F̂`` on the body (``x⁺ = A x + B u + b_F F̂``), and plans the push, here a beam-angle offset
``≈ −F̂ / (m g)``, that balances it. :class:`BreakawayIntegrator` produces ``F̂`` from the
position error ``e = r − x`` and the measured position:

- **stuck outside the band** (no motion over ``window`` samples for ``dwell`` samples, and
  ``|e| > tolerance``): ``F̂`` ramps at ``ramp_rate`` against the motion the reference asks for
  (``F̂ ← F̂ − ρ̇ dt · sign e``), so the push grows until the body breaks away. A stuck phase
  after a move toward the same side starts the ramp at ``restart · F̂_b`` (``F̂_b`` the level of
  the last break-away); an error of the other sign (overshoot) starts it at 0;
- **moving**: ``F̂ = −κ f_c sign(v)`` (under-compensated kinetic friction, ``κ < 1``: the body
  decelerates a little early and stops short rather than past the reference, so the approach
  is a staircase that converges instead of a hunting limit cycle);
- **an approach move** (a break-away from a ramp within ``approach_band`` of the reference):
  ``F̂ = +β f_c sign(v)`` while it moves, a force *along* the motion, so the MPC takes the push
  back at once (the stop half of "push beyond break-away, then stop inside the band"): at
  break-away the friction drops from ``f_s`` to ``f_c`` and, without the brake, the body
  gains speed until the push is gone, which makes each step of the staircase larger;
- **stuck inside the band**: ``F̂`` returns to 0 at ``ramp_rate`` (no integral action inside the
  band: stiction holds the body, and pushing it again would only start hunting).

Stick detection uses the measured position (its displacement over ``window`` samples below
``stopped_speed · window · dt``), not a state estimate: a Kalman filter whose model has no
friction keeps predicting motion of a stuck body, and its velocity estimate does not settle
at zero.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from mpc.errors import InvalidParameter, NonFiniteInput


def _positive(name: str, value: float, unit: str) -> float:
    if not (np.isfinite(value) and value > 0):
        raise InvalidParameter(name, f"a finite value > 0 [{unit}]", value)
    return float(value)


class BreakawayIntegrator:
    """The stiction force ``F̂`` [N] for the prediction model (see the module docstring).

    Parameters
    ----------
    sample_time : float
        Controller period ``dt`` [s], > 0.
    kinetic_force_n : float
        Coulomb level ``f_c`` of the body's friction [N], ≥ 0.
    ramp_rate_n_s : float
        Ramp rate of ``F̂`` while stuck [N/s], > 0.
    force_limit_n : float
        Bound on ``|F̂|`` [N] (anti-windup), > 0; e.g. twice the break-away force.
    tolerance_m : float
        Half-width of the band in which the integral action stops [m], > 0.
    stopped_speed_m_s : float
        Speed below which the body counts as stuck [m/s], > 0.
    kinetic_compensation : float
        ``κ`` in ``[0, 1]``, the fraction of ``f_c`` carried while moving.
    restart_fraction : float
        ``restart`` in ``[0, 1]``: a new stuck phase on the same side starts at this fraction
        of the last break-away level.
    window_samples : int
        Samples over which the displacement is measured, ≥ 1.
    dwell_samples : int
        Consecutive stuck samples before the ramp starts, > ``window_samples``: until the
        window is full, no motion can be measured and the samples count as still, so a shorter
        dwell would call a body that moves from the first sample stuck (and record a spurious
        break-away when the full window shows it moving).
    approach_band_m : float
        A break-away from a ramp with ``|e|`` below this is an approach move [m], ≥ 0
        (0: no approach moves).
    approach_brake : float
        ``β`` in ``[0, 1]``, the fraction of ``f_c`` carried along the motion in an approach
        move.

    Examples
    --------
    A body stuck 10 mm short of its reference: after the dwell, ``F̂`` ramps at −1 N/s.

    >>> integ = BreakawayIntegrator(sample_time=0.01, kinetic_force_n=1.0, ramp_rate_n_s=1.0,
    ...     force_limit_n=3.0, tolerance_m=5e-3, stopped_speed_m_s=5e-3, dwell_samples=20)
    >>> forces = [integ.update(0.01, 0.5) for _ in range(30)]
    >>> round(forces[-1], 6)
    -0.11
    """

    def __init__(
        self,
        *,
        sample_time: float,
        kinetic_force_n: float,
        ramp_rate_n_s: float,
        force_limit_n: float,
        tolerance_m: float,
        stopped_speed_m_s: float,
        kinetic_compensation: float = 0.5,
        restart_fraction: float = 0.8,
        window_samples: int = 10,
        dwell_samples: int = 20,
        approach_band_m: float = 0.0,
        approach_brake: float = 0.0,
    ) -> None:
        self.sample_time = _positive("sample_time", sample_time, "s")
        if not (np.isfinite(kinetic_force_n) and kinetic_force_n >= 0):
            raise InvalidParameter("kinetic_force_n", "a finite force ≥ 0 [N]", kinetic_force_n)
        self.kinetic_force_n = float(kinetic_force_n)
        self.ramp_rate_n_s = _positive("ramp_rate_n_s", ramp_rate_n_s, "N/s")
        self.force_limit_n = _positive("force_limit_n", force_limit_n, "N")
        self.tolerance_m = _positive("tolerance_m", tolerance_m, "m")
        self.stopped_speed_m_s = _positive("stopped_speed_m_s", stopped_speed_m_s, "m/s")
        if not (np.isfinite(approach_band_m) and approach_band_m >= 0):
            raise InvalidParameter("approach_band_m", "a finite distance ≥ 0 [m]", approach_band_m)
        self.approach_band_m = float(approach_band_m)
        for name, value in (
            ("kinetic_compensation", kinetic_compensation),
            ("restart_fraction", restart_fraction),
            ("approach_brake", approach_brake),
        ):
            if not (np.isfinite(value) and 0.0 <= value <= 1.0):
                raise InvalidParameter(name, "a fraction in [0, 1]", value)
        self.kinetic_compensation = float(kinetic_compensation)
        self.restart_fraction = float(restart_fraction)
        self.approach_brake = float(approach_brake)
        for name, count in (("window_samples", window_samples), ("dwell_samples", dwell_samples)):
            if int(count) != count or count < 1:
                raise InvalidParameter(name, "an integer ≥ 1", count)
        if dwell_samples <= window_samples:
            raise InvalidParameter(
                "dwell_samples",
                f"an integer > window_samples = {int(window_samples)} (the samples before the "
                "position window is full count as still)",
                dwell_samples,
            )
        self.window_samples = int(window_samples)
        self.dwell_samples = int(dwell_samples)
        self.reset()

    def reset(self) -> None:
        """Back to ``F̂ = 0``, nothing measured, no break-away seen."""
        self._positions: deque[float] = deque(maxlen=self.window_samples + 1)
        self._force = 0.0
        self._breakaway = 0.0
        self._stuck_for = 0
        self._was_stuck = True
        self._approach = False
        self.n_breakaways = 0

    @property
    def force_n(self) -> float:
        """The current ``F̂`` [N]."""
        return self._force

    @property
    def breakaway_force_n(self) -> float:
        """``F̂`` at the last break-away [N] (0 before the first)."""
        return self._breakaway

    @property
    def approaching(self) -> bool:
        """True during an approach move (the brake is on)."""
        return self._approach

    @property
    def stuck(self) -> bool:
        """True once the body has been still for ``dwell_samples``."""
        return self._stuck_for >= self.dwell_samples

    def update(self, error_m: float, position_m: float) -> float:
        """One sample: the tracking error ``e = r − x`` [m] and the measured position [m].

        Returns
        -------
        float
            ``F̂`` [N], the friction force on the body for the prediction model; always finite
            and within ``±force_limit_n``.

        Raises
        ------
        NonFiniteInput
            For a non-finite ``error_m`` or ``position_m``.
        """
        for name, value in (("error_m", error_m), ("position_m", position_m)):
            if not np.isfinite(value):
                raise NonFiniteInput(name, value)
        e = float(error_m)
        self._positions.append(float(position_m))
        displacement = self._positions[-1] - self._positions[0]
        threshold = self.stopped_speed_m_s * self.window_samples * self.sample_time
        full = len(self._positions) > self.window_samples
        moving = full and abs(displacement) >= threshold
        self._stuck_for = 0 if moving else self._stuck_for + 1
        step = self.ramp_rate_n_s * self.sample_time
        if moving:
            if self._was_stuck and self._force != 0.0:
                self._breakaway = self._force
                self.n_breakaways += 1
                self._approach = abs(e) < self.approach_band_m
            self._was_stuck = False
            factor = self.approach_brake if self._approach else -self.kinetic_compensation
            self._force = factor * self.kinetic_force_n * math.copysign(1.0, displacement)
        elif self._approach and not self.stuck:
            # An approach move has just stopped: the brake ends with the motion (held through
            # the dwell it would keep tilting the beam back and push the body the other way).
            self._force = 0.0
        elif self.stuck:
            self._approach = False
            if not self._was_stuck:
                # A new stuck phase: restart near the last break-away level when the reference
                # is still on the side that break-away pushed toward, else from zero.
                self._was_stuck = True
                same_side = self._breakaway * e < 0.0
                self._force = self.restart_fraction * self._breakaway if same_side else 0.0
            if abs(e) > self.tolerance_m:
                if self._force * e > 0.0:  # the stored force pushes away from the reference
                    self._force = 0.0
                self._force -= math.copysign(step, e)
            else:
                self._force -= math.copysign(min(abs(self._force), step), self._force)
        limit = self.force_limit_n
        self._force = min(limit, max(-limit, self._force))
        return self._force
