"""Controllers by name, for ``frictionlab run`` and the benchmarks, with parameters from a file.

Each entry knows its rig, the modules it needs (imported only when built, so an entry whose
package is not there yet is listed as unavailable with the reason), and its parameters with
defaults; unknown parameters are refused by name. A config file (TOML, read with
:mod:`tomllib`, or JSON) looks like::

    [controller]
    name = "pendulum-lqg"
    rate_hz = 500.0

    [controller.params]
    Q = [100.0, 1.0, 50.0, 1.0]
    R = [0.1]

Registered now: ``pendulum-lqg`` (LQR + Kalman filter from the rig's linearisation, see
:mod:`controllers.lqg`), ``pendulum-lqr`` (:func:`controllers.state_feedback.pendulum_lqr`:
LQR on a dirty-derivative state estimate), ``lti`` (a design saved by ``frictionlab design --save``, ``design = "K.npz"``, discretised
by Tustin at the loop rate and checked against the rig's signals; or discrete A, B, C, D given
inline),
``pendulum-mpc`` (:class:`mpc.OnlineMPC` with a disturbance Kalman filter behind
:class:`mpc.MPCController`), ``macha-sliding-mode``
(:class:`controllers.macha_sliding_mode.MachaSlidingMode`), ``macha-adaptive``
(:class:`controllers.macha_adaptive.MachaAdaptive`) and ``tora-regulator``
(:class:`controllers.tora_regulator.ToraOutputRegulator`).
"""

from __future__ import annotations

import importlib
import json
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from controllers import Controller


class ControllerRegistryError(Exception):
    """Base class of the errors of the controller registry."""


class UnknownController(ControllerRegistryError, KeyError):
    """No controller is registered under the requested name.

    Attributes
    ----------
    name : str
        The requested name.
    available : tuple of str
        Names that can be built in this installation.
    unavailable : dict
        Registered names whose dependencies are missing, mapped to the reason.
    """

    def __init__(self, name: str, available: tuple[str, ...], unavailable: dict[str, str]) -> None:
        self.name = name
        self.available = available
        self.unavailable = dict(unavailable)
        missing = "; ".join(f"{k} ({v})" for k, v in sorted(self.unavailable.items()))
        message = f"controller {name!r} is not available; available: {', '.join(available)}"
        if missing:
            message += f"; registered but not installed: {missing}"
        super().__init__(message)

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class ControllerConfigError(ControllerRegistryError, ValueError):
    """A controller configuration file or parameter set is invalid.

    Attributes
    ----------
    source : str
        The file (or ``"<params>"``) the bad value came from.
    key : str
        The offending key.
    """

    def __init__(self, source: str, key: str, message: str) -> None:
        self.source = source
        self.key = key
        super().__init__(f"{source}: {key}: {message}")


Factory = Callable[[float, Mapping[str, Any]], Controller]


@dataclass(frozen=True)
class ControllerSpec:
    """A registered controller.

    Attributes
    ----------
    name : str
        Registry name (``"pendulum-lqg"``).
    rig : str or None
        The rig it is designed for; ``None`` for rig-independent entries.
    description : str
        One line for ``--help`` and error messages.
    requires : tuple of str
        Modules (``"mpc"`` or ``"module:attribute"``) that must import for it to be available.
    defaults : mapping
        Parameter names and default values.
    factory : callable
        ``factory(sample_time_s, params) -> Controller``, or with ``takes_context``
        ``factory(sample_time_s, params, context)`` (a :class:`BuildContext`).
    takes_context : bool
        Whether the factory wants the rig and source of the build (:class:`BuildContext`).
    """

    name: str
    rig: str | None
    description: str
    requires: tuple[str, ...]
    defaults: Mapping[str, Any]
    factory: Callable[..., Controller] = field(repr=False)
    takes_context: bool = False

    def unavailable_reason(self) -> str | None:
        """``None`` if every requirement imports, else why not."""
        for req in self.requires:
            module, _, attr = req.partition(":")
            try:
                mod = importlib.import_module(module)
            except ImportError as exc:
                return f"cannot import {module}: {exc}"
            if attr and not hasattr(mod, attr):
                return f"{module}.{attr} does not exist yet"
        return None


