"""Replay of a run — a simulated trajectory or a rig's run log — as a meshcat animation.

Any run reduces to a :class:`RunRecord`: the rig's name, the time axis and a drawable state
history. :func:`as_run_record` builds one from a :class:`plants.Trajectory`, a
:class:`hw_io.runlog.RunLog` or anything with ``t`` and ``x`` (or ``y`` and ``output_names``:
a rig log that measured only outputs is drawn from them, since the poses need positions and
angles only); :func:`load_run` reads a file. :func:`build_animation` resamples the run at a
fixed frame rate into a ``meshcat.animation.Animation``; :func:`export_replay_html` writes the
self-contained static page (:mod:`viz.offline`).

Examples
--------
>>> import numpy as np
>>> t = np.linspace(0.0, 2.0, 201)
>>> x = np.column_stack([0.1 * np.sin(3 * t), np.zeros_like(t), 0.2 * t, np.zeros_like(t)])
>>> record = RunRecord(rig="pendulum", t=t, x=x, source="example")
>>> from viz.offline import offline_visualizer
>>> vis = offline_visualizer()
>>> animation = replay(vis, record, fps=25)
>>> animation.frames
51
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from viz._validation import check_positive
from viz.errors import BadArgument, RunLogError, StateShapeError, UnknownRig
from viz.geometry import RigGeometry, plant_geometry, rig_names
from viz.poses import STATE_SIZES, STRETCHED_BODIES, FloatArray, body_poses, split_scale

logger = logging.getLogger(__name__)

#: State names of each rig, in the order of ``docs/architecture.md`` (the TORA H-bridge model
#: appends ``phi, phi_dot``).
STATE_NAMES: dict[str, tuple[str, ...]] = {
    "macha": ("x", "theta", "x_dot", "theta_dot"),
    "pendulum": ("alpha", "alpha_dot", "x", "x_dot"),
    "tora": ("e", "e_dot", "theta", "theta_dot"),
}


@dataclass(frozen=True)
class RunRecord:
    """The drawable part of a run.

    Attributes
    ----------
    rig : str
        ``"pendulum"``, ``"macha"`` or ``"tora"``.
    t : ndarray, shape (N,)
        Sample times [s], non-decreasing.
    x : ndarray, shape (N, n)
        States in the rig's order, SI units (unmeasured ones may be zero; the poses use only
        positions and angles).
    source : str
        Where it came from (file name or artifact key), for titles.
    meta : mapping
        The run's description (``Trajectory.meta`` / run-log meta: rig parameters, ...), used
        to draw the rig with the run's dimensions.
    """

    rig: str
    t: FloatArray
    x: FloatArray
    source: str = ""
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.rig not in STATE_NAMES:
            raise UnknownRig(self.rig, rig_names())
        t = np.asarray(self.t, dtype=float).reshape(-1)
        x = np.asarray(self.x, dtype=float)
        if x.ndim != 2 or x.shape[0] != t.shape[0] or x.shape[1] not in STATE_SIZES[self.rig]:
            sizes = " or ".join(str(n) for n in STATE_SIZES[self.rig])
            raise StateShapeError(
                "x", f"shape ({t.shape[0]}, {sizes}) to match t", str(np.shape(self.x))
            )
        if t.size == 0:
            raise StateShapeError("t", "at least one sample", "an empty time axis")
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
            raise StateShapeError("t", "finite, non-decreasing times", "unsorted or non-finite")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "x", x)

    @property
    def duration_s(self) -> float:
        """Length of the run [s]."""
        return float(self.t[-1] - self.t[0])


def infer_rig(names: tuple[str, ...] | list[str]) -> str | None:
    """The rig whose state (or output) names include all of ``names``' first four, or ``None``.

    Examples
    --------
    >>> infer_rig(("e", "e_dot", "theta", "theta_dot", "phi", "phi_dot"))
    'tora'
    >>> infer_rig(("alpha", "x", "x_dot"))
    'pendulum'
    """
    given = tuple(names)
    for rig, states in STATE_NAMES.items():
        if given[:4] == states:
            return rig
    for rig, states in STATE_NAMES.items():
        if given and set(given) <= set(states) and rig != "macha":
            return rig
    if given and set(given) <= set(STATE_NAMES["macha"]):
        return "macha"
    return None


def _names(obj: Any, attr: str) -> tuple[str, ...]:
    return tuple(getattr(obj, attr, None) or (obj.get(attr, ()) if isinstance(obj, dict) else ()))


def _field(obj: Any, attr: str) -> Any:
    if isinstance(obj, dict):
        return obj.get(attr)
    return getattr(obj, attr, None)


def states_from_outputs(rig: str, y: ArrayLike, output_names: tuple[str, ...]) -> FloatArray:
    """Place measured outputs into a state history (unmeasured states are zero).

    Parameters
    ----------
    rig : str
        The rig.
    y : array_like, shape (N, n_outputs)
        Measurements, SI.
    output_names : tuple of str
        Names of ``y``'s columns; each must be one of the rig's state names.

    Raises
    ------
    RunLogError
        If an output is not a state, or the rig's positions/angles are not all measured.
    """
    Y = np.asarray(y, dtype=float)
    states = STATE_NAMES[rig]
    unknown = [n for n in output_names if n not in states]
    if unknown:
        raise RunLogError("<outputs>", f"outputs {unknown} are not {rig} states {states}")
    needed = {"pendulum": ("alpha", "x"), "macha": ("x", "theta"), "tora": ("e", "theta")}[rig]
    missing = [n for n in needed if n not in output_names]
    if missing:
        raise RunLogError("<outputs>", f"cannot draw {rig}: {missing} not measured")
    X = np.zeros((Y.shape[0], len(states)))
    for j, name in enumerate(output_names):
        X[:, states.index(name)] = Y[:, j]
    return X


def as_run_record(run: Any, *, rig: str | None = None, source: str = "") -> RunRecord:
    """Reduce a trajectory or run log to a :class:`RunRecord`.

    Parameters
    ----------
    run : object
        Has ``t`` and ``x`` (with ``state_names``), or ``y`` with ``output_names``: a
        :class:`plants.Trajectory`, a :class:`hw_io.runlog.RunLog`, a dict with those keys, ...
    rig : str, optional
        The rig; otherwise read from ``run.rig`` / ``run.meta["rig"]`` or inferred from the
        state (or output) names.
    source : str
        Label for titles.

    Raises
    ------
    RunLogError
        If no drawable state history can be found.
    UnknownRig
        If the rig cannot be told.
    """
    label = source or str(_field(run, "path") or type(run).__name__)
    t = _field(run, "t")
    if t is None:
        raise RunLogError(label, "no time axis 't'")
    meta = _field(run, "meta") or {}
    state_names = _names(run, "state_names")
    output_names = _names(run, "output_names")
    name = rig or _field(run, "rig") or _field(run, "rig_name") or meta.get("rig")
    if not isinstance(name, str):
        name = infer_rig(state_names) or infer_rig(output_names)
    if name is None:
        raise UnknownRig(
            f"states {state_names or '?'} / outputs {output_names or '?'}", rig_names()
        )
    x = _field(run, "x")
    X = None if x is None else np.asarray(x, dtype=float)
    if X is not None and X.ndim == 2 and X.shape[1] in STATE_SIZES.get(name, ()):
        if state_names and state_names[:4] != STATE_NAMES[name]:
            raise RunLogError(label, f"state names {state_names} are not {name}'s")
    else:
        y = _field(run, "y")
        if y is None or not output_names:
            raise RunLogError(label, "neither a state history x nor named outputs y")
        X = states_from_outputs(name, y, output_names)
    meta_dict = dict(meta) if isinstance(meta, Mapping) else {}
    return RunRecord(rig=name, t=np.asarray(t, dtype=float), x=X, source=label, meta=meta_dict)


#: The first bytes of a ``.npz`` file (a zip archive), as :meth:`plants.Trajectory.save` writes.
_NPZ_MAGIC = b"PK\x03\x04"


def load_run(path: str | Path, *, rig: str | None = None) -> RunRecord:
    """Read a run log (:mod:`hw_io.runlog` format) or a saved :class:`plants.Trajectory`.

    Raises
    ------
    RunLogError
        If the file is neither, or holds nothing drawable.
    """
    p = Path(path)
    if not p.is_file():
        raise RunLogError(str(p), "no such file")
    with p.open("rb") as f:
        magic = f.read(8)
    if magic == b"FLRUNLOG":
        from hw_io.runlog import load_run_log

        return as_run_record(load_run_log(p), rig=rig, source=p.name)
    if not magic.startswith(_NPZ_MAGIC):
        # Without this, np.load takes any other bytes for a pickle and blames allow_pickle.
        raise RunLogError(
            str(p),
            "not a run log or a saved Trajectory: expected a binary run log starting with "
            "b'FLRUNLOG' (hw_io.runlog) or a NumPy .npz archive (plants.Trajectory.save); "
            f"the file starts with {magic!r}",
        )
    try:
        from plants import Trajectory  # type: ignore[attr-defined]
    except ImportError as exc:
        raise RunLogError(str(p), "not a run log, and plants.Trajectory is unavailable") from exc
    try:
        trajectory = Trajectory.load(p)
    except Exception as exc:  # any reader failure means "not a trajectory file"
        raise RunLogError(str(p), f"neither a run log nor a saved Trajectory: {exc}") from exc
    return as_run_record(trajectory, rig=rig, source=p.name)


@dataclass(frozen=True)
class ReplayAnimation:
    """A meshcat animation of a run, with its sampling.

    Attributes
    ----------
    animation : meshcat.animation.Animation
    fps : float
        Frames per second of the clip.
    frames : int
        Number of frames.
    t0_s : float
        Run time of frame 0 [s].
    """

    animation: Any
    fps: float
    frames: int
    t0_s: float


def resample(record: RunRecord, fps: float, max_frames: int) -> tuple[FloatArray, FloatArray]:
    """States of ``record`` at uniform frame times ``t0 + k / fps`` (linear interpolation).

    The frame rate is lowered when the run would need more than ``max_frames`` frames.

    Returns
    -------
    times : ndarray, shape (K,)
    states : ndarray, shape (K, n)
    """
    rate = check_positive("fps", fps)
    if int(max_frames) < 2:
        raise BadArgument("max_frames", "an integer >= 2", max_frames)
    duration = record.duration_s
    n = math.floor(duration * rate + 1e-9) + 1
    if n > max_frames:
        rate = (max_frames - 1) / duration
        n = int(max_frames)
    times = record.t[0] + np.arange(n) / rate
    states = np.column_stack([np.interp(times, record.t, col) for col in record.x.T])
    return times, states


def build_animation(
    scene: Any, record: RunRecord, *, fps: float = 30.0, max_frames: int = 3600
) -> ReplayAnimation:
    """Turn ``record`` into a meshcat animation of ``scene``'s bodies.

    Parameters
    ----------
    scene : viz.scenes.RigScene
        The drawn rig (same rig as ``record``).
    record : RunRecord
        The run.
    fps : float
        Frame rate [1/s]; lowered if the run needs more than ``max_frames`` frames.
    max_frames : int
        Upper bound on the frames (the page carries every frame).
    """
    from meshcat.animation import Animation, AnimationClip, AnimationTrack
    from meshcat.path import Path as MeshcatPath

    if scene.rig != record.rig:
        raise BadArgument("record", f"a {scene.rig} run", record.rig)
    times, states = resample(record, fps, max_frames)
    rate = 1.0 / (times[1] - times[0]) if times.size > 1 else float(fps)
    poses = body_poses(record.rig, states, scene.geometry)
    stretched = STRETCHED_BODIES[record.rig]
    animation = Animation(default_framerate=rate)
    frames = list(range(times.size))
    # Tracks are built whole (one list per property) rather than frame by frame through
    # meshcat's AnimationFrameVisualizer: the same keyframes, 11-26x faster (frictionlab bench replay).
    for body in scene.bodies:
        position, rotation, scale = split_scale(poses[body])
        tracks = {
            "position": AnimationTrack("position", "vector3", frames, position.tolist()),
            "quaternion": AnimationTrack(
                "quaternion", "quaternion", frames, quaternions_xyzw(rotation).tolist()
            ),
        }
        if body in stretched:
            tracks["scale"] = AnimationTrack("scale", "vector3", frames, scale.tolist())
        path = MeshcatPath(("meshcat",)).append(scene.body_path(body))
        animation.clips[path] = AnimationClip(tracks=tracks, fps=rate)
    return ReplayAnimation(animation=animation, fps=rate, frames=int(times.size), t0_s=times[0])


def quaternions_xyzw(R: ArrayLike) -> FloatArray:
    """Unit quaternions ``(x, y, z, w)`` (three.js order) of rotation matrices.

    Parameters
    ----------
    R : array_like, shape (N, 3, 3)
        Rotation matrices.

    Returns
    -------
    ndarray, shape (N, 4)
        With ``w >= 0``. Uses the largest of ``1 + trace`` and ``1 ± 2 R_ii − trace`` as pivot
        (Shepperd's method), so it is accurate near 180° turns too.
    """
    M = np.asarray(R, dtype=float).reshape(-1, 3, 3)
    trace = np.trace(M, axis1=1, axis2=2)
    diag = np.diagonal(M, axis1=1, axis2=2)
    # Candidates 4w², 4x², 4y², 4z²; pick the largest per matrix.
    cand = np.column_stack([1 + trace, 1 + 2 * diag - trace[:, None]])
    pick = np.argmax(cand, axis=1)
    q = np.empty((M.shape[0], 4))  # w, x, y, z
    r = np.sqrt(np.maximum(cand[np.arange(M.shape[0]), pick], 1e-300))
    m = M
    for i, (w, x, y, z) in enumerate(
        (
            (
                r,
                (m[:, 2, 1] - m[:, 1, 2]) / r,
                (m[:, 0, 2] - m[:, 2, 0]) / r,
                (m[:, 1, 0] - m[:, 0, 1]) / r,
            ),
            (
                (m[:, 2, 1] - m[:, 1, 2]) / r,
                r,
                (m[:, 0, 1] + m[:, 1, 0]) / r,
                (m[:, 0, 2] + m[:, 2, 0]) / r,
            ),
            (
                (m[:, 0, 2] - m[:, 2, 0]) / r,
                (m[:, 0, 1] + m[:, 1, 0]) / r,
                r,
                (m[:, 1, 2] + m[:, 2, 1]) / r,
            ),
            (
                (m[:, 1, 0] - m[:, 0, 1]) / r,
                (m[:, 0, 2] + m[:, 2, 0]) / r,
                (m[:, 1, 2] + m[:, 2, 1]) / r,
                r,
            ),
        )
    ):
        sel = pick == i
        q[sel] = 0.5 * np.column_stack([w, x, y, z])[sel]
    q *= np.where(q[:, :1] < 0, -1.0, 1.0)
    return q[:, [1, 2, 3, 0]]


def _record(run: Any) -> RunRecord:
    """``run`` itself if it is a :class:`RunRecord`, else :func:`as_run_record` of it."""
    if isinstance(run, RunRecord):
        return run
    if _field(run, "t") is None:
        raise TypeError(
            "record: expected a viz.RunRecord, a plants.Trajectory, a hw_io run log or a dict "
            f"with 't' and 'x' (or 'y'); got {type(run).__name__}"
        )
    return as_run_record(run)


def replay(
    vis: Any,
    record: RunRecord | Any,
    *,
    geometry: RigGeometry | None = None,
    fps: float = 30.0,
    max_frames: int = 3600,
    repetitions: int = 1,
    play: bool = True,
) -> ReplayAnimation:
    """Draw the rig of ``record`` in ``vis`` at its first state and load the animation.

    Works on a live server's visualizer and on :func:`viz.offline.offline_visualizer`. The rig
    is drawn with ``geometry``, or else with the dimensions of the rig :mod:`plants` builds
    (with the run's ``meta["params"]`` applied). ``record`` may be a :class:`RunRecord` or
    anything :func:`as_run_record` converts (a :class:`plants.Trajectory`, a run log).

    Raises
    ------
    TypeError
        If ``record`` has no time axis ``t`` (not a run of any kind).
    """
    from viz.scenes import build_scene, draw_state

    record = _record(record)

    g = geometry if geometry is not None else plant_geometry(record.rig, record.meta)
    scene = build_scene(vis, record.rig, g)
    draw_state(vis, scene, record.x[0])
    anim = build_animation(scene, record, fps=fps, max_frames=max_frames)
    vis.set_animation(anim.animation, play=play, repetitions=int(repetitions))
    logger.info(
        "replay of %s: %d frames at %.1f fps (%.2f s of run)",
        record.source or record.rig,
        anim.frames,
        anim.fps,
        record.duration_s,
    )
    return anim


def export_replay_html(
    record: RunRecord | Any,
    path: str | Path,
    *,
    geometry: RigGeometry | None = None,
    fps: float = 30.0,
    max_frames: int = 3600,
    title: str | None = None,
) -> Path:
    """Write a self-contained HTML replay of ``record`` (no server, no network needed).

    ``record`` is a :class:`RunRecord` or anything :func:`as_run_record` converts (a
    :class:`plants.Trajectory`, a run log). The folder of ``path`` must exist.

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    TypeError
        If ``record`` is not a run (see :func:`replay`).
    FileNotFoundError
        If the folder of ``path`` does not exist (checked before the animation is built).
    """
    from viz.offline import check_html_path, offline_visualizer, write_static_html

    check_html_path(path)
    record = _record(record)
    vis = offline_visualizer(title or f"{record.rig} replay: {record.source}")
    replay(vis, record, geometry=geometry, fps=fps, max_frames=max_frames, repetitions=1000)
    return write_static_html(vis, path)
