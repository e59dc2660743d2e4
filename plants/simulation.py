"""The steppable rig physics: ``RigSimulation`` (used by ``simulate()`` and the rig emulator)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from plants import _compiled_pendulum
from plants._validation import FloatArray, as_vector, check_step
from plants.end_stops import EndStop, EndStopStepper, kernel_stop, rig_end_stops
from plants.errors import InvalidSignal
from plants.events import StickSlipEvent
from plants.rig import Rig
from plants.sensors import SensorChannel, SensorLags, SensorSuite, resolve_sensors
from plants.stick_slip import StickSlipStepper

#: A disturbance: a constant vector, or ``d(t, x) -> vector`` evaluated at every physics step.
Disturbance = Callable[[float, FloatArray], Any] | Sequence[float] | FloatArray | None


class RigSimulation:
    """A rig's nonlinear physics advanced in fixed steps with exact stick–slip.

    Parameters
    ----------
    plant : Rig
        The rig model.
    x0 : array_like, shape (n_states,), optional
        Initial state (default ``plant.default_x0``).
    dt : float
        Physics step [s] (RK4 with stick–slip event location, :mod:`plants.stick_slip`).
    seed : int or numpy.random.Generator, optional
        Seed of the sensor noise.
    sensors : SensorSuite, "ideal", "default" or None
        Sensor models applied by :meth:`measure` (None: noise-free).
    friction : bool
        False removes every friction term (dry and viscous) from the model.
    saturate : bool
        Clip commands to ``plant.input_limits`` (the actuator's saturation).
    end_stops : bool or sequence of EndStop
        Hard end stops with inelastic impacts (:mod:`plants.end_stops`): False (default)
        none, True the rig's own (track / beam / travel ends, restitution
        :data:`plants.end_stops.DEFAULT_RESTITUTION`), or explicit stops. The compiled
        pendulum path models the cart's stop (:mod:`plants._end_stop_kernels`); other stops
        run on the reference stepper.
    compiled : bool or None
        Physics engine. None (default): the numba-compiled stepper for the
        :class:`~plants.CartPendulum` when numba is installed, else the pure-Python reference
        :class:`~plants.stick_slip.StickSlipStepper` (same algorithm, equal to rounding);
        False: always the reference; True: compiled or raise
        (:func:`plants._compiled_pendulum.resolve`). The attribute ``compiled`` tells which
        one runs.

    Examples
    --------
    >>> import plants
    >>> sim = plants.RigSimulation(plants.CartPendulum(input_form="force"), dt=1e-3)
    >>> sim.advance([3.0], 0.5)   # below the 4 N break-away: the cart stays put
    >>> float(sim.x[2]), round(sim.t, 9)
    (0.0, 0.5)
    """

    def __init__(
        self,
        plant: Rig,
        *,
        x0: object = None,
        dt: float = 1e-3,
        seed: int | np.random.Generator | None = None,
        sensors: SensorSuite | str | Sequence[SensorChannel] | None = None,
        friction: bool = True,
        saturate: bool = True,
        compiled: bool | None = None,
        end_stops: bool | Sequence[EndStop] = False,
    ) -> None:
        if not isinstance(plant, Rig):
            raise TypeError(f"plant must be a plants.Rig; got {type(plant).__name__}")
        self.plant = plant
        self.model = plant if friction else plant.frictionless()
        self.dt = check_step(dt)
        self.friction = friction
        self.saturate = saturate
        self.sensors = resolve_sensors(sensors, plant)
        self._ideal_sensors = self.sensors.is_ideal
        self._output_index = plant.output_state_index
        self._rng = _noise_rng(seed)
        start = plant.default_x0 if x0 is None else x0
        self._x = as_vector(start, plant.n_states, "x0").tolist()
        self._steps = 0
        stops = self._end_stops(end_stops)
        # The compiled pendulum models one stop, on the cart position.
        cart_stop = len(stops) == 1 and stops[0].state == "x"
        if stops and compiled and not cart_stop:
            raise ValueError(
                "end_stops: the compiled pendulum path models only one stop on 'x'; use "
                "compiled=None or False (the reference stepper runs these)"
            )
        module = (
            _compiled_pendulum.resolve(compiled, self.model) if not stops or cart_stop else None
        )
        self._stepper: (
            StickSlipStepper | _compiled_pendulum.CompiledPendulumStepper | EndStopStepper
        )
        if module is not None:
            stop = kernel_stop(stops[0]) if stops else None
            self._stepper = _compiled_pendulum.CompiledPendulumStepper(
                self.model, self.dt, module, stop
            )
        elif stops:
            self._stepper = EndStopStepper(self.model, self.dt, stops)
        else:
            self._stepper = StickSlipStepper(self.model, self.dt)
        self.compiled = module is not None
        self.end_stops = stops
        #: The cart stop for the compiled kernels, (lower, upper, restitution) or None.
        self._compiled_stop = kernel_stop(stops[0]) if module is not None and stops else None
        self._lags = (
            SensorLags(self.sensors, np.array([self._x[i] for i in self._output_index]))
            if self.sensors.has_lag
            else None
        )
        self._lo, self._hi = (v.tolist() for v in plant.input_limits)
        self.u_applied = np.zeros(plant.n_inputs)

    def _end_stops(self, end_stops: bool | Sequence[EndStop]) -> tuple[EndStop, ...]:
        """The stops to model (``True``: the rig's own), checked against ``x0``."""
        if end_stops is False:
            return ()
        stops = rig_end_stops(self.plant) if end_stops is True else tuple(end_stops)
        for s in stops:
            q = self._x[self.plant.state_names.index(s.state)]
            if not s.lower <= q <= s.upper:
                raise InvalidSignal(
                    "x0", f"{s.state} within the end stops [{s.lower:g}, {s.upper:g}]", f"{q:g}"
                )
        return stops

    @property
    def t(self) -> float:
        """Simulation time [s] (an integer number of physics steps)."""
        return self._steps * self.dt

    @property
    def x(self) -> FloatArray:
        """The current true state (a copy)."""
        return np.array(self._x)

    @property
    def events(self) -> tuple[StickSlipEvent, ...]:
        """Every stick–slip event so far."""
        return tuple(self._stepper.events)

    def steps_for(self, duration_s: float) -> int:
        """Number of physics steps in ``duration_s``; it must be a multiple of ``dt``."""
        duration = float(duration_s)
        if not math.isfinite(duration) or duration < 0:
            raise InvalidSignal("duration_s", "a finite number of seconds >= 0", repr(duration_s))
        n = round(duration / self.dt)
        if abs(n * self.dt - duration) > 1e-9 * max(duration, self.dt):
            raise InvalidSignal(
                "duration_s", f"an integer multiple of dt = {self.dt:g} s", f"{duration:g} s"
            )
        return int(n)

    def apply_limits(self, u: object) -> FloatArray:
        """Validate a command and saturate it (if ``saturate``) to the actuator limits."""
        uv = as_vector(u, self.plant.n_inputs, "u")
        return self.plant.saturate(uv) if self.saturate else uv

    def advance(self, u: object, duration_s: float, d: Disturbance = None) -> None:
        """Integrate over ``duration_s`` with the command ``u`` held (zero-order hold).

        Parameters
        ----------
        u : array_like, shape (n_inputs,)
            Command, saturated to the actuator limits when ``saturate`` is true.
        duration_s : float
            How long to hold it [s]; an integer multiple of ``dt``.
        d : array_like (n_disturbances,) or callable, optional
            Disturbance: constant, or ``d(t, x)`` evaluated at the start of every physics step
            and held over it.
        """
        uv = self.apply_limits(u)
        n = self.steps_for(duration_s)
        held: Callable[..., Any] | list[float]
        if callable(d):
            held = d
        else:
            held = as_vector(d, self.plant.n_disturbances, "d", allow_none=True).tolist()
        self._integrate(uv, n, held)

    def _integrate(self, u: FloatArray, n: int, d: Callable[..., Any] | list[float]) -> None:
        """``n`` physics steps with the checked command ``u`` and disturbance list or callable."""
        self.u_applied = u
        us = u.tolist()
        step = self._stepper.step
        dt = self.dt
        if self._lags is not None:
            # Lagged sensors follow the true outputs at every physics step.
            out = self._output_index
            for _ in range(n):
                t = self._steps * dt
                ds = self.disturbance_at(d, t, self._x) if callable(d) else d
                y0 = np.array([self._x[i] for i in out])
                self._x = step(t, self._x, us, ds)
                self._lags.update(y0, np.array([self._x[i] for i in out]), dt)
                self._steps += 1
            return
        if callable(d):
            for _ in range(n):
                t = self._steps * dt
                ds = self.disturbance_at(d, t, self._x)
                self._x = step(t, self._x, us, ds)
                self._steps += 1
            return
        self._x = self._stepper.advance(self._steps, self._x, us, d, n)
        self._steps += n

    def disturbance_at(self, d: Disturbance, t: float, x: Sequence[float]) -> list[float]:
        """Evaluate a disturbance (constant or ``d(t, x)``) as a checked list of floats."""
        q = self.plant.n_disturbances
        if not callable(d):
            return as_vector(d, q, "d", allow_none=True).tolist()
        value = d(t, np.array(x))
        return as_vector(value, q, f"disturbance(t={t:g})").tolist()

    def measure(self) -> FloatArray:
        """The measured outputs (n_outputs,) with the sensor models applied."""
        y = np.array([self._x[i] for i in self._output_index])
        if self._ideal_sensors:
            return y
        if self._lags is not None:
            y = self._lags.apply(y)
        return self.sensors.measure(y, self._rng)


def _noise_rng(seed: object) -> np.random.Generator:
    """The sensor-noise generator for ``seed`` (None, an integer >= 0 or a Generator).

    Raises
    ------
    InvalidSignal
        Naming ``seed`` (numpy's own message does not) for a negative or non-integer seed.
    """
    if isinstance(seed, np.random.Generator):
        return seed
    expected = "None, an integer >= 0 or a numpy.random.Generator"
    if isinstance(seed, bool | float | str):
        raise InvalidSignal("seed", expected, f"{seed!r} ({type(seed).__name__})")
    if isinstance(seed, int | np.integer) and seed < 0:
        raise InvalidSignal("seed", expected, repr(seed))
    try:
        return np.random.default_rng(seed)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidSignal("seed", expected, f"{seed!r} ({exc})") from exc
