"""A spec whose runs cannot start is refused when it is loaded, before any design or task.

Repros: /tmp/review/s_short_x0.toml (x0 of 2 entries for the 4-state pendulum) and
s_negative_friction.toml (coulomb_force_n uniform on [-5, -1]) used to run every H∞ design and
then fail 600/600 tasks.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from frictionlab.study.errors import SpecError
from frictionlab.study.spec import load_spec, parse_spec


def _data(**over):
    data = {
        "study": {"name": "t", "rig": "pendulum", "runs": 2, "seed": 1},
        "scenario": {"t_final_s": 1.0, "x0": [0.05, 0.0, 0.0, 0.0]},
        "parameters": {
            "coulomb_force_n": {"dist": "uniform", "low": 1.8, "high": 4.2},
            "breakaway_force_n": {"dist": "uniform", "low": 4.2, "high": 5.6},
        },
        "controllers": [{"name": "lqr", "kind": "pendulum-lqr"}],
        "metrics": {"names": ["peak_input"]},
    }
    data.update(over)
    return data


def test_valid_spec_passes_with_a_cross_bound_left_to_the_runs() -> None:
    # coulomb high = 4.2 > nominal breakaway 4.0: only the joint draw decides that bound.
    spec = parse_spec(_data())
    assert spec.scenario.x0 == (0.05, 0.0, 0.0, 0.0)


def test_short_x0_is_refused_naming_the_rig_states() -> None:
    with pytest.raises(SpecError) as info:
        parse_spec(_data(scenario={"t_final_s": 1.0, "x0": [0.05, 0.0]}))
    assert info.value.key == "scenario.x0"
    message = str(info.value)
    assert "expected 4 entries" in message and "alpha, alpha_dot, x, x_dot" in message
    assert "got 2" in message


@pytest.mark.parametrize(
    ("entry", "reached"),
    [
        ({"dist": "uniform", "low": -5.0, "high": -1.0}, "-5"),
        ({"dist": "uniform", "low": -0.5, "high": 2.0}, "-0.5"),
        ({"grid": [1.0, -2.0]}, "-2"),
        (-1.0, "-1"),
        ({"dist": "normal", "mean": 0.1, "std": 0.1}, "-0.3"),
    ],
)
def test_friction_spread_below_zero_is_refused(entry, reached: str) -> None:
    data = _data()
    data["parameters"] = {"coulomb_force_n": entry}
    with pytest.raises(SpecError) as info:
        parse_spec(data)
    assert info.value.key == "parameters.coulomb_force_n"
    assert f"reaches {reached}," in str(info.value) and "must be >= 0" in str(info.value)


def test_zero_mass_is_refused_and_truncated_normal_passes() -> None:
    data = _data()
    data["parameters"] = {"cart_mass_kg": {"grid": [0.0, 2.0]}}
    with pytest.raises(SpecError, match=r"cart_mass_kg must be > 0"):
        parse_spec(data)
    data["parameters"] = {"coulomb_force_n": {"dist": "normal", "mean": 0.1, "std": 0.1, "low": 0}}
    assert "coulomb_force_n" in parse_spec(data).parameters


def test_reviewer_files_are_refused_at_load(tmp_path: Path) -> None:
    text = (
        '[study]\nrig = "pendulum"\nruns = 200\n[scenario]\nx0 = [0.05, 0.0]\n'
        '[parameters]\ncoulomb_force_n = { dist = "uniform", low = 1.8, high = 4.2 }\n'
        '[[controllers]]\nname = "hinf"\nkind = "pendulum-hinf"\n'
        'options = { design = "combined" }\n'
    )
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(SpecError, match=r"scenario\.x0"):
        load_spec(path)
    path.write_text(
        text.replace("[0.05, 0.0]", "[0.05, 0.0, 0.0, 0.0]").replace(
            "low = 1.8, high = 4.2", "low = -5.0, high = -1.0"
        )
    )
    with pytest.raises(SpecError, match=r"parameters\.coulomb_force_n"):
        load_spec(path)
