"""``simulate()``: a sampled controller in closed loop with a rig's nonlinear physics."""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from plants import _compiled_closed_loop
from plants._validation import FloatArray, as_vector, check_step
from plants.end_stops import EndStop
from plants.errors import InvalidSignal, SampleTimeMismatch
from plants.rig import Rig
from plants.sensors import SensorChannel, SensorSuite
from plants.simulation import Disturbance, RigSimulation
from plants.trajectory import Trajectory

_log = logging.getLogger(__name__)


def controller_steps(sample_time: object, dt: float) -> int:
    """Physics steps per controller sample; raise :class:`SampleTimeMismatch` unless integral."""
    try:
        ts = float(sample_time)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise InvalidSignal(
            "controller.sample_time", "a number of seconds", repr(sample_time)
        ) from exc
    if not math.isfinite(ts) or ts <= 0:
        raise InvalidSignal("controller.sample_time", "a positive finite number", repr(ts))
    ratio = ts / dt
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * ratio:
        raise SampleTimeMismatch(ts, dt)
    return int(n)


def rig_meta(plant: Rig) -> dict[str, Any]:
    """JSON-ready description of a rig: name, variant/input form and every parameter."""
    meta: dict[str, Any] = {"rig": plant.name, "params": dataclasses.asdict(plant.params)}
    for attr in ("input_form", "variant", "arm_encoder"):
        if hasattr(plant, attr):
            meta[attr] = getattr(plant, attr)
    return meta


