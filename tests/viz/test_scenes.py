"""meshcat scenes and the serverless static-HTML window.

The scene commands are decoded back from msgpack and checked: the documented colours, the
parts' world positions, and that our static page carries exactly the commands meshcat's own
server puts in its ``static_html()`` for the same scene.
"""

from __future__ import annotations

import base64
import re
from typing import Any

import meshcat
import numpy as np
import pytest
import umsgpack

import viz.scenes
from viz.errors import UnknownRig
from viz.geometry import MachaGeometry, PendulumGeometry, geometry_for
from viz.offline import OfflineWindow, offline_visualizer
from viz.scenes import (
    PART_COLOURS,
    build_scene,
    draw_state,
    part_world_transforms,
    scene_parts,
)

RIGS = ("pendulum", "macha", "tora")


def _decode(window: OfflineWindow) -> list[dict[str, Any]]:
    return [umsgpack.unpackb(p) for p in window.scene_payloads()]


@pytest.mark.parametrize("rig", RIGS)
def test_every_part_has_its_documented_colour(rig: str) -> None:
    parts = scene_parts(rig)
    assert {p.name for p in parts} == set(PART_COLOURS[rig])
    doc = viz.scenes.__doc__ or ""
    for part in parts:
        assert part.colour == PART_COLOURS[rig][part.name]
        assert f"0x{part.colour:06x}" in doc, f"{rig}.{part.name} colour not documented"


def test_hues_of_moving_parts_are_distinct() -> None:
    for rig in RIGS:
        colours = [c for name, c in PART_COLOURS[rig].items() if name not in ("rails", "wall")]
        assert len(set(colours)) == len(colours), rig


def test_pendulum_rod_visual_ends_at_the_tip() -> None:
    scene = build_scene(offline_visualizer(), "pendulum")
    alpha, cart_x = -0.2, 0.1
    worlds = part_world_transforms(scene, [alpha, 0.0, cart_x, 0.0])
    rod_index = next(
        i for i, p in enumerate(scene.parts) if p.name == "rod" and p.kind == "cylinder"
    )
    height = scene.parts[rod_index].size_m[0]
    # A three.js cylinder spans local y in [-h/2, h/2].
    tip = worlds[rod_index] @ np.array([0.0, 0.5 * height, 0.0, 1.0])
    g = scene.geometry
    assert isinstance(g, PendulumGeometry)
    expected = [
        cart_x + g.rod_length_m * np.sin(alpha),
        0.0,
        g.pivot_height_m + g.rod_length_m * np.cos(alpha),
    ]
    np.testing.assert_allclose(tip[:3], expected, atol=1e-12)


def test_macha_beam_spans_from_the_pivot_to_its_length() -> None:
    scene = build_scene(offline_visualizer(), "macha")
    g = scene.geometry
    assert isinstance(g, MachaGeometry)
    i = next(i for i, p in enumerate(scene.parts) if p.name == "beam")
    T = part_world_transforms(scene, [0.5, 0.0, 0.0, 0.0])[i]
    half = 0.5 * scene.parts[i].size_m[0]
    ends = [T @ [-half, 0, 0, 1.0], T @ [half, 0, 0, 1.0]]
    assert ends[0][0] == pytest.approx(g.beam_start_m, abs=1e-12)
    assert ends[1][0] == pytest.approx(g.beam_start_m + 2.20, abs=1e-12)


def test_scene_commands_carry_colours_and_poses() -> None:
    vis = offline_visualizer()
    scene = build_scene(vis, "tora")
    x = [0.03, 0.0, 0.4, 0.0]
    draw_state(vis, scene, x)
    commands = _decode(vis.window)
    objects = [c for c in commands if c["type"] == "set_object"]
    colours = {
        c["path"].split("/")[-1].rsplit("_", 1)[0]: c["object"]["materials"][0]["color"]
        for c in objects
    }
    assert colours == PART_COLOURS["tora"]
    cart = next(
        c
        for c in commands
        if c["type"] == "set_transform" and c["path"] == "/meshcat/frictionlab/tora/cart"
    )
    # meshcat sends matrices column-major.
    matrix = np.array(cart["matrix"]).reshape(4, 4).T
    np.testing.assert_allclose(matrix[:3, 3], [0.03, 0.0, scene.geometry.cart_height_m])


def test_geometry_follows_the_plant_object() -> None:
    class Geometry:
        track_half_length_m = 0.4
        rod_length_m = 0.6
        cart_size_m = (0.2, 0.1, 0.05)

    class Plant:
        geometry = Geometry()

    g = geometry_for("pendulum", Plant())
    assert isinstance(g, PendulumGeometry)
    assert (g.rod_length_m, g.rail_length_m, g.cart_size_m) == (0.6, 1.0, (0.2, 0.1, 0.05))


def test_unknown_rig_is_refused() -> None:
    with pytest.raises(UnknownRig, match="expected one of macha, pendulum, tora; got 'cartpole'"):
        scene_parts("cartpole")


def test_static_page_is_self_contained() -> None:
    vis = offline_visualizer("pendulum replay")
    build_scene(vis, "pendulum")
    html = vis.static_html()
    assert "<title>pendulum replay</title>" in html
    assert "MeshCat.Viewer" in html and len(html) > 500_000  # the viewer bundle is inline
    # Nothing is loaded from elsewhere: no src/href attributes, no fetches, no URLs but the
    # XHTML namespace string inside three.js.
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)=", html)
    urls = set(re.findall(r"https?://[^\s\"'<>)]+", html))
    assert urls <= {"http://www.w3.org/1999/xhtml"}, urls
    assert "fetch(" not in html.split("new MeshCat.Viewer")[1]


def test_offline_page_holds_the_same_commands_as_meshcats_server(meshcat_server: Any) -> None:
    from meshcat.commands import Delete
    from meshcat.path import Path as MeshcatPath

    offline = OfflineWindow()
    live = meshcat_server.window()
    live.send(Delete(MeshcatPath()))  # the session's server may hold other tests' scenes

    class Tee:
        web_url = live.web_url

        def send(self, command: Any) -> None:
            offline.send(command)
            live.send(command)

    vis = meshcat.Visualizer(window=Tee())
    scene = build_scene(vis, "macha")
    draw_state(vis, scene, [1.0, 0.2, 0.0, 0.0])
    vis["frictionlab/macha/drive_rod"].delete()
    server_html = live.get_scene()
    live.close()
    # The server embeds each command as fetch("data:application/octet-binary;base64,...").
    server_cmds = re.findall(r"base64,([A-Za-z0-9+/=]+)\"", server_html)
    ours = [base64.b64encode(p).decode() for p in offline.scene_payloads()]
    assert sorted(server_cmds) == sorted(ours)
    assert not any(
        "drive_rod" in umsgpack.unpackb(base64.b64decode(c)).get("path", "") for c in ours
    )