@dataclass(frozen=True)
class ControllerConfig:
    """A controller choice read from a file or the command line.

    Attributes
    ----------
    name : str
        Registry name.
    rate_hz : float or None
        Loop rate [Hz], if the file gives one.
    params : mapping
        Parameters for the factory.
    source : str
        Where it came from (file path or ``"<cli>"``).
    """

    name: str
    rate_hz: float | None = None
    params: Mapping[str, Any] = field(default_factory=dict)
    source: str = "<cli>"


@dataclass(frozen=True)
class BuildContext:
    """What a factory may need beyond its parameters.

    Attributes
    ----------
    rig : str or None
        The rig the controller will run on (``None``: not known).
    source : str
        Where the parameters came from (a config file path, or ``"<params>"``); relative
        file names in the parameters are looked up beside a config file.
    """

    rig: str | None
    source: str

    def resolve(self, name: str) -> Path:
        """``name`` as given if it exists (or is absolute), else beside the config file."""
        path = Path(name)
        if path.is_absolute() or path.exists():
            return path
        beside = Path(self.source).parent / path
        return beside if Path(self.source).is_file() and beside.exists() else path


# ---------------------------------------------------------------------------------- factories
def _pendulum_lqg(sample_time_s: float, p: Mapping[str, Any]) -> Controller:
    import plants
    from controllers.lqg import design_lqg

    plant = plants.get_rig("pendulum")
    design = design_lqg(
        plant,
        sample_time_s,
        Q=p["Q"],
        R=p["R"],
        V=p["V"],
        disturbance_std=float(p["disturbance_std_n"]),
        name="pendulum-lqg",
    )
    if design.spectral_radius >= 1.0:
        raise ControllerConfigError(
            "<params>", "Q/R/V", f"closed loop unstable (ρ = {design.spectral_radius:.4f})"
        )
    return design.controller


def _pendulum_lqr(sample_time_s: float, p: Mapping[str, Any]) -> Controller:
    from controllers.state_feedback import pendulum_lqr

    design = pendulum_lqr(
        sample_time=sample_time_s,
        Q=None if p["Q"] is None else np.diag(np.asarray(p["Q"], dtype=float)),
        R=None if p["R"] is None else np.diag(np.asarray(p["R"], dtype=float)),
        derivative_filter_hz=float(p["derivative_filter_hz"]),
    )
    return design.controller


#: A discrete controller whose state grows more than this factor per sample is refused as
#: "probably continuous-time matrices": no controller meant to run at the loop rate does that,
#: while the continuous A of a design (poles of tens to thousands of rad/s) always does.
_LTI_MAX_SPECTRAL_RADIUS = 2.0


def _lti(sample_time_s: float, p: Mapping[str, Any], ctx: BuildContext) -> Controller:
    from controllers import LTIController

    matrices = [k for k in ("A", "B", "C", "D") if p[k] is not None]
    if p["design"] is not None:
        if matrices or p["dt"] is not None:
            raise ControllerConfigError(
                ctx.source,
                "design",
                f"give either design (a saved design file) or A/B/C/D (with dt); got both "
                f"design and {matrices + (['dt'] if p['dt'] is not None else [])}",
            )
        K = _lti_from_design(sample_time_s, p, ctx)
    else:
        K = _lti_from_matrices(sample_time_s, p, ctx, matrices)
    return LTIController(K, u_offset=p["u_offset"], y_offset=p["y_offset"], name="lti")


