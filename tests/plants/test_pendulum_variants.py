"""The pendulum's batch variants as arrays equal the per-rig constants bit for bit, and bad
variants are named by field and index."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import plants
from plants import _compiled_pendulum
from plants._pendulum_variants import field_array, pendulum_variants


def _random_params(n: int, seed: int = 3) -> list[plants.CartPendulumParams]:
    rng = np.random.default_rng(seed)
    base = plants.CartPendulumParams()
    out = []
    for _ in range(n):
        fc = float(rng.uniform(0.0, 5.0))
        out.append(
            dataclasses.replace(
                base,
                cart_mass_kg=float(rng.uniform(0.5, 5.0)),
                rod_mass_kg=float(rng.uniform(0.1, 1.5)),
                rod_length_m=float(rng.uniform(0.2, 1.2)),
                gravity_m_s2=float(rng.uniform(9.7, 9.9)),
                force_gain_n_per_v=float(rng.uniform(1.0, 10.0)),
                back_emf_damping_ns_per_m=float(rng.uniform(0.0, 20.0)),
                coulomb_force_n=fc,
                breakaway_force_n=fc * float(rng.uniform(1.0, 1.5)),
                cart_viscous_ns_per_m=float(rng.uniform(0.0, 2.0)),
                pivot_viscous_nms_per_rad=float(rng.uniform(0.0, 1e-3)),
                amplifier_limit_v=float(rng.uniform(5.0, 12.0)),
            )
        )
    out.append(dataclasses.replace(base, cart_mass_kg=2, rod_mass_kg=1))  # integer fields
    return out


@pytest.mark.parametrize("input_form", ["voltage", "force"])
@pytest.mark.parametrize("friction", [True, False])
def test_variants_equal_rig_constants_bitwise(input_form: str, friction: bool) -> None:
    params = _random_params(40)
    rigs = [plants.CartPendulum(p, input_form=input_form) for p in params]  # type: ignore[arg-type]
    models = [r if friction else r.frictionless() for r in rigs]
    v = pendulum_variants(params, input_form=input_form, friction=friction)
    np.testing.assert_array_equal(v.constants, _compiled_pendulum.pendulum_constants_batch(models))
    np.testing.assert_array_equal(v.lo, np.stack([r.input_limits[0] for r in rigs]))
    np.testing.assert_array_equal(v.hi, np.stack([r.input_limits[1] for r in rigs]))
    assert v.params == tuple(params)


def _tampered(field: str, value: object) -> plants.CartPendulumParams:
    p = plants.CartPendulumParams()
    object.__setattr__(p, field, value)  # a frozen instance changed behind its back
    return p


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("rod_mass_kg", -0.1, "> 0 and finite"),
        ("cart_mass_kg", float("nan"), "> 0 and finite"),
        ("coulomb_force_n", -1.0, ">= 0"),
        ("breakaway_force_n", 1.0, ">= coulomb_force_n = 3.0"),
        ("rod_length_m", "long", "a real number"),
    ],
)
def test_bad_variant_names_field_and_index(field: str, value: object, expected: str) -> None:
    good = plants.CartPendulumParams()
    batch = [good, good, _tampered(field, value), good]
    with pytest.raises(plants.InvalidParameter) as info:
        field_array(batch, plants.CartPendulumParams)
    assert info.value.field == field
    assert str(info.value).startswith(f"params_batch[2].{field} must be {expected}")


def test_simulate_batch_names_the_bad_variant() -> None:
    rig = plants.CartPendulum()
    batch = [rig.params, _tampered("rod_mass_kg", 0.0)]
    with pytest.raises(plants.InvalidParameter, match=r"params_batch\[1\]\.rod_mass_kg"):
        plants.simulate_batch(rig, 0.01, params_batch=batch)
    with pytest.raises(
        plants.InvalidSignal, match=r"params_batch\[1\] must be a CartPendulumParams"
    ):
        plants.simulate_batch(rig, 0.01, params_batch=[rig.params, plants.ToraParams()])


def test_fast_events_equal_constructed_ones() -> None:
    import pickle

    from plants.events import EventKind, StickSlipEvent

    EV = np.zeros((3, 4, 5))
    EV[0, 0] = (0, 0.25, 1, 0.01, 2.5)  # SLIP
    EV[0, 1] = (0, 0.5, 0, 0.02, -1.0)  # STICK
    EV[2, 0] = (2, 0.75, 3, 0.5, -0.3)  # IMPACT: velocity in the last column
    got = _compiled_pendulum.events_by_trajectory(EV, np.array([2, 0, 1]), "cart")
    want = [
        [
            StickSlipEvent(0.25, "cart", EventKind.SLIP, 0.01, 2.5),
            StickSlipEvent(0.5, "cart", EventKind.STICK, 0.02, -1.0),
        ],
        [],
        [StickSlipEvent(0.75, "x", EventKind.IMPACT, 0.5, 0.0, -0.3)],
    ]
    assert got == want
    assert [hash(e) for e in got[0]] == [hash(e) for e in want[0]]
    assert pickle.loads(pickle.dumps(got)) == want
    with pytest.raises(dataclasses.FrozenInstanceError):
        got[0][0].t = 1.0  # type: ignore[misc]
