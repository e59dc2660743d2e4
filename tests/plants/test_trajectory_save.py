"""Trajectory.save: the meta it accepts, the conversions it makes and its atomic write."""

from __future__ import annotations

import os

import numpy as np
import pytest

from plants import Trajectory
from plants.trajectory import json_ready_meta


def _trajectory(meta: dict) -> Trajectory:
    n = 3
    t = np.arange(n) * 0.01
    return Trajectory(
        t=t,
        x=np.column_stack([t, 2.0 * t]),
        u=np.ones((n, 1)),
        u_requested=np.full((n, 1), 1.5),
        y=t[:, None].copy(),
        d=np.zeros((n, 1)),
        events=(),
        state_names=("q", "q_dot"),
        input_names=("u",),
        output_names=("q",),
        disturbance_names=("F_d",),
        meta=meta,
    )


GOOD_META = {"rig": "pendulum", "dt": 0.001, "seed": None, "ok": True, "gains": [[1.0, 2.0]]}


def test_round_trip_keeps_arrays_and_meta(tmp_path):
    traj = _trajectory(dict(GOOD_META))
    back = Trajectory.load(traj.save(tmp_path / "run.npz"))
    for name in ("t", "x", "u", "u_requested", "y", "d"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
    assert back.meta == GOOD_META
    assert back.state_names == ("q", "q_dot")


@pytest.mark.parametrize(
    ("meta", "where", "type_name"),
    [
        ({"K": np.eye(2)}, "meta['K']", "numpy.ndarray"),
        ({"x0": (0.0, 1.0)}, "meta['x0']", "builtins.tuple"),
        ({"controller": {"gains": [1.0, (2.0, 3.0)]}}, "meta['controller']['gains'][1]", "tuple"),
        ({"z": 1 + 2j}, "meta['z']", "builtins.complex"),
        ({"c": np.complex128(1j)}, "meta['c']", "numpy.complex128"),
    ],
)
def test_bad_meta_is_refused_and_the_existing_file_kept(tmp_path, meta, where, type_name):
    path = _trajectory(dict(GOOD_META)).save(tmp_path / "run.npz")
    before = path.read_bytes()
    with pytest.raises(TypeError) as err:
        _trajectory(meta).save(path)
    message = str(err.value)
    assert where in message
    assert type_name in message
    assert "JSON-ready" in message
    # Before the fix the file was truncated to 0 bytes; now it is untouched and no temporary
    # file is left behind.
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.npz"]
    assert Trajectory.load(path).meta == GOOD_META


@pytest.mark.parametrize("key", [1, 2.5, ("a", "b")])
def test_non_string_keys_are_refused(tmp_path, key):
    with pytest.raises(TypeError, match=r"meta\['outer'\] keys must be str") as err:
        _trajectory({"outer": {key: "v"}}).save(tmp_path / "run.npz")
    assert f"got key {key!r} of type {type(key).__name__}" in str(err.value)
    assert list(tmp_path.iterdir()) == []


def test_numpy_scalars_are_converted_to_python_numbers(tmp_path):
    meta = {
        "gain": np.float32(1.5),
        "n": np.int64(3),
        "flag": np.bool_(True),
        "nested": [{"w": np.float64(0.1)}],
    }
    back = Trajectory.load(_trajectory(meta).save(tmp_path / "run.npz")).meta
    assert back == {"gain": 1.5, "n": 3, "flag": True, "nested": [{"w": 0.1}]}
    assert back == meta  # compares equal to what was stored
    assert [type(back[k]) for k in ("gain", "n", "flag")] == [float, int, bool]
    # The conversion is a copy: the trajectory's own meta is left as it was.
    converted = json_ready_meta(meta)
    assert type(converted["gain"]) is float and type(meta["gain"]) is np.float32


def test_save_writes_the_path_as_given_with_umask_permissions(tmp_path):
    # The temporary file is created 0o666 & ~umask, like open(path, "wb") did: not 0o600.
    old = os.umask(0o022)
    try:
        path = _trajectory({}).save(tmp_path / "run.bin")
    finally:
        os.umask(old)
    assert path == tmp_path / "run.bin"
    assert path.stat().st_mode & 0o777 == 0o644
    assert Trajectory.load(path).meta == {}


def test_meta_must_be_a_dict():
    with pytest.raises(TypeError, match=r"Trajectory\.meta must be a dict; got list"):
        json_ready_meta([1, 2])  # type: ignore[arg-type]


def test_load_names_what_the_file_is_not(tmp_path):
    with pytest.raises(
        FileNotFoundError, match=r"path: expected a trajectory file .* does not exist"
    ):
        Trajectory.load(tmp_path / "missing.npz")
    text = tmp_path / "run.log"
    text.write_text("not an archive\n")
    with pytest.raises(
        ValueError, match=r"path: expected a trajectory file .* is not an \.npz archive"
    ):
        Trajectory.load(text)
    other = tmp_path / "other.npz"
    np.savez(other, a=np.zeros(3))
    with pytest.raises(ValueError, match=r"not a frictionlab trajectory file \(no header\)"):
        Trajectory.load(other)
