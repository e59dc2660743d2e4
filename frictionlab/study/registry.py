"""Controller kinds a study can use, with the options each takes.

Two sources, one table:

- every controller of the run registry (:mod:`frictionlab.controller_registry`; its parameters are
  the study options), so a study compares exactly the controllers ``frictionlab run`` puts on
  a rig;
- study kinds that need a design step per design point: ``pendulum-lqr`` (batchable state
  feedback, :func:`controllers.state_feedback.pendulum_lqr`) and ``pendulum-hinf`` (the pendulum
  paper's largest-weight H∞ designs with a swept friction weight).

Every kind also takes ``sample_time_s``. Designs are cached per process and design point, so a
chunk of a thousand runs designs once.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from frictionlab.study.errors import StudyError

#: Default controller sample time per rig [s] (MACHA: the paper's 10 ms).
DEFAULT_SAMPLE_TIME_S = {"pendulum": 0.002, "macha": 0.01, "tora": 0.002}


@dataclass(frozen=True)
class BuiltController:
    """A controller ready to simulate, and what its design step measured."""

    controller: Any
    extras: Mapping[str, float]
    #: The set-point the controller drives its position to [m], when it has one.
    target: float | None = None


def _pendulum_lqr(rig_name: str, options: Mapping[str, Any]) -> BuiltController:
    import plants
    from controllers.state_feedback import pendulum_lqr

    design = pendulum_lqr(
        plants.CartPendulum(),
        sample_time=float(options["sample_time_s"]),
        derivative_filter_hz=float(options.get("derivative_filter_hz", 20.0)),
    )
    return BuiltController(design.controller, {})


def _pendulum_hinf(rig_name: str, options: Mapping[str, Any]) -> BuiltController:
    from controllers import LTIController
    from frictionlab.reproductions.pendulum import PendulumDesignChoices, find_design
    from lmi_design.discretize import discretize_controller

    ts = float(options["sample_time_s"])
    choices = dataclasses.replace(
        PendulumDesignChoices(),
        combined_force_weight_n=float(options.get("combined_force_weight_n", 1.0)),
        sample_time_s=ts,
    )
    design = str(options.get("design", "combined"))
    result = find_design(design, choices=choices)  # type: ignore[arg-type]
    if result.controller is None or not result.certified:
        raise StudyError(f"pendulum H∞ {design} design failed: {result.status}")
    K = discretize_controller(result.controller, ts)
    return BuiltController(
        LTIController(K, name=f"hinf_{design}"),
        {"gamma": float(result.theta), "closed_loop_norm": float(result.closed_loop_norm or 0.0)},
    )


_STUDY_KINDS: dict[
    str, tuple[str, dict[str, Any], Callable[[str, Mapping[str, Any]], BuiltController]]
] = {
    "pendulum-lqr": ("pendulum", {"derivative_filter_hz": 20.0}, _pendulum_lqr),
    "pendulum-hinf": (
        "pendulum",
        {"design": "combined", "combined_force_weight_n": 1.0},
        _pendulum_hinf,
    ),
}


def controller_option_names(rig: str) -> dict[str, tuple[str, ...]]:
    """Kinds usable on ``rig`` and the options each takes."""
    from frictionlab.controller_registry import REGISTRY, available_controllers

    kinds = {
        name: (*REGISTRY[name].defaults, "sample_time_s")
        for name in available_controllers(rig)
        if REGISTRY[name].rig == rig
    }
    for name, (kind_rig, defaults, _) in _STUDY_KINDS.items():
        if kind_rig == rig:
            kinds[name] = (*defaults, "sample_time_s")
    return kinds


@functools.lru_cache(maxsize=32)
def _build_cached(rig: str, kind: str, options_json: str) -> BuiltController:
    options = json.loads(options_json)
    options.setdefault("sample_time_s", DEFAULT_SAMPLE_TIME_S.get(rig, 0.01))
    if kind in _STUDY_KINDS:
        _, defaults, factory = _STUDY_KINDS[kind]
        return factory(rig, {**defaults, **options})
    from frictionlab.controller_registry import REGISTRY, build_controller

    ts = float(options.pop("sample_time_s"))
    controller = build_controller(kind, sample_time_s=ts, params=options, rig=rig, source="study")
    merged = {**REGISTRY[kind].defaults, **options}
    target = merged.get("target_m", merged.get("reference_m"))
    return BuiltController(controller, {}, None if target is None else float(target))


def build(rig: str, kind: str, options: Mapping[str, Any]) -> BuiltController:
    """The controller of one design point: designed once per process, copied per call.

    The design step is cached; every call returns its own copy of the controller, so chunks
    run in threads of one process (a Dask worker) never share a controller's state. Callers
    ``reset()`` it before every run.
    """
    cached = _build_cached(rig, kind, json.dumps(dict(options), sort_keys=True, default=float))
    return dataclasses.replace(cached, controller=copy.deepcopy(cached.controller))