def _lti_from_matrices(
    sample_time_s: float, p: Mapping[str, Any], ctx: BuildContext, given: list[str]
) -> Any:
    """The discrete K of inline A, B, C, D at the loop rate, refusing continuous matrices."""
    import control

    if len(given) != 4:
        raise ControllerConfigError(
            ctx.source,
            "A/B/C/D",
            f"the lti controller needs all four matrices (or design = FILE); got {given}",
        )
    if p["prewarp_rad_s"] is not None:
        raise ControllerConfigError(
            ctx.source, "prewarp_rad_s", "only used when discretising a saved design (design)"
        )
    try:
        A, B, C, D = (np.atleast_2d(np.asarray(p[k], dtype=float)) for k in ("A", "B", "C", "D"))
    except (TypeError, ValueError) as exc:
        raise ControllerConfigError(ctx.source, "A/B/C/D", f"not numeric matrices: {exc}") from exc
    dt = p["dt"]
    if dt is not None:
        if isinstance(dt, bool) or not isinstance(dt, int | float) or not math.isfinite(dt):
            raise ControllerConfigError(
                ctx.source, "dt", f"expected the matrices' sample time [s]; got {dt!r}"
            )
        if dt == 0:
            raise ControllerConfigError(
                ctx.source,
                "dt",
                "the matrices are continuous-time (dt = 0) but the lti controller runs discrete "
                "matrices at the loop rate; save the design (`frictionlab design --save K.npz`) "
                'and give design = "K.npz" (discretised by Tustin at the loop rate), or '
                "discretise them with lmi_design.discretize_controller",
            )
        if not math.isclose(float(dt), sample_time_s, rel_tol=1e-9):
            raise ControllerConfigError(
                ctx.source,
                "dt",
                f"the matrices are discrete at dt = {dt} s but the loop runs at "
                f"{sample_time_s} s ({1.0 / sample_time_s:g} Hz); discretise at the loop rate",
            )
    if A.shape[0] and A.shape[0] == A.shape[1] and np.all(np.isfinite(A)):
        radius = float(np.max(np.abs(np.linalg.eigvals(A))))
        if radius > _LTI_MAX_SPECTRAL_RADIUS:
            raise ControllerConfigError(
                ctx.source,
                "A",
                f"spectral radius {radius:.3g} > {_LTI_MAX_SPECTRAL_RADIUS:g}: as a discrete "
                f"controller at {sample_time_s} s its state would grow {radius:.3g}-fold per "
                "sample. Are these continuous-time matrices? Give design = FILE (a saved "
                "design, discretised at the loop rate) instead",
            )
    try:
        K = control.ss(A, B, C, D, sample_time_s)
    except ValueError as exc:
        raise ControllerConfigError(ctx.source, "A/B/C/D", str(exc)) from exc
    _check_signal_counts(K, ctx, ctx.rig, what="A/B/C/D")
    return K


