"""Replays: resampling, the animation's keyframes against the pose maps, and run-log reading."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from viz.errors import RunLogError, StateShapeError, UnknownRig
from viz.geometry import plant_geometry
from viz.offline import offline_visualizer
from viz.poses import body_poses
from viz.replay import (
    RunRecord,
    as_run_record,
    build_animation,
    export_replay_html,
    infer_rig,
    load_run,
    replay,
    resample,
)
from viz.scenes import build_scene


def _tora_record() -> RunRecord:
    t = np.linspace(0.0, 2.0, 401)
    x = np.column_stack([0.05 * np.sin(2 * t), np.zeros_like(t), 1.5 * t, np.zeros_like(t)])
    return RunRecord("tora", t, x, "test")


def test_resample_is_exact_on_linear_histories_and_caps_frames() -> None:
    t = np.array([0.0, 0.5, 2.0])
    x = np.column_stack([t, 2 * t, -t, 3 + t])
    record = RunRecord("macha", t, x)
    times, states = resample(record, fps=10.0, max_frames=1000)
    assert times.size == 21 and times[-1] == pytest.approx(2.0)
    np.testing.assert_allclose(states[:, 1], 2 * times, atol=1e-12)
    capped, _ = resample(record, fps=1000.0, max_frames=50)
    assert capped.size == 50 and capped[-1] == pytest.approx(2.0)


def test_animation_keyframes_are_the_poses_of_the_resampled_states() -> None:
    record = _tora_record()
    scene = build_scene(offline_visualizer(), "tora")
    anim = build_animation(scene, record, fps=20.0)
    assert anim.frames == 41 and anim.fps == pytest.approx(20.0)
    clips = {entry["path"]: entry["clip"] for entry in anim.animation.lower()}
    _, states = resample(record, 20.0, 3600)
    poses = body_poses("tora", states, scene.geometry)
    arm = {tr["name"]: tr for tr in clips["/meshcat/frictionlab/tora/arm"]["tracks"]}
    k = 17
    key = arm[".position"]["keys"][k]
    assert key["time"] == k
    np.testing.assert_allclose(key["value"], poses["arm_to_world"][k, :3, 3], atol=1e-12)
    # Quaternion (x, y, z, w) of R_z(pi/2 - theta): rotation about z by that angle.
    angle = 0.5 * np.pi - states[k, 2]
    q = arm[".quaternion"]["keys"][k]["value"]
    np.testing.assert_allclose(
        np.abs(q), np.abs([0.0, 0.0, np.sin(angle / 2), np.cos(angle / 2)]), atol=1e-9
    )
    spring = {tr["name"]: tr for tr in clips["/meshcat/frictionlab/tora/spring"]["tracks"]}
    g = scene.geometry
    expected = g.wall_to_cart_m + states[k, 0] - 0.5 * g.cart_size_m[0]
    assert spring[".scale"]["keys"][k]["value"][0] == pytest.approx(expected, abs=1e-12)


def test_exported_replay_holds_the_animation(tmp_path: Path) -> None:
    page = export_replay_html(_tora_record(), tmp_path / "tora.html", fps=10.0)
    html = page.read_text()
    assert "MeshCat.Viewer" in html and html.count('run("') > 10
    assert "tora replay: test" in html


def _fake_trajectory() -> SimpleNamespace:
    t = np.linspace(0.0, 1.0, 11)
    x = np.column_stack([0.1 * t, np.zeros_like(t), 0.3 * t, np.ones_like(t)])
    return SimpleNamespace(
        t=t,
        x=x,
        u=np.zeros((11, 1)),
        y=x[:, [0, 2, 3]],
        d=np.zeros((11, 1)),
        state_names=("alpha", "alpha_dot", "x", "x_dot"),
        input_names=("u",),
        output_names=("alpha", "x", "x_dot"),
        disturbance_names=("F_d",),
        meta={"rig": "pendulum"},
        events=(),
    )


def test_run_log_written_by_hw_io_is_read_back(tmp_path: Path) -> None:
    runlog = pytest.importorskip("hw_io.runlog", reason="hw_io.runlog not available")
    path = runlog.write_trajectory_log(_fake_trajectory(), tmp_path / "run.fllog")
    record = load_run(path)
    assert record.rig == "pendulum" and record.source == "run.fllog"
    np.testing.assert_allclose(record.x, _fake_trajectory().x)


def test_rig_log_with_outputs_only_is_drawn_from_them() -> None:
    traj = _fake_trajectory()
    rig_log = SimpleNamespace(
        t=traj.t,
        x=np.empty((11, 0)),
        y=traj.y,
        output_names=traj.output_names,
        state_names=(),
        meta={},
    )
    record = as_run_record(rig_log)
    assert record.rig == "pendulum"
    np.testing.assert_allclose(record.x[:, [0, 2, 3]], traj.y)
    np.testing.assert_array_equal(record.x[:, 1], 0.0)  # alpha_dot is not measured


def test_rig_inference_and_refusals(tmp_path: Path) -> None:
    assert infer_rig(("x", "theta", "x_dot", "theta_dot")) == "macha"
    assert infer_rig(("e", "e_dot", "theta", "theta_dot", "phi", "phi_dot")) == "tora"
    assert infer_rig(("q1", "q2")) is None
    with pytest.raises(UnknownRig):
        as_run_record(SimpleNamespace(t=np.zeros(2), x=np.zeros((2, 4)), state_names=("a",) * 4))
    with pytest.raises(StateShapeError, match=r"x: expected shape \(3, 4\) to match t"):
        RunRecord("pendulum", np.zeros(3), np.zeros((2, 4)))
    with pytest.raises(StateShapeError, match="non-decreasing"):
        RunRecord("pendulum", np.array([0.0, 1.0, 0.5]), np.zeros((3, 4)))
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"not a log at all")
    with pytest.raises(RunLogError, match=r"junk\.bin"):
        load_run(junk)
    with pytest.raises(RunLogError, match="no such file"):
        load_run(tmp_path / "missing.fllog")


def test_a_real_simulated_trajectory_saved_by_plants_replays(tmp_path: Path) -> None:
    plants = pytest.importorskip("plants", reason="plants not available")
    rig = plants.get_rig("tora", variant="hbridge")
    traj = plants.simulate(rig, plants.OpenLoop([0.05]), 1.0, x0=[0.02, 0, 0, 0, 0, 0])
    path = traj.save(tmp_path / "tora.npz")
    record = load_run(path)
    assert record.rig == "tora" and record.x.shape == (traj.t.size, 6)
    assert record.meta["rig"] == "tora"
    anim = replay(offline_visualizer(), record, fps=20.0)
    assert anim.frames == 21
    # Drawn with the plant's own dimensions (plants.ToraGeometry.arm_length_m).
    scene_geometry = plant_geometry("tora", record.meta)
    assert scene_geometry.arm_length_m == pytest.approx(rig.geometry.arm_length_m)


def test_quaternions_match_meshcats_conversion_including_half_turns() -> None:
    from meshcat import transformations as tf

    from viz.replay import quaternions_xyzw

    rng = np.random.default_rng(11)
    quats = rng.standard_normal((200, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    R = [tf.quaternion_matrix(q)[:3, :3] for q in quats]
    R += [np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1]), np.eye(3)]
    ours = quaternions_xyzw(np.array(R))
    for Rk, q in zip(R, ours, strict=True):
        T = np.eye(4)
        T[:3, :3] = Rk
        w, x, y, z = tf.quaternion_from_matrix(T)
        # q and -q are the same rotation.
        assert abs(np.dot(q, [x, y, z, w])) == pytest.approx(1.0, abs=1e-12)
        assert q[3] >= 0


@pytest.mark.parametrize("rig", ["pendulum", "macha", "tora"])
def test_fast_tracks_equal_meshcats_per_frame_animation(rig: str) -> None:
    # The benchmark's peer is meshcat's own AnimationFrameVisualizer path.
    from frictionlab.benchmarks.replay import _keyframes, _peer_animation, _record

    scene = build_scene(offline_visualizer(), rig)
    record = _record(rig, 2.0)
    ours = build_animation(scene, record, fps=15.0)
    peer = _keyframes(_peer_animation(scene, record, ours.fps))
    mine = _keyframes(ours.animation)
    assert mine.keys() == peer.keys()
    for key, values in mine.items():
        np.testing.assert_allclose(values, peer[key], atol=1e-12, err_msg=str(key))


def test_a_text_file_is_refused_as_neither_log_nor_npz(tmp_path: Path) -> None:
    # `frictionlab view bad.log` on a text file used to blame "pickled (object) data ...
    # allow_pickle" (np.load's guess); the error says what the file is not and what was expected.
    bad = tmp_path / "bad.log"
    bad.write_text("garbage\n")
    with pytest.raises(RunLogError) as info:
        load_run(bad)
    message = str(info.value)
    assert "pickle" not in message
    assert "bad.log" in message and "not a run log or a saved Trajectory" in message
    assert "b'FLRUNLOG'" in message and ".npz" in message
    assert "starts with b'garbage\\n'" in message
    # A damaged .npz still reaches np.load and is reported with its reason.
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"PK\x03\x04" + b"\x00" * 20)
    with pytest.raises(RunLogError, match="neither a run log nor a saved Trajectory"):
        load_run(broken)


def test_export_replay_html_takes_a_plants_trajectory(tmp_path: Path) -> None:
    # A user passes what plants.simulate returned: the page is the one of its RunRecord.
    import plants
    from controllers import StateFeedbackController

    rig = plants.CartPendulum()
    ctrl = StateFeedbackController(
        np.zeros((1, 4)), 0.01, state_names=rig.state_names, output_names=rig.output_names
    )
    traj = plants.simulate(rig, ctrl, 0.3, x0=[0.05, 0.0, 0.0, 0.0])
    page = export_replay_html(traj, tmp_path / "traj.html", fps=10.0)
    assert "pendulum replay: Trajectory" in page.read_text()
    got = replay(offline_visualizer(), traj, fps=10.0)
    ref = replay(offline_visualizer(), as_run_record(traj), fps=10.0)
    assert got.frames == ref.frames == 4
    assert got.animation.lower() == ref.animation.lower()


def test_replay_of_something_that_is_not_a_run_names_the_expected_types(tmp_path: Path) -> None:
    with pytest.raises(TypeError, match=r"record: expected a viz.RunRecord, a plants.Trajectory"):
        export_replay_html(np.eye(2), tmp_path / "x.html")
    with pytest.raises(TypeError, match=r"got ndarray"):
        export_replay_html(np.eye(2), tmp_path / "x.html")


def test_replay_into_a_missing_folder_is_an_error_not_a_new_folder(tmp_path: Path) -> None:
    target = tmp_path / "missing" / "x.html"
    with pytest.raises(FileNotFoundError, match=r"folder '.*missing' does not exist"):
        export_replay_html(_tora_record(), target)
    assert not target.parent.exists()
