"""``simulate_batch()``: many parameter / initial-condition variations of one rig at once.

Designed for Monte-Carlo studies: build the variations as a list of parameter sets (e.g.
``dataclasses.replace(rig.params, coulomb_force_n=f)`` for sampled ``f``; for the pendulum,
quicker for large batches, one
:class:`~plants.pendulum_params_batch.CartPendulumParamsBatch` of the sampled fields as arrays)
and/or a matrix of initial states, pick one controller that can run a batch (``step_batch``/``reset_batch``, as
:class:`controllers.state_feedback.StateFeedbackController`), a list of ordinary controllers
(one per trajectory, e.g. :class:`controllers.LTIController`), or an open-loop command, and read
the statistics off the arrays of :class:`BatchTrajectory` (leading axis = trajectory).

>>> import numpy as np, dataclasses, plants
>>> rig = plants.CartPendulum(input_form="force")
>>> params = [dataclasses.replace(rig.params, coulomb_force_n=f, breakaway_force_n=f)
...           for f in (1.0, 2.0, 3.0)]
>>> x0 = np.tile([np.pi, 0.0, 0.0, 0.0], (3, 1))   # hanging, at rest
>>> res = plants.simulate_batch(rig, 0.5, u=[2.5], params_batch=params, x0_batch=x0)
>>> (res.x[:, -1, 2] > 0).tolist()   # only the carts with break-away below 2.5 N move
[True, True, False]
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from plants import _compiled_closed_loop, _compiled_pendulum
from plants._pendulum_variants import PendulumVariants, pendulum_variants
from plants._validation import FloatArray, check_step
from plants.batch_stepper import BatchStickSlipStepper
from plants.closed_loop import controller_steps
from plants.end_stops import EndStop, kernel_stop, rig_end_stops
from plants.errors import InvalidSignal
from plants.events import StickSlipEvent
from plants.linear_law import LinearLaw
from plants.rig import Rig
from plants.sensors import SensorChannel, SensorLags, SensorSuite, resolve_sensors
from plants.trajectory import Trajectory


@dataclass(frozen=True, eq=False)
class BatchTrajectory:
    """Results of :func:`simulate_batch`; arrays have a leading batch axis ``B``.

    From the compiled closed loop's lane kernel (no end stops) ``x``, ``y``, ``u`` and
    ``u_requested`` are views of time-major memory, (N, channels, B), as the kernel writes
    them: the shapes below, but not C-contiguous (``np.ascontiguousarray`` for a copy that is).

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times [s] (shared).
    x : ndarray, shape (B, N, n_states)
    u, u_requested : ndarray, shape (B, N, n_inputs)
    y : ndarray, shape (B, N, n_outputs)
    d : ndarray, shape (B, N, n_disturbances)
        From the compiled closed loop the constant disturbance as a read-only broadcast
        view (every sample the same row; ``np.array(d)`` for a writeable copy).
    events : sequence of tuple of StickSlipEvent
        Per trajectory: a tuple of tuples, or from the compiled closed loop a
        :class:`plants._compiled_closed_loop.BatchEvents` that builds each trajectory's
        events when first read (indexing, iteration, ``len`` and ``==`` as for the tuple;
        ``events.counts`` and ``events.rows`` give them as arrays).
    params : sequence
        The parameter set of each trajectory: a tuple, or the
        :class:`~plants.pendulum_params_batch.CartPendulumParamsBatch` given.
    state_names, input_names, output_names, disturbance_names : tuple of str
    meta : dict
    """

    t: FloatArray
    x: FloatArray
    u: FloatArray
    u_requested: FloatArray
    y: FloatArray
    d: FloatArray
    events: Sequence[tuple[StickSlipEvent, ...]]
    params: Sequence[Any]
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    disturbance_names: tuple[str, ...]
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.x.shape[0])

    @property
    def final_states(self) -> FloatArray:
        """``x`` at the last sample, shape (B, n_states)."""
        return self.x[:, -1].copy()

    def trajectory(self, i: int) -> Trajectory:
        """Trajectory ``i`` as a :class:`Trajectory`."""
        meta = {**self.meta, "batch_index": i, "params": dataclasses.asdict(self.params[i])}
        return Trajectory(
            t=self.t.copy(),
            x=self.x[i].copy(),
            u=self.u[i].copy(),
            u_requested=self.u_requested[i].copy(),
            y=self.y[i].copy(),
            d=self.d[i].copy(),
            events=self.events[i],
            state_names=self.state_names,
            input_names=self.input_names,
            output_names=self.output_names,
            disturbance_names=self.disturbance_names,
            meta=meta,
        )


def _batch_rows(value: object, B: int, n: int, argument: str) -> FloatArray:
    """``value`` as a finite (B, n) array; a single (n,) vector is repeated."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidSignal(argument, f"shape ({n},) or ({B}, {n})", repr(value)) from exc
    if arr.shape == (n,):
        arr = np.tile(arr, (B, 1))
    if arr.shape != (B, n):
        raise InvalidSignal(argument, f"shape ({n},) or ({B}, {n})", f"shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidSignal(argument, "finite", "non-finite entries")
    return arr


def _batch_size(params_batch: Sequence[Any] | None, x0_batch: object, controllers: Any) -> int:
    sizes = {}
    if params_batch is not None:
        sizes["params_batch"] = len(params_batch)
    x0_shape = np.shape(np.asarray(x0_batch, dtype=float)) if x0_batch is not None else ()
    if len(x0_shape) == 2:
        sizes["x0_batch"] = int(x0_shape[0])
    if isinstance(controllers, Sequence):
        sizes["controller"] = len(controllers)
    if not sizes:
        raise InvalidSignal(
            "params_batch/x0_batch/controller", "at least one of them with a batch axis", "none"
        )
    if len(set(sizes.values())) != 1:
        raise InvalidSignal("batch sizes", "equal batch sizes", str(sizes))
    B = next(iter(sizes.values()))
    if B < 1:
        raise InvalidSignal("batch size", ">= 1", str(B))
    return B


def simulate_batch(
    plant: Rig,
    t_final: float,
    *,
    controller: Any = None,
    u: object | Callable[[float], object] | None = None,
    params_batch: Sequence[Any] | None = None,
    x0_batch: object = None,
    sample_time: float = 0.01,
    dt: float = 1e-3,
    disturbance: object | Callable[[float, FloatArray], object] | None = None,
    sensors: SensorSuite | str | Sequence[SensorChannel] | None = None,
    seed: int | np.random.Generator | None = None,
    saturate: bool = True,
    friction: bool = True,
    compiled: bool | None = None,
    end_stops: bool | Sequence[EndStop] = False,
) -> BatchTrajectory:
    """Simulate ``B`` variations of a rig in one vectorised run.

    Each trajectory follows exactly the single-trajectory algorithm of :func:`plants.simulate`
    (RK4 with exact stick–slip, ZOH controller, saturation, sensors), vectorised over a leading
    batch axis; trajectories with a velocity zero crossing inside a step are re-stepped
    individually for the exact event location.

    Parameters
    ----------
    plant : Rig
        The rig (its class, variant / input form and default parameters).
    t_final : float
        Duration [s], > 0.
    controller : optional
        One of: an object with ``sample_time``, ``reset_batch(B)`` and ``step_batch(t, Y) -> U``
        (``Y`` shape (B, n_outputs), ``U`` (B, n_inputs)), e.g. a
        :class:`~controllers.state_feedback.StateFeedbackController` whose ``K`` may be (B, m, n);
        a sequence of ``B`` ordinary controllers (stepped one by one); or None for open loop.
    u : array_like or callable, optional
        Open-loop command when ``controller`` is None: (m,), (B, m), or ``u(t)`` returning one
        of those. Zero if omitted.
    params_batch : sequence of parameter dataclasses, optional
        One parameter set per trajectory (default: ``plant.params`` for all). For the
        :class:`~plants.CartPendulum` also a
        :class:`~plants.pendulum_params_batch.CartPendulumParamsBatch` (the fields as arrays,
        checked once when built; the quickest set-up for large ``B``).
    x0_batch : array_like, shape (B, n_states) or (n_states,), optional
        Initial states (default ``plant.default_x0``).
    sample_time : float
        Sample time [s] of the open-loop command, > 0 (a controller brings its own).
    dt : float
        Physics step [s].
    disturbance : array_like or callable, optional
        (q,), (B, q), or ``d(t, X)`` with ``X`` of shape (B, n_states) returning (q,) or (B, q);
        evaluated every physics step.
    sensors, seed, saturate, friction
        As in :func:`plants.simulate`; noise has shape (B, n_outputs) per sample.
    compiled : bool or None
        Physics engine. None: for the :class:`~plants.CartPendulum`, the numba kernel that
        advances all ``B`` trajectories between controller samples when numba is installed
        (:mod:`plants._compiled_pendulum`), else the vectorised reference
        :class:`~plants.batch_stepper.BatchStickSlipStepper`; False: always the reference;
        True: compiled or raise.

    end_stops : bool or sequence of EndStop
        Hard end stops (:mod:`plants.end_stops`): True for the rig's own. In a batch only the
        compiled pendulum path models them (one stop, on the cart position ``x``); anything
        else raises.

    Returns
    -------
    BatchTrajectory
    """
    if not isinstance(plant, Rig):
        raise TypeError(f"plant must be a plants.Rig; got {type(plant).__name__}")
    dt = check_step(dt)
    controllers = controller if isinstance(controller, Sequence) else None
    B = _batch_size(params_batch, x0_batch, controllers)
    # The pendulum's variants as arrays (constants, limits; checked per variant): the compiled
    # closed loop needs no rig objects, which cost as much as its physics for B ~ 1000.
    light = _light_variants(plant, params_batch, B, friction)
    rigs: list[Rig] | None = None
    all_params: Sequence[Any]
    if light is None:
        rigs = [plant] * B if params_batch is None else _variants(plant, params_batch)
        lo = np.stack([r.input_limits[0] for r in rigs])
        hi = np.stack([r.input_limits[1] for r in rigs])
        all_params = tuple(r.params for r in rigs)
    else:
        lo, hi, all_params = light.lo, light.hi, light.params
    n, m, p, q = plant.n_states, plant.n_inputs, plant.n_outputs, plant.n_disturbances
    X = _batch_rows(plant.default_x0 if x0_batch is None else x0_batch, B, n, "x0_batch")
    suite = resolve_sensors(sensors, plant)
    rng = _generator(seed, suite)

    if controller is None:
        ts_source = check_step(sample_time, "sample_time")
    elif controllers is not None:
        ts_values = {float(c.sample_time) for c in controllers}
        if len(ts_values) != 1:
            raise InvalidSignal("controller", "one common sample_time", str(sorted(ts_values)))
        ts_source = ts_values.pop()
    else:
        for attr in ("sample_time", "step_batch", "reset_batch"):
            if not hasattr(controller, attr):
                raise TypeError(
                    f"controller must have sample_time, reset_batch() and step_batch() (or be a "
                    f"sequence of controllers); {type(controller).__name__} has no {attr!r}"
                )
        ts_source = controller.sample_time
    per_sample = controller_steps(ts_source, dt)
    ts = per_sample * dt
    tf = check_step(t_final, "t_final")
    n_samples = math.floor(tf / ts + 1e-9)
    rows = n_samples + 1

    from controllers.protocol import checked_command  # runtime import: controllers may use plants

    def command(k: int, t: float, Y: FloatArray) -> FloatArray:
        if controllers is not None:
            return np.stack(
                [
                    checked_command(c.step(t, Y[i].copy()), m, source=type(c).__name__)
                    for i, c in enumerate(controllers)
                ]
            )
        if controller is not None:
            U = np.asarray(controller.step_batch(t, Y.copy()), dtype=float)
            if U.shape != (B, m):
                raise InvalidSignal("controller.step_batch()", f"shape ({B}, {m})", str(U.shape))
            # One check of the whole batch (B*m commands) instead of B calls.
            flat = checked_command(U.reshape(-1), B * m, source=type(controller).__name__)
            return flat.reshape(B, m)
        value = np.zeros(m) if u is None else (u(t) if callable(u) else u)
        return _batch_rows(value, B, m, "u")

    def disturbance_at(t: float, Xs: FloatArray) -> FloatArray:
        if disturbance is None:
            return np.zeros((B, q))
        value = disturbance(t, Xs.copy()) if callable(disturbance) else disturbance
        return _batch_rows(value, B, q, "disturbance")

    if controllers is not None:
        for c in controllers:
            c.reset()
    elif controller is not None:
        controller.reset_batch(B)

    stop = _batch_stop(plant, end_stops, compiled, X)
    law = _batch_law(controller, controllers, plant, compiled, disturbance, suite, B)
    if law is not None and controller_steps(law.sample_time, dt) != per_sample:
        raise InvalidSignal(
            "controller linear_law().sample_time", f"{ts:g} s", f"{law.sample_time:g} s"
        )
    if law is not None:
        D0 = disturbance_at(0.0, X)
        if light is not None:
            models: list[Rig] = [plant]
            constants = light.constants
        else:
            assert rigs is not None
            models = [r if friction else r.frictionless() for r in rigs]
            constants = None
        out = _compiled_closed_loop.run(
            models,
            law,
            X,
            n_samples=n_samples,
            per_sample=per_sample,
            dt=dt,
            sensors=suite,
            rng=rng,
            disturbance=D0,
            lo=lo,
            hi=hi,
            saturate=saturate,
            source=type(controller).__name__ if controllers is None else "controller[i]",
            parallel=True,
            stop=stop,
            constants=constants,
        )
        return BatchTrajectory(
            t=(np.arange(rows) * per_sample).astype(float) * dt,
            x=out["x"],
            u=out["u"],
            u_requested=out["u_requested"],
            y=out["y"],
            d=out["d"],
            events=out["events"],
            params=all_params,
            state_names=plant.state_names,
            input_names=plant.input_names,
            output_names=plant.output_names,
            disturbance_names=plant.disturbance_names,
            meta=_meta(plant, B, dt, ts, tf, seed, friction, saturate, controller)
            | {"engine": "compiled closed loop"},
        )
    if rigs is None:
        rigs = _variants(plant, all_params)
    models = [r if friction else r.frictionless() for r in rigs]
    module = _compiled_pendulum.resolve(compiled, plant)
    stepper: BatchStickSlipStepper | _compiled_pendulum.CompiledPendulumBatch = (
        BatchStickSlipStepper(models, dt)
        if module is None
        else _compiled_pendulum.CompiledPendulumBatch(models, dt, module, stop)
    )
    T = np.empty(rows)
    Xo = np.empty((B, rows, n))
    Yo = np.empty((B, rows, p))
    Do = np.empty((B, rows, q))
    Uo = np.empty((B, rows, m))
    Ur = np.empty((B, rows, m))
    out_idx = list(plant.output_state_index)
    lags = SensorLags(suite, X[:, out_idx]) if suite.has_lag else None
    step_count = 0
    for k in range(rows):
        t = step_count * dt
        T[k] = t
        Xo[:, k] = X
        Y = X[:, out_idx]
        if lags is not None:
            Y = lags.apply(Y)
        if not suite.is_ideal:
            Y = suite.measure(Y, rng)
        Yo[:, k] = Y
        Do[:, k] = disturbance_at(t, X)
        Ur[:, k] = command(k, t, Y)
        Uo[:, k] = np.clip(Ur[:, k], lo, hi) if saturate else Ur[:, k]
        if k == n_samples:
            break
        if not callable(disturbance) and lags is None:
            # Inputs held over the sample: one call advances every trajectory through it.
            X = stepper.advance(step_count, X, Uo[:, k], Do[:, k], per_sample)
            step_count += per_sample
            continue
        for _ in range(per_sample):
            tt = step_count * dt
            Y_start = X[:, out_idx]  # a copy (fancy indexing)
            X = stepper.step(tt, X, Uo[:, k], disturbance_at(tt, X))
            if lags is not None:
                lags.update(Y_start, X[:, out_idx], dt)
            step_count += 1
    meta = _meta(plant, B, dt, ts, tf, seed, friction, saturate, controller)
    meta["engine"] = "compiled physics" if module is not None else "reference"
    return BatchTrajectory(
        t=T,
        x=Xo,
        u=Uo,
        u_requested=Ur,
        y=Yo,
        d=Do,
        events=tuple(tuple(e) for e in stepper.events),
        params=all_params,
        state_names=plant.state_names,
        input_names=plant.input_names,
        output_names=plant.output_names,
        disturbance_names=plant.disturbance_names,
        meta=meta,
    )


#: The generator of unseeded runs with ideal sensors, which draw no noise: never drawn from,
#: so any generator gives the same results; one from OS entropy cost ~20 µs a call.
_NEVER_DRAWN = np.random.default_rng(0)


def _generator(seed: int | np.random.Generator | None, suite: SensorSuite) -> np.random.Generator:
    """The run's noise source: ``seed`` if a Generator, else one seeded by ``seed``.

    Unseeded with ideal sensors, :data:`_NEVER_DRAWN`: neither path draws then
    (:meth:`SensorSuite.measure` is not called, :func:`plants._compiled_closed_loop.run`
    draws only for the noisy channels of a non-ideal suite).
    """
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None and suite.is_ideal:
        return _NEVER_DRAWN
    return np.random.default_rng(seed)


def _batch_stop(
    plant: Rig, end_stops: bool | Sequence[EndStop], compiled: bool | None, X: FloatArray
) -> FloatArray | None:
    """The cart stop ``(lower, upper, restitution)`` for the compiled batch, or None."""
    if end_stops is False:
        return None
    stops = rig_end_stops(plant) if end_stops is True else tuple(end_stops)
    if (
        len(stops) != 1
        or stops[0].state != "x"
        or _compiled_pendulum.resolve(compiled, plant) is None
    ):
        raise InvalidSignal(
            "end_stops",
            "one stop on the pendulum cart's 'x' with the compiled path (numba) in a batch",
            f"{[s.state for s in stops]} on {plant.name}"
            + ("" if _compiled_pendulum.kernels() is not None else " without numba"),
        )
    s = stops[0]
    q = X[:, plant.state_names.index("x")]
    if np.any((q < s.lower) | (q > s.upper)):
        raise InvalidSignal(
            "x0_batch", f"x within the end stops [{s.lower:g}, {s.upper:g}]", str(q)
        )
    return kernel_stop(s)


#: The rig attributes :func:`plants.closed_loop.rig_meta` records besides name and parameters.
_RIG_ATTRS = ("input_form", "variant", "arm_encoder")


def _meta(
    plant: Rig,
    B: int,
    dt: float,
    ts: float,
    tf: float,
    seed: object,
    friction: bool,
    saturate: bool,
    controller: Any,
) -> dict[str, Any]:
    # rig_meta() without its per-parameter dict (asdict deep-copies ~50 µs; a batch has many
    # parameter sets, which BatchTrajectory.params holds).
    meta: dict[str, Any] = {"rig": plant.name}
    meta.update((a, getattr(plant, a)) for a in _RIG_ATTRS if hasattr(plant, a))
    meta |= {
        "batch_size": B,
        "dt": dt,
        "sample_time": ts,
        "t_final": tf,
        "seed": seed if isinstance(seed, int) else None,
        "friction": friction,
        "saturate": saturate,
        "controller": None if controller is None else type(controller).__name__,
    }
    return meta


def _batch_law(
    controller: Any,
    controllers: Sequence[Any] | None,
    model: Rig,
    compiled: bool | None,
    disturbance: object,
    suite: SensorSuite,
    B: int,
) -> LinearLaw | None:
    """One (possibly batched) :class:`LinearLaw` for the compiled closed loop, or None."""
    if controller is None:
        return None
    if controllers is None:
        return _compiled_closed_loop.linear_law_of(
            controller, model, compiled, disturbance, suite, batch_size=B
        )
    laws = [
        _compiled_closed_loop.linear_law_of(c, model, compiled, disturbance, suite)
        for c in controllers
    ]
    if any(law is None for law in laws):
        return None
    first = laws[0]
    assert first is not None
    names = ("A", "B", "C", "D", "u_offset", "y_offset", "x_init", "E")
    shapes = {tuple(getattr(law, n).shape for n in names) for law in laws if law is not None}
    times = {law.sample_time for law in laws if law is not None}
    if len(shapes) != 1 or len(times) != 1:
        return None  # laws of different orders: the Python path runs them
    stacked = {n: np.stack([getattr(law, n) for law in laws if law is not None]) for n in names}
    return LinearLaw(**stacked, sample_time=first.sample_time)


def _light_variants(
    plant: Rig, params_batch: Sequence[Any] | None, B: int, friction: bool
) -> PendulumVariants | None:
    """The exact :class:`~plants.CartPendulum`'s variants as arrays, or None for other rigs."""
    from plants.pendulum import CartPendulum  # runtime import: pendulum imports this package

    if type(plant) is not CartPendulum:
        return None
    params = [plant.params] * B if params_batch is None else params_batch
    return pendulum_variants(params, input_form=plant.input_form, friction=friction)


def _variants(plant: Rig, params_batch: Sequence[Any]) -> list[Rig]:
    """``plant`` with each parameter set of ``params_batch`` (instances of its parameter class).

    For the :class:`~plants.CartPendulum` each rig is built from its parameter set directly:
    the instance was validated when it was constructed (frozen), and re-validating a thousand
    of them cost more than the compiled batch's physics. Other rigs go through
    ``with_params``.
    """
    from plants.pendulum import CartPendulum  # runtime import: pendulum imports this package

    expected = type(plant.params)
    if type(plant) is not CartPendulum:
        return [plant.with_params(**_fields(p, expected, i)) for i, p in enumerate(params_batch)]
    form = plant.input_form
    out: list[Rig] = []
    for i, p in enumerate(params_batch):
        if not isinstance(p, expected):
            _fields(p, expected, i)  # raises the error naming the argument
        out.append(CartPendulum(p, input_form=form))
    return out


def _fields(params: Any, expected: type, index: int) -> dict[str, Any]:
    if not isinstance(params, expected):
        raise InvalidSignal(
            f"params_batch[{index}]", f"a {expected.__name__}", type(params).__name__
        )
    fields = dataclasses.fields(params)  # type: ignore[arg-type]
    return {f.name: getattr(params, f.name) for f in fields}
