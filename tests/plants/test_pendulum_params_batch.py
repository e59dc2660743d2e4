"""``CartPendulumParamsBatch`` (parameter variants as arrays) and the batch set-up's caches.

The batch must hold exactly the values of the equivalent list of ``CartPendulumParams``
(``dataclasses.replace`` of a base), give the same simulated trajectories bit for bit, and
refuse bad variants with errors naming the variant index and the field. The field-array
cache of :func:`plants._pendulum_variants.pendulum_variants` must never return another
sequence's values.
"""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

import plants
from controllers.state_feedback import pendulum_lqr
from plants import _compiled_pendulum, _pendulum_variants
from plants.batch import _meta
from plants.closed_loop import rig_meta
from plants.linear_law import LinearLaw
from plants.pendulum_params_batch import CartPendulumParamsBatch


def _sampled(
    B: int, seed: int = 5
) -> tuple[dict[str, np.ndarray], list[plants.CartPendulumParams]]:
    rng = np.random.default_rng(seed)
    fc = rng.uniform(0.5, 5.0, B)
    fields = {
        "cart_mass_kg": rng.uniform(1.0, 3.0, B),
        "rod_length_m": rng.uniform(0.3, 0.9, B),
        "coulomb_force_n": fc,
        "breakaway_force_n": fc * rng.uniform(1.0, 1.5, B),
    }
    base = plants.CartPendulumParams()
    as_list = [
        dataclasses.replace(base, **{k: float(v[i]) for k, v in fields.items()}) for i in range(B)
    ]
    return fields, as_list


def test_batch_holds_the_values_of_the_dataclasses() -> None:
    fields, as_list = _sampled(7)
    batch = CartPendulumParamsBatch.from_fields(plants.CartPendulumParams(), **fields)
    assert len(batch) == 7
    assert list(batch) == as_list
    assert batch[3] == as_list[3] and batch[-1] == as_list[-1]
    assert list(batch[2:5]) == as_list[2:5]
    np.testing.assert_array_equal(batch.coulomb_force_n, fields["coulomb_force_n"])
    np.testing.assert_array_equal(batch.column("gravity_m_s2"), np.full(7, 9.81))
    assert batch == CartPendulumParamsBatch.from_params(as_list)
    assert batch.values.shape == (7, len(CartPendulumParamsBatch.FIELDS))
    assert pickle.loads(pickle.dumps(batch)) == batch
    with pytest.raises(IndexError):
        batch[7]


def test_batch_cannot_change() -> None:
    f = np.array([1.0, 2.0])
    batch = CartPendulumParamsBatch.from_fields(coulomb_force_n=f, breakaway_force_n=f)
    f[0] = 99.0  # the caller's array is copied
    assert batch.coulomb_force_n.tolist() == [1.0, 2.0]
    with pytest.raises(ValueError, match="read-only"):
        batch.coulomb_force_n[0] = -1.0
    with pytest.raises(ValueError, match="read-only"):
        batch.values[0, 0] = -1.0
    with pytest.raises(AttributeError):
        batch.no_such_field  # noqa: B018


@pytest.mark.parametrize(
    ("fields", "index", "field", "expected"),
    [
        ({"rod_mass_kg": [0.6, -0.1, 0.6]}, 1, "rod_mass_kg", "> 0 and finite"),
        ({"cart_mass_kg": [2.0, 2.0, np.nan]}, 2, "cart_mass_kg", "> 0 and finite"),
        ({"gravity_m_s2": [np.inf, 9.8, 9.8]}, 0, "gravity_m_s2", "> 0 and finite"),
        ({"coulomb_force_n": [-1.0, 0.0, 1.0]}, 0, "coulomb_force_n", ">= 0"),
        (
            {"coulomb_force_n": [1.0, 5.0, 1.0], "breakaway_force_n": 4.0},
            1,
            "breakaway_force_n",
            ">= coulomb_force_n = 5.0",
        ),
    ],
)
def test_bad_variant_names_its_index_and_field(
    fields: dict[str, object], index: int, field: str, expected: str
) -> None:
    with pytest.raises(plants.InvalidParameter) as info:
        CartPendulumParamsBatch.from_fields(**fields)
    assert info.value.field == field
    assert str(info.value).startswith(
        f"CartPendulumParamsBatch[{index}].{field} must be {expected}"
    )
    # The (B, 13) constructor checks the same way.
    good = CartPendulumParamsBatch.from_fields(size=3)
    values = np.array(good.values)
    values[index, CartPendulumParamsBatch.FIELDS.index(field)] = np.nan
    with pytest.raises(plants.InvalidParameter, match=rf"\[{index}\]\.{field} must be"):
        CartPendulumParamsBatch(values)


