"""Study specs: validation before any task starts, reproducible task expansion."""

from __future__ import annotations

import numpy as np
import pytest

from frictionlab.study.distributions import Grid, Normal, Uniform, parse_entry
from frictionlab.study.errors import SpecError
from frictionlab.study.spec import parse_spec
from frictionlab.study.tasks import count, expand

PARAMS = ["coulomb_force_n", "stiction_force_n", "cart_mass_kg"]
KINDS = {"lqr": ["sample_time_s"], "hinf": ["design", "friction_weight"]}
METRICS = ["limit_cycle_pp_m", "peak_input"]


def _spec(**over):
    data = {
        "study": {"name": "t", "rig": "pendulum", "runs": 3, "seed": 7},
        "parameters": {
            "coulomb_force_n": {"dist": "uniform", "low": 1.0, "high": 3.0},
            "cart_mass_kg": {"grid": [1.9, 2.1]},
        },
        "controllers": [
            {"name": "lqr", "kind": "lqr"},
            {
                "name": "hinf",
                "kind": "hinf",
                "options": {"friction_weight": {"linspace": [0.5, 1.0, 3]}},
            },
        ],
        "metrics": {"names": METRICS},
    }
    data.update(over)
    return parse_spec(
        data, rig_parameter_names=PARAMS, controller_options=KINDS, metric_names=METRICS
    )


def test_task_count_is_the_product_of_grids_and_runs() -> None:
    spec = _spec()
    tasks = list(expand(spec))
    # lqr: 1 design x 2 plant grid points x 3 runs; hinf: 3 designs x 2 x 3.
    assert len(tasks) == count(spec) == 6 + 18
    assert len({t.task_id for t in tasks}) == len(tasks)


def test_expansion_is_reproducible_and_plants_are_shared_across_controllers() -> None:
    a, b = list(expand(_spec())), list(expand(_spec()))
    assert a == b
    lqr = {t.task_id.split("/", 2)[2]: t.parameters for t in a if t.controller == "lqr"}
    hinf = [t for t in a if t.controller == "hinf"]
    for t in hinf:  # common random numbers: same plant draw for the same (grid, run)
        assert t.parameters == lqr[t.task_id.split("/", 2)[2]]
    noise = {t.task_id.split("/", 2)[2]: t.noise_seed for t in a if t.controller == "lqr"}
    assert all(t.noise_seed == noise[t.task_id.split("/", 2)[2]] for t in hinf)  # paired noise
    assert len(set(noise.values())) == len(noise)  # but a fresh draw per run


def test_draws_follow_the_distribution() -> None:
    spec = _spec(study={"rig": "pendulum", "runs": 400, "seed": 1})
    values = np.array(
        [t.parameters["coulomb_force_n"] for t in expand(spec) if t.controller == "lqr"]
    )
    assert values.min() >= 1.0 and values.max() <= 3.0
    assert abs(values.mean() - 2.0) < 0.1  # 800 draws of U(1, 3): sd of the mean ~0.02


def test_seed_changes_draws() -> None:
    a = [t.parameters for t in expand(_spec())]
    b = [t.parameters for t in expand(_spec(study={"rig": "pendulum", "runs": 3, "seed": 8}))]
    assert a != b


@pytest.mark.parametrize(
    ("over", "key"),
    [
        ({"parameters": {"mass_of_moon": 1.0}}, "parameters.mass_of_moon"),
        ({"parameters": {"cart_mass_kg": {"grid": []}}}, "parameters.cart_mass_kg"),
        (
            {"parameters": {"cart_mass_kg": {"dist": "uniform", "low": 2, "high": 1}}},
            "parameters.cart_mass_kg",
        ),
        ({"parameters": {"cart_mass_kg": {"dist": "beta", "a": 1}}}, "parameters.cart_mass_kg"),
        ({"controllers": []}, "controllers"),
        ({"controllers": [{"kind": "pid"}]}, "controllers[0].kind"),
        (
            {"controllers": [{"kind": "lqr", "options": {"horizon": 3}}]},
            "controllers[0].options.horizon",
        ),
        ({"metrics": {"names": ["joy"]}}, "metrics.names"),
        ({"study": {"rig": "pendulum", "runs": 0}}, "study.runs"),
        ({"scenario": {"t_final_s": -1.0}}, "scenario"),
        ({"scenario": {"speed": 1.0}}, "scenario"),
    ],
)
def test_bad_specs_name_the_key(over, key) -> None:
    with pytest.raises(SpecError) as err:
        _spec(**over)
    assert err.value.key == key
    assert key in str(err.value)


def test_entries() -> None:
    assert parse_entry("k", {"dist": "uniform", "low": 0, "high": 2}) == Uniform(0.0, 2.0)
    assert parse_entry("k", {"linspace": [0, 1, 3]}) == Grid((0.0, 0.5, 1.0))
    n = parse_entry("k", {"dist": "normal", "mean": 1, "std": 0.1, "low": 0.9, "high": 1.1})
    assert isinstance(n, Normal)
    rng = np.random.default_rng(0)
    assert all(0.9 <= n.sample(rng) <= 1.1 for _ in range(200))
    with pytest.raises(SpecError, match="finite"):
        parse_entry("k", float("nan"))
