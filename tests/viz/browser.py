"""Headless Chromium screenshots for the browser tests, and where a scene point lands on screen.

Every browser started here gets a fresh profile directory, flags that keep it off the network
(no background networking, component updates, sync or QUIC), a hard timeout, and is killed by
its pid in a ``finally`` block.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import tempfile
from pathlib import Path

import numpy as np

#: Flags the brief and CI use; WebGL falls back to SwiftShader (software) without a GPU.
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--hide-scrollbars",
    # No host but the local meshcat server resolves: a page needing a CDN would fail the checks.
    "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1",
)

#: meshcat's default camera (``viewer/src/index.js``): vertical field of view [deg].
MESHCAT_FOV_DEG = 75.0


def find_chromium() -> str | None:
    """Path of a Chromium binary, or ``None``."""
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(
    url: str,
    out: Path,
    *,
    size: tuple[int, int] = (640, 480),
    virtual_time_ms: int = 4000,
    timeout_s: float = 60.0,
) -> np.ndarray:
    """Load ``url`` in headless Chromium, save a PNG to ``out`` and return it as RGB floats.

    Returns
    -------
    ndarray, shape (height, width, 3)
        Pixel colours in [0, 1].
    """
    import matplotlib.image

    binary = find_chromium()
    assert binary is not None, "callers skip when Chromium is missing"
    profile = tempfile.mkdtemp(prefix="frictionlab-chromium-")
    cmd = [
        binary,
        *CHROMIUM_FLAGS,
        f"--user-data-dir={profile}",
        f"--window-size={size[0]},{size[1]}",
        f"--virtual-time-budget={virtual_time_ms}",
        f"--screenshot={out}",
        url,
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
    )
    try:
        _, err = proc.communicate(timeout=timeout_s)
    finally:
        if proc.poll() is None:
            # Chromium forks helpers into its own session: end that group (ours alone).
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)
        shutil.rmtree(profile, ignore_errors=True)
    assert out.exists(), f"chromium wrote no screenshot (exit {proc.returncode}): {err[-800:]!r}"
    image = matplotlib.image.imread(out)
    return np.asarray(image[:, :, :3], dtype=float)


def project(
    points_world: np.ndarray, camera_world: np.ndarray, size: tuple[int, int]
) -> np.ndarray:
    """Pixel coordinates ``(column, row)`` of world points seen by meshcat's default camera.

    The camera sits at ``camera_world`` looking at the viewer origin with world z up (three.js
    ``lookAt`` with the camera's up mapped to z by meshcat's ``rotated`` frame), a vertical field
    of view of 75° and the aspect ratio of the window.
    """
    forward = -camera_world / np.linalg.norm(camera_world)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = np.atleast_2d(points_world) - camera_world
    depth = rel @ forward
    f = 1.0 / np.tan(np.deg2rad(MESHCAT_FOV_DEG) / 2.0)
    width, height = size
    ndc_x = f * (rel @ right) / depth / (width / height)
    ndc_y = f * (rel @ up) / depth
    return np.column_stack([(ndc_x + 1.0) * width / 2.0, (1.0 - ndc_y) * height / 2.0])


def chromaticity(rgb: np.ndarray) -> np.ndarray:
    """``rgb / (r + g + b)``: the colour without its brightness (shading scales brightness)."""
    total = rgb.sum(axis=-1, keepdims=True)
    return rgb / np.maximum(total, 1e-9)


def colour_fraction(image: np.ndarray, centre: np.ndarray, colour: int, half: int) -> float:
    """Fraction of the pixels in a ``(2·half+1)²`` window at ``centre`` shaded like ``colour``.

    A pixel matches when its chromaticity is within 0.035 of the colour's and it is not much
    darker than a third of it (Lambert shading under meshcat's lights keeps the chromaticity).
    """
    target = np.array([(colour >> 16) & 255, (colour >> 8) & 255, colour & 255]) / 255.0
    col, row = np.round(centre).astype(int)
    h, w = image.shape[:2]
    window = image[
        max(row - half, 0) : min(row + half + 1, h), max(col - half, 0) : min(col + half + 1, w)
    ]
    if window.size == 0:
        return 0.0
    close = np.linalg.norm(chromaticity(window) - chromaticity(target), axis=-1) < 0.035
    bright = window.sum(axis=-1) > 0.33 * target.sum()
    return float(np.mean(close & bright))
