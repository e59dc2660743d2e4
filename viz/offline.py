"""A serverless meshcat window that records the scene and writes self-contained static HTML.

``meshcat.Visualizer(window=...)`` accepts any object with meshcat's window interface; this one
keeps the scene tree in memory exactly as ``meshcat-server`` does (``set_object`` replaces a
node's object and clears its properties, ``set_transform`` replaces its transform,
``set_animation`` is stored once for the whole scene) and turns it into one HTML file holding
meshcat's viewer JavaScript and the scene's msgpack commands. The file needs no server and no
network: open it from disk, attach it to an e-mail, or embed it in the report.

Examples
--------
>>> from viz.scenes import build_scene
>>> vis = offline_visualizer()
>>> _ = build_scene(vis, "tora")
>>> html = vis.static_html()
>>> html.startswith("<!DOCTYPE html>") and "http://" not in html.split("<script>")[0]
True
"""

from __future__ import annotations

import base64
import html as html_escape
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from viz.errors import MeshcatServerError


@dataclass
class _Node:
    object: bytes | None = None
    transform: bytes | None = None
    properties: list[bytes] = field(default_factory=list)
    animation: bytes | None = None
    children: dict[str, _Node] = field(default_factory=dict)

    def find(self, path: list[str]) -> _Node:
        node = self
        for name in path:
            node = node.children.setdefault(name, _Node())
        return node

    def walk(self) -> list[_Node]:
        nodes = [self]
        for child in self.children.values():
            nodes.extend(child.walk())
        return nodes


def viewer_javascript() -> str:
    """Return meshcat's bundled viewer (``viewer/dist/main.min.js``) as text.

    Raises
    ------
    MeshcatServerError
        If the installed meshcat package does not ship the viewer bundle.
    """
    try:
        bundle = resources.files("meshcat") / "viewer" / "dist" / "main.min.js"
        return bundle.read_text(encoding="utf-8")
    except (FileNotFoundError, ModuleNotFoundError) as exc:
        raise MeshcatServerError(f"meshcat's viewer bundle is missing: {exc}") from exc


def _command_script(payloads: list[bytes]) -> str:
    # Decoded synchronously (no fetch of data: URLs), so commands apply in order on any origin.
    calls = "\n".join(f'run("{base64.b64encode(p).decode("ascii")}");' for p in payloads)
    return (
        "function run(b64) {\n"
        "  const s = atob(b64); const a = new Uint8Array(s.length);\n"
        "  for (let i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);\n"
        "  viewer.handle_command_bytearray(a);\n"
        "}\n" + calls
    )


def static_page(payloads: list[bytes], *, title: str = "frictionlab") -> str:
    """Return a self-contained HTML page that replays the meshcat command ``payloads``.

    Parameters
    ----------
    payloads : list of bytes
        msgpack-encoded meshcat commands, in the order to apply them.
    title : str
        The page title.
    """
    return (
        '<!DOCTYPE html>\n<html>\n<head><meta charset="utf-8">'
        f"<title>{html_escape.escape(title)}</title>\n"
        "<style>body { margin: 0; } #meshcat-pane { width: 100vw; height: 100vh; "
        'overflow: hidden; }</style>\n</head>\n<body>\n<div id="meshcat-pane"></div>\n'
        f"<script>\n{viewer_javascript()}\n</script>\n"
        "<script>\n"
        'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n'
        f"{_command_script(payloads)}\n</script>\n</body>\n</html>\n"
    )


class OfflineWindow:
    """meshcat window interface backed by an in-memory scene tree (no server, no sockets).

    Parameters
    ----------
    title : str
        Title of the exported HTML page.
    """

    web_url = ""

    def __init__(self, title: str = "frictionlab") -> None:
        self.title = title
        self._tree = _Node()
        self.n_commands = 0

    def send(self, command: Any) -> None:
        """Record one meshcat command.

        Parameters
        ----------
        command : meshcat.commands.SetObject, SetTransform, SetProperty, SetAnimation or Delete
            As ``meshcat.Visualizer`` builds them; stored msgpack-encoded, as the server does.

        Raises
        ------
        MeshcatServerError
            For a command kind a static page cannot hold (e.g. ``capture_image``).
        """
        import umsgpack

        data = command.lower()
        payload = umsgpack.packb(data)
        kind = data["type"]
        path = [p for p in data.get("path", "").split("/") if p]
        self.n_commands += 1
        if kind == "set_animation":
            self._tree.animation = payload
            return
        if kind == "delete":
            if not path:
                self._tree = _Node()
                return
            self._tree.find(path[:-1]).children.pop(path[-1], None)
            return
        node = self._tree.find(path)
        if kind == "set_object":
            node.object, node.properties = payload, []
        elif kind == "set_transform":
            node.transform = payload
        elif kind == "set_property":
            node.properties.append(payload)
        else:
            raise MeshcatServerError(f"offline window cannot record a {kind!r} command")

    def scene_payloads(self) -> list[bytes]:
        """The commands that rebuild the current scene, parents before children.

        The animation goes last so that every node it drives already exists.
        """
        payloads: list[bytes] = []
        for node in self._tree.walk():
            if node.object is not None:
                payloads.append(node.object)
            payloads.extend(node.properties)
            if node.transform is not None:
                payloads.append(node.transform)
        if self._tree.animation is not None:
            payloads.append(self._tree.animation)
        return payloads

    def get_scene(self) -> str:
        """Return the scene as a self-contained HTML page (what ``Visualizer.static_html`` asks)."""
        return static_page(self.scene_payloads(), title=self.title)

    def close(self) -> None:
        """Nothing to release; present for the window interface."""


def offline_visualizer(title: str = "frictionlab") -> Any:
    """Return a ``meshcat.Visualizer`` drawing into a fresh :class:`OfflineWindow`."""
    import meshcat

    return meshcat.Visualizer(window=OfflineWindow(title))


def check_html_path(path: str | Path) -> Path:
    """Return ``path`` as a Path; raise ``FileNotFoundError`` if its folder does not exist.

    Missing folders are not created: a mistyped folder is an error, as everywhere in the CLI.
    """
    out = Path(path)
    if not out.parent.is_dir():
        raise FileNotFoundError(
            f"path: expected an HTML file in an existing folder; got {str(out)!r} "
            f"(folder {str(out.parent)!r} does not exist)"
        )
    return out


def write_static_html(vis: Any, path: str | Path) -> Path:
    """Write ``vis.static_html()`` to ``path`` (UTF-8) and return the path.

    Raises
    ------
    FileNotFoundError
        If the folder of ``path`` does not exist (it is not created).
    """
    out = check_html_path(path)
    out.write_text(vis.static_html(), encoding="utf-8")
    return out
