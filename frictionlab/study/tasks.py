"""Expanding a study into tasks with reproducible, per-task seeds.

Each task is one simulation: a controller, one point of its design grid, one point of the plant
parameter grid, and one Monte-Carlo draw. Seeds come from :class:`numpy.random.SeedSequence`
keyed by the task's coordinates, so a task can be re-run alone and gives the same answer. The
plant draw and the sensor-noise seed depend only on (grid point, run): every controller and
design point meets the same plants and the same noise (common random numbers, which makes
comparisons paired).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from frictionlab.study.distributions import Entry, Grid
from frictionlab.study.spec import StudySpec

# SeedSequence spawn-key namespaces: plant draws and per-run noise never share a stream.
_PLANT_STREAM = 0
_NOISE_STREAM = 1


@dataclass(frozen=True)
class Task:
    """One simulation of the study.

    Attributes
    ----------
    task_id : str
        Stable identifier ``"<controller>/d<design>/p<grid>/r<run>"``.
    controller : str
        Controller name in the spec.
    kind : str
        Controller kind (registry key).
    design : dict
        Controller options at this design point.
    parameters : dict
        Plant parameter overrides for this run (drawn or from the grid).
    noise_seed : int
        Seed of the run's sensor-noise generator.
    """

    task_id: str
    controller: str
    kind: str
    design: Mapping[str, Any]
    parameters: Mapping[str, Any]
    noise_seed: int


def _grid_points(entries: Mapping[str, Entry]) -> list[dict[str, Any]]:
    axes = {k: e.values for k, e in entries.items() if isinstance(e, Grid)}
    keys = sorted(axes)
    return [
        dict(zip(keys, combo, strict=True)) for combo in itertools.product(*(axes[k] for k in keys))
    ]


def _seed(study_seed: int, *key: int) -> np.random.SeedSequence:
    return np.random.SeedSequence(study_seed, spawn_key=key)


def expand(spec: StudySpec) -> Iterator[Task]:
    """Yield every task of ``spec`` in a deterministic order.

    Examples
    --------
    >>> from frictionlab.study.spec import parse_spec
    >>> spec = parse_spec(
    ...     {"study": {"rig": "r", "runs": 2},
    ...      "parameters": {"a": {"dist": "uniform", "low": 0, "high": 1}},
    ...      "controllers": [{"kind": "k", "options": {"g": {"grid": [1, 2]}}}]},
    ...     rig_parameter_names=["a"], controller_options={"k": ["g"]}, metric_names=["m"])
    >>> [t.task_id for t in expand(spec)]
    ['k/d0/p0/r0', 'k/d0/p0/r1', 'k/d1/p0/r0', 'k/d1/p0/r1']
    """
    param_grid = _grid_points(spec.parameters)
    random_params = {k: e for k, e in spec.parameters.items() if not isinstance(e, Grid)}
    for controller in spec.controllers:
        fixed_options = {
            k: e.sample(np.random.default_rng(0))  # Fixed / single Choice: the rng is unused
            for k, e in controller.options.items()
            if not isinstance(e, Grid)
        }
        for d_index, design_point in enumerate(_grid_points(controller.options)):
            design = {**fixed_options, **design_point}
            for p_index, grid_point in enumerate(param_grid):
                for run in range(spec.runs):
                    rng = np.random.default_rng(_seed(spec.seed, _PLANT_STREAM, p_index, run))
                    drawn = {k: random_params[k].sample(rng) for k in sorted(random_params)}
                    # Paired: every controller and design point meets the same noise too.
                    noise = _seed(spec.seed, _NOISE_STREAM, p_index, run)
                    yield Task(
                        task_id=f"{controller.name}/d{d_index}/p{p_index}/r{run}",
                        controller=controller.name,
                        kind=controller.kind,
                        design=design,
                        parameters={**grid_point, **drawn},
                        noise_seed=int(noise.generate_state(1)[0]),
                    )


def count(spec: StudySpec) -> int:
    """Number of tasks in ``spec`` without expanding it."""
    n_params = len(_grid_points(spec.parameters))
    return sum(len(_grid_points(c.options)) for c in spec.controllers) * n_params * spec.runs