def _rig_signals(rig: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(measured outputs, inputs) of the rig named ``rig``."""
    import plants

    plant = plants.get_rig(rig)
    return tuple(plant.output_names), tuple(plant.input_names)


def _check_signal_counts(K: Any, ctx: BuildContext, rig: str | None, *, what: str) -> None:
    if rig is None:
        return
    measured, commanded = _rig_signals(rig)
    if K.ninputs != len(measured) or K.noutputs != len(commanded):
        raise ControllerConfigError(
            ctx.source,
            what,
            f"K takes {K.ninputs} measurements and gives {K.noutputs} commands; rig {rig!r} "
            f"measures {len(measured)} ({', '.join(measured)}) and takes {len(commanded)} "
            f"({', '.join(commanded)})",
        )


def _check_design_archive(path: Path, ctx: BuildContext) -> None:
    """Refuse a missing file or one that is not an .npz (zip) archive, before numpy reads it.

    ``np.load`` of a text file answers with a message about ``allow_pickle``, which says nothing
    to someone who pointed ``design =`` at the wrong file.
    """
    import zipfile

    if not path.is_file():
        raise ControllerConfigError(
            ctx.source, "design", f"expected a design file (.npz); {str(path)!r} does not exist"
        )
    if not zipfile.is_zipfile(path):
        raise ControllerConfigError(
            ctx.source,
            "design",
            f"expected a design file (.npz, written by `frictionlab design --save`); "
            f"{str(path)!r} is not an .npz archive",
        )


def _lti_from_design(sample_time_s: float, p: Mapping[str, Any], ctx: BuildContext) -> Any:
    """The saved design ``p["design"]``, checked against the rig, at the loop rate."""
    from frictionlab.design_file import DesignFileError, load_design

    if not isinstance(p["design"], str | Path):
        raise ControllerConfigError(
            ctx.source, "design", f"expected a design file path; got {p['design']!r}"
        )
    path = ctx.resolve(str(p["design"]))
    _check_design_archive(Path(path), ctx)
    try:
        saved = load_design(path)
    except DesignFileError as exc:
        raise ControllerConfigError(ctx.source, "design", str(exc)) from exc
    if ctx.rig is not None and saved.rig is not None and saved.rig != ctx.rig:
        raise ControllerConfigError(
            ctx.source, "design", f"{saved.path} is designed for rig {saved.rig!r}, not {ctx.rig!r}"
        )
    rig = ctx.rig or saved.rig
    _check_signal_counts(saved.K, ctx, rig, what="design")
    if rig is not None:
        measured, commanded = _rig_signals(rig)
        if saved.inputs != measured or saved.outputs != commanded:
            raise ControllerConfigError(
                ctx.source,
                "design",
                f"{saved.path}: K's inputs {list(saved.inputs)} and outputs "
                f"{list(saved.outputs)} must be rig {rig!r}'s measured outputs "
                f"{list(measured)} and inputs {list(commanded)}, in that order",
            )
    if saved.is_continuous:
        from lmi_design import LmiDesignError, discretize_controller

        # Tustin keeps the controller's unstable-pole count (checked) and its H∞ behaviour
        # up to the frequency warp; prewarp_rad_s makes it exact at one frequency.

        try:
            return discretize_controller(
                saved.K, sample_time_s, method="tustin", prewarp_rad_s=p["prewarp_rad_s"]
            )
        except (LmiDesignError, ValueError) as exc:
            key = "prewarp_rad_s" if "prewarp" in str(exc) else "design"
            raise ControllerConfigError(ctx.source, key, f"{saved.path}: {exc}") from exc
    if p["prewarp_rad_s"] is not None:
        raise ControllerConfigError(
            ctx.source, "prewarp_rad_s", f"{saved.path} is discrete already; nothing to pre-warp"
        )
    if not math.isclose(float(saved.K.dt), sample_time_s, rel_tol=1e-9):
        raise ControllerConfigError(
            ctx.source,
            "design",
            f"{saved.path} is discrete at dt = {saved.K.dt} s but the loop runs at "
            f"{sample_time_s} s; save the continuous design instead",
        )
    return saved.K


#: The defaults of ``pendulum-mpc`` (also its MPC law's, :func:`pendulum_mpc_law`).
_PENDULUM_MPC_DEFAULTS: dict[str, Any] = {
    "horizon": 20,
    "Q": [100.0, 1.0, 50.0, 1.0],
    "R": [0.1],
    "V": [1e-6, 1e-8, 1e-4],
    "process_noise": 1e-6,
    # Drift of the input disturbance (friction in volts) per sample, squared.
    "disturbance_noise": 1e-2,
    "reference_m": 0.0,
}


def _pendulum_volt_model(sample_time_s: float) -> tuple[Any, Any]:
    """The pendulum rig and its linearisation (volt input only) discretised by ZOH."""
    import control

    import plants

    plant = plants.get_rig("pendulum")
    lin = plant.linearize(plant.default_x0, np.zeros(plant.n_inputs))
    n_u = plant.n_inputs
    model = control.c2d(
        control.ss(lin.A, np.asarray(lin.B)[:, :n_u], lin.C, np.zeros((lin.C.shape[0], n_u))),
        sample_time_s,
    )
    return plant, model


def pendulum_mpc_law(
    sample_time_s: float, params: Mapping[str, Any] | None = None, **options: Any
) -> Any:
    """The :class:`mpc.OnlineMPC` behind ``pendulum-mpc`` (without its observer).

    The pendulum's linearisation (volt input) discretised at ``sample_time_s`` [s], horizon
    and diagonal weights from ``params`` (default: the registry's), |u| within the amplifier
    limits, the rig's state limits as soft bounds (ℓ1), the cart position tracked. Benchmarks
    and tests build the runner's problem with this, so they cannot drift from it.

    Parameters
    ----------
    sample_time_s : float
        Controller sample time [s].
    params : mapping, optional
        ``horizon``, ``Q`` (4 diagonal entries), ``R`` (1 entry); missing keys take the
        defaults of ``pendulum-mpc``.
    **options
        Passed to :class:`mpc.OnlineMPC` (e.g. ``formulation=``, ``settings=``,
        ``soft_penalty=``).
    """
    plant, model = _pendulum_volt_model(sample_time_s)
    return _pendulum_mpc_law(plant, model, params, **options)


def _pendulum_mpc_law(
    plant: Any, model: Any, params: Mapping[str, Any] | None, **options: Any
) -> Any:
    """:func:`pendulum_mpc_law` on an already discretised ``model`` of ``plant``."""
    from mpc import OnlineMPC

    p = {**_PENDULUM_MPC_DEFAULTS, **(params or {})}
    lo, hi = plant.input_limits
    x_lo = np.full(plant.n_states, -np.inf)
    x_hi = np.full(plant.n_states, np.inf)
    for name, (a, b) in plant.state_limits.items():
        i = plant.state_names.index(name)
        x_lo[i], x_hi[i] = a, b
    options.setdefault("name", "pendulum-mpc")
    return OnlineMPC(
        model,
        int(p["horizon"]),
        np.diag(np.asarray(p["Q"], dtype=float)),
        np.diag(np.asarray(p["R"], dtype=float)),
        u_min=lo,
        u_max=hi,
        x_min=x_lo,
        x_max=x_hi,
        tracked_outputs=[plant.output_names.index("x")],
        **options,
    )


def _pendulum_mpc(sample_time_s: float, p: Mapping[str, Any]) -> Controller:
    from mpc import MPCController
    from mpc.observer import DisturbanceKalmanFilter

    # Typed as Any: mpc.MPCLaw declares n_x/n_u/n_r as settable, OnlineMPC has properties.
    plant, model = _pendulum_volt_model(sample_time_s)  # one model for the law and observer
    law: Any = _pendulum_mpc_law(plant, model, p)
    observer = DisturbanceKalmanFilter(
        model,
        float(p["process_noise"]),
        np.diag(np.asarray(p["V"], dtype=float)),
        disturbance_noise=float(p["disturbance_noise"]),
    )
    return MPCController(
        law, observer=observer, reference=float(p["reference_m"]), name="pendulum-mpc"
    )


def _macha_sliding_mode(sample_time_s: float, p: Mapping[str, Any]) -> Controller:
    from controllers.macha_sliding_mode import MachaSlidingMode
    from controllers.reference import FilteredStep

    ref = FilteredStep(float(p["start_m"]), float(p["target_m"]), float(p["time_constant_s"]))
    return MachaSlidingMode(ref, sample_time=sample_time_s)


def _macha_adaptive(sample_time_s: float, p: Mapping[str, Any]) -> Controller:
    module = importlib.import_module("controllers.macha_adaptive")
    from controllers.reference import FilteredStep

    ref = FilteredStep(float(p["start_m"]), float(p["target_m"]), float(p["time_constant_s"]))
    # On a rig the history is bounded: the newest 10 minutes of estimates at the loop rate.
    keep = max(1, round(600.0 / sample_time_s))
    return module.MachaAdaptive(ref, sample_time=sample_time_s, max_history=keep)


def _tora_regulator(sample_time_s: float, p: Mapping[str, Any]) -> Controller:
    from controllers.tora_regulator import PAPER_K, ToraOutputRegulator

    K = PAPER_K if p["K"] is None else p["K"]
    return ToraOutputRegulator(
        K,
        w0=(0.0, float(p["amplitude_n"])),
        sample_time=sample_time_s,
        switch_on_time_s=float(p["switch_on_time_s"]),
    )


_SPECS = (
    ControllerSpec(
        "pendulum-lqg",
        "pendulum",
        "LQR + current-form Kalman filter balancing the pendulum upright",
        ("plants",),
        {
            "Q": [100.0, 1.0, 50.0, 1.0],
            "R": [0.1],
            # Measurement noise: RVDT 1e-3 rad, position 1e-4 m, tacho 1e-2 m/s (1 σ).
            "V": [1e-6, 1e-8, 1e-4],
            "disturbance_std_n": 1.0,
        },
        _pendulum_lqg,
    ),
    ControllerSpec(
        "pendulum-lqr",
        "pendulum",
        "state-feedback LQR with a dirty derivative for the pendulum rate (controllers)",
        ("controllers.state_feedback:pendulum_lqr",),
        {"Q": None, "R": None, "derivative_filter_hz": 20.0},
        _pendulum_lqr,
    ),
    ControllerSpec(
        "lti",
        None,
        "a saved design (design = FILE, discretised at the loop rate) or discrete A, B, C, D",
        (),
        {
            "design": None,
            "prewarp_rad_s": None,
            "A": None,
            "B": None,
            "C": None,
            "D": None,
            "dt": None,
            "u_offset": None,
            "y_offset": None,
        },
        _lti,
        takes_context=True,
    ),
    ControllerSpec(
        "pendulum-mpc",
        "pendulum",
        "online OSQP MPC with observer (mpc.MPCController)",
        ("mpc:MPCController", "mpc.observer:DisturbanceKalmanFilter", "plants"),
        _PENDULUM_MPC_DEFAULTS,
        _pendulum_mpc,
    ),
    ControllerSpec(
        "macha-sliding-mode",
        "macha",
        "the MACHA paper's sliding-mode position controller",
        ("controllers.macha_sliding_mode",),
        {"start_m": 1.1, "target_m": 1.9, "time_constant_s": 1.5},
        _macha_sliding_mode,
    ),
    ControllerSpec(
        "macha-adaptive",
        "macha",
        "the MACHA paper's adaptive controller with friction compensation",
        ("controllers.macha_adaptive:MachaAdaptive",),
        {"start_m": 1.1, "target_m": 1.9, "time_constant_s": 1.5},
        _macha_adaptive,
    ),
    ControllerSpec(
        "tora-regulator",
        "tora",
        "the TORA paper's nonlinear output regulator",
        ("controllers.tora_regulator",),
        {"K": None, "amplitude_n": 15.0, "switch_on_time_s": 0.0},
        _tora_regulator,
    ),
)

#: Every registered controller, by name.
REGISTRY: Mapping[str, ControllerSpec] = MappingProxyType({s.name: s for s in _SPECS})


def available_controllers(rig: str | None = None) -> tuple[str, ...]:
    """Names that can be built here (dependencies importable), optionally for one rig."""
    return tuple(
        sorted(
            name
            for name, spec in REGISTRY.items()
            if (rig is None or spec.rig in (None, rig)) and spec.unavailable_reason() is None
        )
    )


def _unknown(name: str, rig: str | None) -> UnknownController:
    unavailable = {
        n: reason
        for n, spec in REGISTRY.items()
        if (reason := spec.unavailable_reason()) is not None
        and (rig is None or spec.rig in (None, rig))
    }
    return UnknownController(name, available_controllers(rig), unavailable)


def build_controller(
    name: str,
    *,
    sample_time_s: float,
    params: Mapping[str, Any] | None = None,
    rig: str | None = None,
    source: str = "<params>",
) -> Controller:
    """Build the registered controller ``name``.

    Parameters
    ----------
    name : str
        Registry name (see :func:`available_controllers`).
    sample_time_s : float
        Loop period [s].
    params : mapping, optional
        Overrides of the entry's defaults; unknown keys are refused.
    rig : str, optional
        The rig it will run on; an entry for another rig is refused.
    source : str
        Where ``params`` came from, for error messages.

    Raises
    ------
    UnknownController
        If ``name`` is not registered or its dependencies are missing (lists what is available).
    ControllerConfigError
        On an unknown parameter, a rig mismatch or an invalid value.

    Examples
    --------
    >>> K = {"A": [[0.5]], "B": [[1.0]], "C": [[2.0]], "D": [[0.0]]}
    >>> c = build_controller("lti", sample_time_s=0.1, params=K)
    >>> [float(c.step(0.1 * k, [1.0])[0]) for k in range(3)]
    [0.0, 2.0, 3.0]
    """
    spec = REGISTRY.get(name)
    if spec is None or spec.unavailable_reason() is not None:
        raise _unknown(name, rig)
    if rig is not None and spec.rig not in (None, rig):
        raise ControllerConfigError(
            source, "name", f"{name!r} is for rig {spec.rig!r}, not {rig!r}"
        )
    try:
        ts = float(sample_time_s)
    except (TypeError, ValueError):
        ts = math.nan
    if not (math.isfinite(ts) and ts > 0):
        # The argument's own name: callers that take a rate (rate_hz) check it themselves.
        raise ControllerConfigError(
            source,
            "sample_time_s",
            f"expected a finite loop period > 0 [s]; got {sample_time_s!r}",
        )
    merged = dict(spec.defaults)
    for key, value in (params or {}).items():
        if key not in spec.defaults:
            raise ControllerConfigError(
                source, key, f"unknown parameter of {name!r}; known: {sorted(spec.defaults)}"
            )
        merged[key] = value
    try:
        frozen = MappingProxyType(merged)
        if spec.takes_context:
            return spec.factory(float(sample_time_s), frozen, BuildContext(rig, source))
        return spec.factory(float(sample_time_s), frozen)
    except ControllerConfigError:
        raise
    except (ValueError, TypeError, KeyError) as exc:
        raise ControllerConfigError(source, name, str(exc)) from exc


def load_controller_config(path: str | Path) -> ControllerConfig:
    """Read a controller config from a TOML (``.toml``) or JSON file.

    The file holds a ``controller`` table with ``name`` (required), ``rate_hz`` (optional) and
    ``params`` (optional table).

    Raises
    ------
    ControllerConfigError
        If the file cannot be parsed or lacks ``controller.name``.
    """
    p = Path(path)
    try:
        text = p.read_bytes()
        data = (
            tomllib.loads(text.decode("utf-8")) if p.suffix.lower() == ".toml" else json.loads(text)
        )
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise ControllerConfigError(str(p), "<file>", f"cannot read: {exc}") from exc
    table = data.get("controller") if isinstance(data, dict) else None
    if not isinstance(table, dict) or not isinstance(table.get("name"), str):
        raise ControllerConfigError(
            str(p), "controller.name", "missing; expected a [controller] table with a name"
        )
    extra = set(table) - {"name", "rate_hz", "params"}
    if extra:
        raise ControllerConfigError(
            str(p), sorted(extra)[0], "unknown key in [controller]; known: name, rate_hz, params"
        )
    rate = table.get("rate_hz")
    if rate is not None and not (isinstance(rate, int | float) and rate > 0):
        raise ControllerConfigError(
            str(p), "controller.rate_hz", f"must be a positive number; got {rate!r}"
        )
    params = table.get("params", {})
    if not isinstance(params, dict):
        raise ControllerConfigError(
            str(p), "controller.params", f"must be a table; got {type(params).__name__}"
        )
    return ControllerConfig(table["name"], None if rate is None else float(rate), params, str(p))
