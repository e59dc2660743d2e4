"""viz: meshcat 3-D views of the rigs (live and replayed) and matplotlib figures.

meshcat, ZeroMQ and matplotlib are imported inside the functions that need them, so importing
this package costs only numpy.

- :mod:`viz.geometry`: drawing dimensions of each rig (from :mod:`plants` where available).
- :mod:`viz.poses`: pure state-to-pose maps (``cart_to_world``, ...).
- :mod:`viz.scenes`: the meshcat parts and colours of each rig; drawing a state.
- :mod:`viz.server`: a meshcat server owned by pid and a client window with timeouts.
- :mod:`viz.offline`: a serverless window that writes self-contained static HTML.
- :mod:`viz.live`: the live view, fed at a display rate from a worker thread.
- :mod:`viz.follow`: a run log followed while a rig run writes it, shown in a live view.
- :mod:`viz.replay`: any run (trajectory or rig log) as a meshcat animation / static page.
- :mod:`viz.figures`: matplotlib (Agg) figures: responses, limit cycles, singular values,
  solve-time histograms, the papers' comparisons.

In a browser tab: start a :class:`MeshcatServer` (or a :class:`LiveView`, which starts one) and
open its ``web_url``. In Jupyter, the same objects work; end a cell with ``vis.jupyter_cell()``
(``vis = server.visualizer()``) or ``view.jupyter_cell()`` to embed the viewer, or with
``IPython.display.HTML(vis.static_html())`` for a snapshot that needs no server. A recorded run
becomes a page of its own with :func:`export_replay_html` (``frictionlab view LOG --html OUT``).
"""

from viz.errors import (
    BadArgument,
    MeshcatServerError,
    MeshcatTimeout,
    RunLogError,
    StateShapeError,
    UnknownRig,
    VizError,
)
from viz.figures import (
    comparison_figure,
    disturbance_response_figure,
    limit_cycle_figure,
    singular_value_figure,
    solve_time_histogram,
    step_response_figure,
    time_response_figure,
    trajectory_comparison_figure,
)
from viz.follow import FollowResult, FollowStatus, RunLogTail, follow_run_log
from viz.geometry import (
    MachaGeometry,
    PendulumGeometry,
    ToraGeometry,
    default_geometry,
    geometry_for,
    plant_geometry,
    rig_names,
)
from viz.live import LiveView, LiveViewStats, LiveViewStatus
from viz.offline import OfflineWindow, offline_visualizer, write_static_html
from viz.poses import body_poses, macha_poses, pendulum_poses, tora_poses
from viz.replay import (
    RunRecord,
    as_run_record,
    build_animation,
    export_replay_html,
    load_run,
    replay,
)
from viz.scenes import PART_COLOURS, RigScene, build_scene, draw_state, scene_parts
from viz.server import MeshcatServer, ZmqWindow

__all__ = [
    "PART_COLOURS",
    "BadArgument",
    "FollowResult",
    "FollowStatus",
    "LiveView",
    "LiveViewStats",
    "LiveViewStatus",
    "MachaGeometry",
    "MeshcatServer",
    "MeshcatServerError",
    "MeshcatTimeout",
    "OfflineWindow",
    "PendulumGeometry",
    "RigScene",
    "RunLogError",
    "RunLogTail",
    "RunRecord",
    "StateShapeError",
    "ToraGeometry",
    "UnknownRig",
    "VizError",
    "ZmqWindow",
    "as_run_record",
    "body_poses",
    "build_animation",
    "build_scene",
    "comparison_figure",
    "default_geometry",
    "disturbance_response_figure",
    "draw_state",
    "export_replay_html",
    "follow_run_log",
    "geometry_for",
    "limit_cycle_figure",
    "load_run",
    "macha_poses",
    "offline_visualizer",
    "pendulum_poses",
    "plant_geometry",
    "replay",
    "rig_names",
    "scene_parts",
    "singular_value_figure",
    "solve_time_histogram",
    "step_response_figure",
    "time_response_figure",
    "tora_poses",
    "trajectory_comparison_figure",
    "write_static_html",
]
