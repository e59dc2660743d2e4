"""The report on a real reproduction (quick mode): what ``frictionlab reproduce all`` relies on.

Uses the first of the real reproductions that is installed, preferring the cheapest; skips
with the reason if none is.
"""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest

from frictionlab.report import REPRODUCTIONS, OutcomeStatus, write_report
from viz.replay import STATE_NAMES

pytestmark = [pytest.mark.slow, pytest.mark.filterwarnings("ignore::UserWarning")]

#: Cheapest first: quick runs measured at 17:02 on the shared 2-core machine took tora 7.2 s,
#: pendulum 8.0 s, macha 14.8 s, mpc 16.8 s.
PREFERENCE = ("tora", "pendulum", "macha", "mpc")


def _installed() -> list[str]:
    names = {r.name: r for r in REPRODUCTIONS}
    return [n for n in PREFERENCE if n in names and importlib.util.find_spec(names[n].module)]


def test_report_of_a_real_quick_reproduction(tmp_path: Path) -> None:
    installed = _installed()
    if not installed:
        pytest.skip("no real reproduction module is installed yet")
    chosen = next(r for r in REPRODUCTIONS if r.name == installed[0])
    summary = write_report(tmp_path, reproductions=[chosen], quick=True, replay_fps=10.0)
    outcome = summary.outcomes[0]
    assert outcome.status is OutcomeStatus.OK, outcome.traceback
    rows = outcome.result["comparison"]
    assert rows and all(
        {"quantity", "paper", "ours", "unit", "holds", "note"} <= set(r) for r in rows
    )
    page = summary.index_html.read_text()
    for row in rows:
        assert row["quantity"].replace("&", "&amp;") in page
    # Every simulated trajectory got a figure; the replays are drawable pages of known rigs.
    trajectories = [k for k, v in outcome.artifacts.items() if hasattr(v, "t") and hasattr(v, "x")]
    figures = {a.key for a in summary.assets[chosen.name] if a.kind == "figure"}
    assert set(trajectories) <= figures
    replays = [a for a in summary.assets[chosen.name] if a.kind == "replay"]
    assert len(replays) == min(len(trajectories), 6)
    for asset in replays:
        assert asset.caption.split(",")[0] in STATE_NAMES
        assert "MeshCat.Viewer" in (tmp_path / asset.path).read_text()
    assert re.findall(r'href="(replays/[^"]+)"', page) == [a.path for a in replays]
    doc = json.loads(summary.summary_json.read_text())
    assert doc["reproductions"][chosen.name]["status"] == "ok"
    assert summary.exit_code == 0 and not summary.problems