def simulate(
    plant: Rig,
    controller: Any,
    t_final: float,
    *,
    x0: object = None,
    dt: float = 1e-3,
    disturbance: Disturbance = None,
    sensors: SensorSuite | str | Sequence[SensorChannel] | None = None,
    seed: int | np.random.Generator | None = None,
    saturate: bool = True,
    friction: bool = True,
    meta: dict[str, Any] | None = None,
    compiled: bool | None = None,
    end_stops: bool | Sequence[EndStop] = False,
) -> Trajectory:
    """Simulate a sampled controller on a rig.

    At every sample instant :math:`t_k = k T_s` the sensors measure :math:`y_k`, the controller
    returns :math:`u_k` = ``controller.step(t_k, y_k)`` (checked by
    :func:`controllers.checked_command`), the actuator saturates it to the rig's limits, and
    the physics integrates over :math:`[t_k, t_{k+1})` with it held (zero-order hold) in fixed
    steps of ``dt`` with exact stick–slip (:class:`RigSimulation`).

    Parameters
    ----------
    plant : Rig
        The rig model.
    controller : controllers.Controller
        Anything with ``sample_time`` [s], ``reset()`` and ``step(t, y) -> u``;
        :class:`plants.OpenLoop` plays a fixed command. ``sample_time`` must be an integer
        multiple of ``dt``.
    t_final : float
        Duration [s], finite and > 0; the run has ``floor(t_final / sample_time) + 1``
        samples from t = 0.
    x0 : array_like, shape (n_states,), optional
        Initial state (default ``plant.default_x0``).
    dt : float
        Physics step [s].
    disturbance : array_like or callable, optional
        Constant disturbance vector (n_disturbances,) or ``d(t, x)`` evaluated every physics
        step (e.g. :meth:`plants.Tora.exosystem_disturbance`).
    sensors : SensorSuite, "ideal", "default" or None
        Sensor models (None: noise-free).
    seed : int or numpy.random.Generator, optional
        Seed of the sensor noise (an integer >= 0); the same seed gives the same trajectory.
    saturate : bool
        Apply the actuator saturation.
    friction : bool
        False simulates the rig without friction.
    meta : dict, optional
        Extra entries for ``Trajectory.meta``.
    compiled : bool or None
        Physics engine (:class:`RigSimulation`): None uses the numba-compiled pendulum stepper
        when available, False forces the pure-Python reference, True requires the compiled one.
        With the compiled physics, a controller that offers ``linear_law()`` (a
        :class:`plants.LinearLaw`: :class:`controllers.LTIController`, state feedback) runs
        inside the same kernel (:mod:`plants._compiled_closed_loop`; constant disturbances and
        lag-free sensors), with the same trajectory; ``meta["engine"]`` says which ran.
    end_stops : bool or sequence of EndStop
        Hard end stops (:class:`RigSimulation`; impacts are events of kind ``IMPACT``).

    Returns
    -------
    Trajectory

    Raises
    ------
    SampleTimeMismatch
        If ``controller.sample_time`` is not a multiple of ``dt``.
    controllers.NonFiniteCommand
        If the controller returns NaN or infinity.

    Examples
    --------
    >>> import plants
    >>> rig = plants.Tora()
    >>> traj = plants.simulate(rig, plants.OpenLoop([0.0], 0.01), 1.0, x0=[0.01, 0, 0, 0])
    >>> traj.x.shape, round(float(traj.t[-1]), 9)
    ((101, 4), 1.0)
    """
    if not isinstance(plant, Rig):
        raise TypeError(f"plant must be a plants.Rig; got {type(plant).__name__}")
    for attr in ("sample_time", "step", "reset"):
        if not hasattr(controller, attr):
            raise TypeError(
                f"controller must follow the controllers.Controller protocol (sample_time, "
                f"reset(), step(t, y)); {type(controller).__name__} has no {attr!r}"
            )
    dt = check_step(dt)
    per_sample = controller_steps(controller.sample_time, dt)
    ts = per_sample * dt
    tf = check_step(t_final, "t_final")  # > 0: a run has at least one step to take
    n_samples = math.floor(tf / ts + 1e-9)
    sim = RigSimulation(
        plant,
        x0=x0,
        dt=dt,
        seed=seed,
        sensors=sensors,
        friction=friction,
        saturate=saturate,
        compiled=compiled,
        end_stops=end_stops,
    )
    n, m, p, q = plant.n_states, plant.n_inputs, plant.n_outputs, plant.n_disturbances
    rows = n_samples + 1
    T = np.empty(rows)
    X, Y, D = np.empty((rows, n)), np.empty((rows, p)), np.empty((rows, q))
    U, U_req = np.empty((rows, m)), np.empty((rows, m))
    source = getattr(controller, "name", type(controller).__name__)
    controller.reset()
    if callable(disturbance):
        held: Any = disturbance
    else:
        held = as_vector(disturbance, q, "disturbance", allow_none=True).tolist()
    lo, hi = plant.input_limits
    law = (
        _compiled_closed_loop.linear_law_of(controller, sim.model, compiled, held, sim.sensors)
        if sim.compiled
        else None
    )
    if law is not None and controller_steps(law.sample_time, dt) != per_sample:
        raise InvalidSignal(
            "controller.linear_law().sample_time",
            f"{ts:g} s (as sample_time)",
            f"{law.sample_time:g} s",
        )
    if law is not None:
        T[:] = np.arange(rows) * per_sample * dt
        D[:] = held
        out = _compiled_closed_loop.run(
            [sim.model],
            law,
            np.asarray(sim._x, dtype=float)[None, :],
            n_samples=n_samples,
            per_sample=per_sample,
            dt=dt,
            sensors=sim.sensors,
            rng=sim._rng,
            disturbance=np.asarray(held, dtype=float)[None, :],
            lo=lo[None, :],
            hi=hi[None, :],
            saturate=saturate,
            source=source,
            parallel=False,
            stop=sim._compiled_stop,
        )
        X, Y, U, U_req = out["x"][0], out["y"][0], out["u"][0], out["u_requested"][0]
        events: Sequence[Any] = tuple(out["events"][0])
        engine = "compiled closed loop"
    else:
        out_py = (T, X, Y, D, U, U_req)
        events = _python_loop(sim, controller, held, n_samples, per_sample, out_py, source)
        engine = "compiled physics" if sim.compiled else "reference"
    info = {
        **rig_meta(plant),
        "dt": dt,
        "sample_time": ts,
        "t_final": tf,
        "seed": seed if isinstance(seed, int) else None,
        "friction": friction,
        "saturate": saturate,
        "sensors": "ideal" if sim.sensors.is_ideal else [c.note for c in sim.sensors.channels],
        "controller": source,
        "disturbance": getattr(disturbance, "__name__", None)
        if callable(disturbance)
        else (None if disturbance is None else list(map(float, disturbance))),
        "engine": engine,
        "end_stops": [dataclasses.asdict(s) for s in sim.end_stops],
        **(meta or {}),
    }
    _log.info("simulated %s for %.3f s (%s): %d events", plant.name, tf, engine, len(events))
    return Trajectory(
        t=T,
        x=X,
        u=U,
        u_requested=U_req,
        y=Y,
        d=D,
        events=tuple(events),
        state_names=plant.state_names,
        input_names=plant.input_names,
        output_names=plant.output_names,
        disturbance_names=plant.disturbance_names,
        meta=info,
    )


def _python_loop(
    sim: RigSimulation,
    controller: Any,
    held: Any,
    n_samples: int,
    per_sample: int,
    out: tuple[FloatArray, ...],
    source: str,
) -> tuple[Any, ...]:
    """The sampled loop with ``controller.step`` called from Python; fills ``out`` in place."""
    from controllers.protocol import checked_command  # runtime import: controllers may use plants

    T, X, Y, D, U, U_req = out
    m = sim.plant.n_inputs
    lo, hi = sim.plant.input_limits
    saturate = sim.saturate
    for k in range(n_samples + 1):
        t = sim.t
        T[k] = t
        X[k] = sim._x
        y = sim.measure()
        Y[k] = y
        D[k] = sim.disturbance_at(held, t, sim._x) if callable(held) else held
        u_req = checked_command(controller.step(t, y), m, source=source)
        U_req[k] = u_req
        U[k] = np.minimum(np.maximum(u_req, lo), hi) if saturate else u_req
        if k < n_samples:
            sim._integrate(U[k].copy(), per_sample, held)
    return sim.events