def test_malformed_arguments_are_named() -> None:
    with pytest.raises(plants.InvalidParameter, match=r"rod_mass_kg must be a real number"):
        CartPendulumParamsBatch.from_fields(rod_mass_kg=["heavy", "light"])
    with pytest.raises(plants.InvalidParameter, match=r"rod_mass_kg must be a real number"):
        CartPendulumParamsBatch.from_fields(rod_mass_kg=np.array([True, False]))
    with pytest.raises(plants.InvalidParameter, match=r"cart_mass_kg must be a real number"):
        CartPendulumParamsBatch.from_fields(cart_mass_kg=np.ones((2, 2)))
    with pytest.raises(TypeError, match=r"unknown field\(s\) \['cart_mass'\]"):
        CartPendulumParamsBatch.from_fields(cart_mass=[1.0])
    with pytest.raises(plants.InvalidSignal, match="equal lengths"):
        CartPendulumParamsBatch.from_fields(cart_mass_kg=[1.0, 2.0], rod_mass_kg=[0.5])
    with pytest.raises(plants.InvalidSignal, match="equal lengths"):
        CartPendulumParamsBatch.from_fields(size=3, cart_mass_kg=[1.0, 2.0])
    with pytest.raises(plants.InvalidSignal, match=r"^size must be"):
        CartPendulumParamsBatch.from_fields(cart_mass_kg=1.0)
    with pytest.raises(plants.InvalidSignal, match=r"^base must be a CartPendulumParams"):
        CartPendulumParamsBatch.from_fields(plants.ToraParams(), size=2)  # type: ignore[arg-type]
    with pytest.raises(plants.InvalidSignal, match=r"^values must be a real array of shape"):
        CartPendulumParamsBatch(np.ones((3, 12)))
    with pytest.raises(
        plants.InvalidSignal, match=r"params_batch\[1\] must be a CartPendulumParams"
    ):
        CartPendulumParamsBatch.from_params([plants.CartPendulumParams(), plants.ToraParams()])


@pytest.mark.parametrize("input_form", ["voltage", "force"])
@pytest.mark.parametrize("friction", [True, False])
def test_batch_constants_equal_the_rigs_bitwise(input_form: str, friction: bool) -> None:
    fields, as_list = _sampled(9)
    batch = CartPendulumParamsBatch.from_fields(**fields)
    rigs = [plants.CartPendulum(p, input_form=input_form) for p in as_list]  # type: ignore[arg-type]
    models = [r if friction else r.frictionless() for r in rigs]
    v = _pendulum_variants.pendulum_variants(batch, input_form=input_form, friction=friction)
    np.testing.assert_array_equal(v.constants, _compiled_pendulum.pendulum_constants_batch(models))
    np.testing.assert_array_equal(v.lo, np.stack([r.input_limits[0] for r in rigs]))
    np.testing.assert_array_equal(v.hi, np.stack([r.input_limits[1] for r in rigs]))
    assert v.params is batch
    # Kept with the batch, handed out as fresh writable copies.
    again = _pendulum_variants.pendulum_variants(batch, input_form=input_form, friction=friction)
    assert again.constants is not v.constants and again.constants.flags.writeable
    np.testing.assert_array_equal(again.constants, v.constants)


def test_list_cache_is_keyed_by_every_element() -> None:
    _, as_list = _sampled(5, seed=11)
    first = _pendulum_variants.pendulum_variants(as_list, input_form="voltage")
    kept = _pendulum_variants._recent(tuple(as_list))
    assert kept is not None  # the same objects again: not read again
    assert _pendulum_variants.pendulum_variants(as_list, input_form="voltage").params == tuple(
        as_list
    )
    # The same list changed in place, and an equal-length list of other objects: recomputed.
    as_list[2] = dataclasses.replace(as_list[2], cart_mass_kg=7.0)
    assert _pendulum_variants._recent(tuple(as_list)) is None
    changed = _pendulum_variants.pendulum_variants(as_list, input_form="voltage")
    rig = plants.CartPendulum(as_list[2])
    np.testing.assert_array_equal(
        changed.constants[2], _compiled_pendulum.pendulum_constants_batch([rig])[0]
    )
    np.testing.assert_array_equal(changed.constants[[0, 1, 3, 4]], first.constants[[0, 1, 3, 4]])
    assert _pendulum_variants._recent(tuple(as_list[:4])) is None  # a prefix is another batch
    # A bad variant is still refused after good batches were kept.
    bad = plants.CartPendulumParams()
    object.__setattr__(bad, "rod_mass_kg", -1.0)
    with pytest.raises(plants.InvalidParameter, match=r"params_batch\[4\]\.rod_mass_kg"):
        _pendulum_variants.pendulum_variants([*as_list[:4], bad], input_form="voltage")


