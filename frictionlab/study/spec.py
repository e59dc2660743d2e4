"""The study spec: a TOML file naming a rig, controllers, parameter spreads, scenario, metrics.

Example
-------
.. code-block:: toml

    [study]
    name = "pendulum-friction"
    rig = "pendulum"
    runs = 200              # Monte-Carlo draws per grid point and controller
    seed = 1

    [scenario]
    t_final_s = 8.0
    x0 = [0.05, 0.0, 0.0, 0.0]

    [parameters]            # plant parameter fields of the rig's parameter dataclass
    coulomb_force_n = { dist = "uniform", low = 1.0, high = 4.0 }

    [[controllers]]
    name = "lqr"
    kind = "lqr"

    [[controllers]]
    name = "hinf-combined"
    kind = "hinf_pendulum"
    options = { design = "combined", friction_weight = { linspace = [0.25, 2.0, 8] } }

    [metrics]
    names = ["limit_cycle_pp_m", "peak_input", "static_error_m"]

Every name is checked against what exists (the rig's parameter fields, the controller kinds and
their options, the metric names) before any task starts.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from frictionlab.study.distributions import Entry, Fixed, Grid, parse_entry
from frictionlab.study.errors import SpecError
from frictionlab.study.spec_checks import check_parameter_bounds, check_x0


@dataclass(frozen=True)
class Scenario:
    """What every run of the study simulates.

    Attributes
    ----------
    t_final_s : float
        Simulated duration [s].
    dt_s : float
        Physics step [s].
    x0 : tuple of float or None
        Initial state (rig order); ``None`` uses the rig's default.
    reference : float
        Set-point of the controlled output (cart position [m] for the pendulum and MACHA).
    disturbance_force_n : float
        Constant external force on the cart [N] (the TORA exosystem amplitude for TORA).
    noise : bool
        Whether sensor noise is simulated.
    """

    t_final_s: float = 10.0
    dt_s: float = 1e-3
    x0: tuple[float, ...] | None = None
    reference: float = 0.0
    disturbance_force_n: float = 0.0
    noise: bool = True


@dataclass(frozen=True)
class ControllerSpec:
    """One controller of the study: a kind from the registry and its (possibly swept) options."""

    name: str
    kind: str
    options: Mapping[str, Entry] = field(default_factory=dict)


@dataclass(frozen=True)
class StudySpec:
    """A parsed and validated study."""

    name: str
    rig: str
    runs: int
    seed: int
    scenario: Scenario
    parameters: Mapping[str, Entry]
    controllers: tuple[ControllerSpec, ...]
    metrics: tuple[str, ...]
    source: Mapping[str, Any] = field(default_factory=dict, repr=False)

    def digest(self) -> str:
        """A stable hash of the spec's content (used to refuse resuming a different study)."""
        text = json.dumps(self.source, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _require(table: Mapping[str, Any], key: str, where: str, kind: type | tuple[type, ...]) -> Any:
    if key not in table:
        raise SpecError(f"{where}.{key}", "is missing")
    value = table[key]
    if not isinstance(value, kind) or (isinstance(value, bool) and kind is not bool):
        raise SpecError(f"{where}.{key}", f"expected {kind}; got {value!r}")
    return value


def _check_unknown(table: Mapping[str, Any], allowed: Sequence[str], where: str) -> None:
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise SpecError(where, f"unknown keys {unknown}; allowed: {sorted(allowed)}")


def _parse_scenario(table: Mapping[str, Any]) -> Scenario:
    names = [f.name for f in dataclasses.fields(Scenario)]
    _check_unknown(table, names, "scenario")
    values: dict[str, Any] = {}
    for key, value in table.items():
        if key == "x0":
            if not isinstance(value, list) or not all(isinstance(v, int | float) for v in value):
                raise SpecError("scenario.x0", f"expected a list of numbers; got {value!r}")
            values[key] = tuple(float(v) for v in value)
        elif key == "noise":
            if not isinstance(value, bool):
                raise SpecError("scenario.noise", f"expected true or false; got {value!r}")
            values[key] = value
        else:
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise SpecError(f"scenario.{key}", f"expected a number; got {value!r}")
            if not math.isfinite(value):
                raise SpecError(f"scenario.{key}", f"must be finite; got {value!r}")
            values[key] = float(value)
    scenario = Scenario(**values)
    if scenario.t_final_s <= 0 or scenario.dt_s <= 0 or scenario.dt_s > scenario.t_final_s:
        raise SpecError(
            "scenario",
            f"need 0 < dt_s <= t_final_s; got dt_s={scenario.dt_s}, t_final_s={scenario.t_final_s}",
        )
    return scenario


def parse_spec(
    data: Mapping[str, Any],
    *,
    rig_parameter_names: Sequence[str] | None = None,
    controller_options: Mapping[str, Sequence[str]] | None = None,
    metric_names: Sequence[str] | None = None,
) -> StudySpec:
    """Validate a spec (as read from TOML) and return a :class:`StudySpec`.

    Parameters
    ----------
    data : mapping
        The TOML document.
    rig_parameter_names : sequence of str, optional
        Fields of the rig's parameter dataclass; ``None`` looks them up from :mod:`plants`.
    controller_options : mapping of str to sequence of str, optional
        Controller kinds and the options each accepts; ``None`` uses the study registry.
    metric_names : sequence of str, optional
        Known metrics; ``None`` uses :data:`frictionlab.study.metrics.METRICS`.

    Raises
    ------
    SpecError
        Naming the offending key: unknown parameter, controller kind, option or metric; an
        empty distribution or grid; missing sections; a non-positive run count; an initial
        state ``scenario.x0`` whose length is not the rig's state count; a parameter spread
        reaching outside the parameter's static bounds (:mod:`frictionlab.study.spec_checks`).
    """
    _check_unknown(data, ["study", "scenario", "parameters", "controllers", "metrics"], "spec")
    study = _require(data, "study", "spec", dict)
    _check_unknown(study, ["name", "rig", "runs", "seed"], "study")
    name = str(study.get("name", "study"))
    rig = _require(study, "rig", "study", str)
    runs = int(study.get("runs", 1))
    if runs < 1:
        raise SpecError("study.runs", f"must be >= 1; got {runs}")
    seed = int(study.get("seed", 0))

    rig_parameter_names_given = rig_parameter_names is not None
    if rig_parameter_names is None:
        rig_parameter_names = _rig_parameter_names(rig)
    if controller_options is None:
        from frictionlab.study.registry import controller_option_names

        controller_options = controller_option_names(rig)
    if metric_names is None:
        from frictionlab.study.metrics import METRICS

        metric_names = tuple(METRICS)

    scenario = _parse_scenario(data.get("scenario", {}))

    parameters: dict[str, Entry] = {}
    for key, entry in dict(data.get("parameters", {})).items():
        if key not in rig_parameter_names:
            raise SpecError(
                f"parameters.{key}",
                f"{rig!r} has no parameter {key!r}; its parameters are {sorted(rig_parameter_names)}",
            )
        parameters[key] = parse_entry(f"parameters.{key}", entry)

    raw_controllers = data.get("controllers")
    if not isinstance(raw_controllers, list) or not raw_controllers:
        raise SpecError("controllers", "the study needs at least one [[controllers]] entry")
    controllers: list[ControllerSpec] = []
    for i, raw in enumerate(raw_controllers):
        where = f"controllers[{i}]"
        _check_unknown(raw, ["name", "kind", "options"], where)
        kind = _require(raw, "kind", where, str)
        if kind not in controller_options:
            raise SpecError(
                f"{where}.kind",
                f"unknown controller kind {kind!r} for rig {rig!r}; "
                f"available: {sorted(controller_options)}",
            )
        options: dict[str, Entry] = {}
        for key, entry in dict(raw.get("options", {})).items():
            if key not in controller_options[kind]:
                raise SpecError(
                    f"{where}.options.{key}",
                    f"{kind!r} has no option {key!r}; it takes {sorted(controller_options[kind])}",
                )
            parsed = parse_entry(f"{where}.options.{key}", entry)
            if not isinstance(parsed, Fixed | Grid) and not _is_single_choice(parsed):
                raise SpecError(
                    f"{where}.options.{key}",
                    "design options take a value or a grid/linspace axis, not a distribution",
                )
            options[key] = parsed
        controllers.append(ControllerSpec(str(raw.get("name", kind)), kind, options))
    names = [c.name for c in controllers]
    if len(set(names)) != len(names):
        raise SpecError("controllers", f"controller names must be unique; got {names}")

    metrics_table = data.get("metrics", {})
    metrics = tuple(metrics_table.get("names", metric_names))
    if not metrics:
        raise SpecError("metrics.names", "the study needs at least one metric")
    for metric in metrics:
        if metric not in metric_names:
            raise SpecError(
                "metrics.names", f"unknown metric {metric!r}; known: {sorted(metric_names)}"
            )

    plant = _nominal_rig(rig, required=not rig_parameter_names_given)
    if plant is not None:
        check_x0(scenario.x0, rig, plant)
        check_parameter_bounds(parameters, plant)

    return StudySpec(
        name=name,
        rig=rig,
        runs=runs,
        seed=seed,
        scenario=scenario,
        parameters=parameters,
        controllers=tuple(controllers),
        metrics=metrics,
        source=dict(data),
    )


def _is_single_choice(entry: Entry) -> bool:
    from frictionlab.study.distributions import Choice

    return isinstance(entry, Choice) and len(entry.values) == 1


def _nominal_rig(rig: str, *, required: bool) -> Any:
    """The nominal rig named ``rig``; ``None`` if it does not exist and ``required`` is false.

    (``required`` false: the caller supplied the parameter names itself, e.g. a test's made-up
    rig, so there is nothing to check against.)
    """
    import plants

    try:
        return plants.get_rig(rig)
    except (KeyError, ValueError) as exc:
        if not required:
            return None
        raise SpecError("study.rig", str(exc)) from exc


def _rig_parameter_names(rig: str) -> tuple[str, ...]:
    import plants

    try:
        plant = plants.get_rig(rig)
    except (KeyError, ValueError) as exc:
        raise SpecError("study.rig", str(exc)) from exc
    return tuple(f.name for f in dataclasses.fields(plant.params))


def load_spec(path: str | Path, **kwargs: Any) -> StudySpec:
    """Read and validate a TOML study spec from ``path`` (see :func:`parse_spec`)."""
    path = Path(path)
    if not path.is_file():
        raise SpecError("spec", f"no such file: {path}")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SpecError("spec", f"{path} is not valid TOML: {exc}") from exc
    return parse_spec(data, **kwargs)
