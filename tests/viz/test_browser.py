"""The scenes really render: headless Chromium screenshots of the static HTML and the live page.

For each rig the expected screen position of every part is computed from its world pose and
meshcat's default camera (:func:`tests.viz.browser.project`), and the screenshot must show the
part's documented colour there. Skips (with the reason) when Chromium is not installed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.viz.browser import colour_fraction, find_chromium, project, screenshot
from viz.offline import offline_visualizer, write_static_html
from viz.replay import RunRecord, export_replay_html
from viz.scenes import RigScene, build_scene, camera_placement, draw_state, part_world_transforms

pytestmark = [
    pytest.mark.browser,
    pytest.mark.filterwarnings("ignore:zmq.eventloop.ioloop is deprecated"),
]

SIZE = (640, 480)
#: A state per rig where every part is in view and none hides another's centre.
STATES = {
    "pendulum": [0.25, 0.0, 0.15, 0.0],
    "macha": [0.6, 0.15, 0.0, 0.0],
    "tora": [0.05, 0.0, 0.9, 0.0],
}
#: Parts too small to hit reliably at this resolution (MACHA's pivot pin is 3.6 cm wide and
#: black, i.e. neutral like the pedestal behind it).
SMALL_PARTS = {("macha", "pivot")}


@pytest.fixture(scope="module")
def chromium() -> str:
    path = find_chromium()
    if path is None:
        pytest.skip(
            "Chromium not installed (Debian: apt-get install chromium); browser tests need it"
        )
    return path


def _expected_centres(scene: RigScene, x: list[float]) -> list[tuple[str, int, np.ndarray]]:
    target, offset = camera_placement(scene.rig, scene.geometry)
    shift = np.asarray(target)
    centres = []
    for part, T in zip(scene.parts, part_world_transforms(scene, x), strict=True):
        if (scene.rig, part.name) in SMALL_PARTS:
            continue
        centre = T[:3, 3] - shift
        pixel = project(centre, np.asarray(offset), SIZE)[0]
        centres.append((part.name, part.colour, pixel))
    return centres


def _assert_rig_visible(image: np.ndarray, scene: RigScene, x: list[float]) -> None:
    assert image.std() > 0.05, "blank screenshot"
    missing = []
    for name, colour, pixel in _expected_centres(scene, x):
        fraction = colour_fraction(image, pixel, colour, half=6)
        if fraction < 0.15:
            missing.append(f"{name} (0x{colour:06x}) at pixel {np.round(pixel)}: {fraction:.2f}")
    assert not missing, "parts not where expected: " + "; ".join(missing)
    # Negative control: the same colour test finds none of the parts in the empty sky.
    sky = np.array([30.0, 60.0])
    for name, colour, _ in _expected_centres(scene, x):
        assert colour_fraction(image, sky, colour, half=20) < 0.01, f"{name} colour in the sky"


@pytest.mark.parametrize("rig", sorted(STATES))
def test_static_html_shows_each_part_in_its_colour_where_it_should_be(
    chromium: str, rig: str, tmp_path: Path
) -> None:
    vis = offline_visualizer(rig)
    scene = build_scene(vis, rig)
    draw_state(vis, scene, STATES[rig])
    page = write_static_html(vis, tmp_path / f"{rig}.html")
    image = screenshot(page.as_uri(), tmp_path / f"{rig}.png", size=SIZE)
    _assert_rig_visible(image, scene, STATES[rig])


def test_live_server_page_shows_the_scene(
    chromium: str, meshcat_server: Any, tmp_path: Path
) -> None:
    vis = meshcat_server.visualizer()
    vis.delete()
    scene = build_scene(vis, "pendulum")
    draw_state(vis, scene, STATES["pendulum"])
    # The scene comes over a websocket in real time: give the page more (virtual) time.
    image = screenshot(
        meshcat_server.web_url, tmp_path / "live.png", size=SIZE, virtual_time_ms=6000
    )
    vis.window.close()
    _assert_rig_visible(image, scene, STATES["pendulum"])


def test_replay_page_renders_the_rig(chromium: str, tmp_path: Path) -> None:
    # Constant state: whatever time the headless clock reaches, the pose is known.
    t = np.linspace(0.0, 3.0, 31)
    x = np.tile(STATES["macha"], (t.size, 1))
    page = export_replay_html(RunRecord("macha", t, x, "constant"), tmp_path / "replay.html")
    image = screenshot(page.as_uri(), tmp_path / "replay.png", size=SIZE)
    scene = build_scene(offline_visualizer(), "macha")
    _assert_rig_visible(image, scene, STATES["macha"])


def _centroid_column(image: np.ndarray, colour: int) -> float:
    """Mean column of the pixels shaded like ``colour`` (NaN if none)."""
    from tests.viz.browser import chromaticity

    target = np.array([(colour >> 16) & 255, (colour >> 8) & 255, colour & 255]) / 255.0
    close = np.linalg.norm(chromaticity(image) - chromaticity(target), axis=-1) < 0.035
    mask = close & (image.sum(axis=-1) > 0.33 * target.sum())
    # The bottom of the sky gradient is saturated blue too: look only at the rig's band.
    _, cols = np.nonzero(mask[: int(0.75 * mask.shape[0])])
    return float(cols.mean()) if cols.size else float("nan")


def test_replay_animation_plays_in_the_browser(chromium: str, tmp_path: Path) -> None:
    from viz.scenes import PART_COLOURS

    # The MACHA cart rolls from 0.2 m to 2.2 m along the level beam over 10 s.
    t = np.linspace(0.0, 10.0, 101)
    x = np.column_stack([0.2 + 0.2 * t, 0 * t, 0 * t, 0 * t])
    page = export_replay_html(RunRecord("macha", t, x, "rolling"), tmp_path / "roll.html")
    early = screenshot(page.as_uri(), tmp_path / "early.png", size=SIZE, virtual_time_ms=1000)
    late = screenshot(page.as_uri(), tmp_path / "late.png", size=SIZE, virtual_time_ms=6000)
    blue = PART_COLOURS["macha"]["cart"]
    moved = _centroid_column(late, blue) - _centroid_column(early, blue)
    # 5 s of animation = 1 m of beam; on screen that is well over 50 pixels to the right.
    assert moved > 50, f"cart moved {moved:.0f} px between the two screenshots"