def _same_results(a: plants.BatchTrajectory, b: plants.BatchTrajectory) -> None:
    for name in ("t", "x", "y", "u", "u_requested", "d"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.events == b.events
    assert a.meta == b.meta


@pytest.mark.skipif(_compiled_pendulum.kernels() is None, reason="numba is not installed")
def test_simulate_batch_with_the_batch_equals_the_list_bitwise() -> None:
    B = 70  # two lane blocks
    fields, as_list = _sampled(B, seed=2)
    batch = CartPendulumParamsBatch.from_fields(**fields)
    rig = plants.CartPendulum()
    ctrl = pendulum_lqr(rig).controller
    X0 = np.zeros((B, 4))
    X0[:, 0] = np.linspace(-0.05, 0.05, B)
    kw = {"controller": ctrl, "x0_batch": X0}
    with_list = plants.simulate_batch(rig, 0.3, params_batch=as_list, **kw)
    with_batch = plants.simulate_batch(rig, 0.3, params_batch=batch, **kw)
    assert with_batch.meta["engine"] == "compiled closed loop"
    _same_results(with_batch, with_list)
    assert with_batch.params is batch
    assert with_batch.trajectory(3).meta["params"] == dataclasses.asdict(as_list[3])
    # And again, from the kept constants and the kept field array.
    _same_results(plants.simulate_batch(rig, 0.3, params_batch=batch, **kw), with_list)
    _same_results(plants.simulate_batch(rig, 0.3, params_batch=as_list, **kw), with_list)


def test_reference_path_takes_the_batch_too() -> None:
    fields, as_list = _sampled(3, seed=4)
    batch = CartPendulumParamsBatch.from_fields(**fields)
    rig = plants.CartPendulum(input_form="force")
    kw = {"u": [2.0], "x0_batch": np.tile([np.pi, 0.0, 0.0, 0.0], (3, 1)), "compiled": False}
    _same_results(
        plants.simulate_batch(rig, 0.05, params_batch=batch, **kw),
        plants.simulate_batch(rig, 0.05, params_batch=as_list, **kw),
    )
    with pytest.raises(plants.InvalidSignal, match=r"params_batch\[0\] must be a ToraParams"):
        plants.simulate_batch(plants.Tora(), 0.01, params_batch=batch)


@pytest.mark.parametrize("rig", [plants.CartPendulum(), plants.Macha(), plants.Tora()])
def test_batch_meta_is_rig_meta_without_params(rig: plants.Rig) -> None:
    want = rig_meta(rig)
    want.pop("params")
    got = _meta(rig, 2, 1e-3, 0.01, 1.0, 3, True, True, None)
    assert {k: got[k] for k in want} == want
    assert "params" not in got


def test_broadcast_repeats_one_law_into_fresh_arrays() -> None:
    rng = np.random.default_rng(0)
    law = LinearLaw(
        A=rng.normal(size=(2, 2)),
        B=rng.normal(size=(2, 3)),
        C=rng.normal(size=(1, 2)),
        D=rng.normal(size=(1, 3)),
        u_offset=[0.5],
        y_offset=rng.normal(size=3),
        x_init=[0.0, 1.0],
        E=rng.normal(size=(2, 3)),
        sample_time=0.01,
    )
    out = law.broadcast(4)
    for name, arr in out.items():
        mine = getattr(law, name)
        np.testing.assert_array_equal(arr, np.broadcast_to(mine, (4, *mine.shape)))
        assert arr.flags.c_contiguous and arr.flags.writeable
        assert not np.shares_memory(arr, mine)
    batched = LinearLaw(**{n: a for n, a in out.items()}, sample_time=0.01)
    np.testing.assert_array_equal(batched.broadcast(4)["A"], out["A"])
    with pytest.raises(plants.InvalidSignal, match="a batch of 5 laws"):
        batched.broadcast(5)
