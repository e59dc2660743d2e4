"""The report: fake reproductions (ok, raising, missing) injected into ``write_report``.

Checks what the user gets: the exit code, the page's tables (paper beside ours, Riccati beside
LMI), the failing one's error, the missing one's reason, the environment, embedded figures,
replay links that resolve to self-contained pages, and ``summary.json``.
"""

from __future__ import annotations

import json
import re
import sys
import types
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import control
import numpy as np
import pytest

from frictionlab.report import OutcomeStatus, Reproduction, run_reproduction, write_report
from frictionlab.report_tables import comparison_rows, format_comparison_text, riccati_vs_lmi_rows

pytestmark = pytest.mark.filterwarnings("ignore:zmq.eventloop.ioloop is deprecated")

ROWS = [
    {
        "quantity": "largest θ, tracking design (LMI)",
        "paper": 0.0334,
        "ours": 0.0351,
        "unit": "rad/s",
        "holds": True,
        "note": "within a factor 2",
    },
    {
        "quantity": "limit cycle, tracking",
        "paper": 180.0,
        "ours": 61.5,
        "unit": "mm",
        "holds": None,
        "note": "depends on the assumed friction",
    },
]


def _trajectory() -> types.SimpleNamespace:
    t = np.linspace(0.0, 4.0, 401)
    x = np.column_stack(
        [0.02 * np.sin(3 * t), 0.06 * np.cos(3 * t), 0.01 * np.sin(t), 0.01 * np.cos(t)]
    )
    return types.SimpleNamespace(
        t=t,
        x=x,
        u=np.zeros((t.size, 1)),
        d=np.zeros((t.size, 1)),
        state_names=("alpha", "alpha_dot", "x", "x_dot"),
        meta={"rig": "pendulum"},
    )


def _ok_run(*, quick: bool = False, artifacts: dict[str, Any] | None = None) -> dict[str, Any]:
    if artifacts is not None:
        artifacts["tracking_limit_cycle"] = _trajectory()
        artifacts["closed_loop_tracking"] = control.ss(control.tf([1.0], [1.0, 0.4, 1.0]))
        artifacts["osqp_solve_times_us"] = np.linspace(30.0, 80.0, 200)
    return {
        "quick": quick,
        "gamma_tracking": 0.0351,
        "riccati": {"tracking": 0.0349},
        "designs": {
            "combined": {
                "lmi": {"gamma": 0.0329, "order": 6},
                "riccati": {"gamma": 0.0330, "order": 6},
            }
        },
        "comparison": ROWS,
    }


def _failing_run(*, quick: bool = False, artifacts: dict[str, Any] | None = None) -> dict[str, Any]:
    raise RuntimeError("solver exploded at theta = 0.05")


@pytest.fixture
def fake_reproductions() -> Iterator[list[Reproduction]]:
    modules = {"tests_fake_ok": _ok_run, "tests_fake_fail": _failing_run}
    for name, run in modules.items():
        module = types.ModuleType(name)
        module.run = run  # type: ignore[attr-defined]
        sys.modules[name] = module
    yield [
        Reproduction("okrig", "A paper that reproduces", "tests_fake_ok"),
        Reproduction("broken", "A paper whose run raises", "tests_fake_fail"),
        Reproduction("absent", "A paper not written yet", "tests_fake_absent_module"),
    ]
    for name in modules:
        sys.modules.pop(name, None)


def test_report_with_ok_failing_and_missing_reproductions(
    fake_reproductions: list[Reproduction], tmp_path: Path
) -> None:
    lines: list[str] = []
    summary = write_report(
        tmp_path / "rep",
        reproductions=fake_reproductions,
        quick=True,
        progress=lines.append,
        replay_fps=10.0,
    )
    assert summary.exit_code == 1 and summary.failed == ("broken",)
    assert [o.status for o in summary.outcomes] == [
        OutcomeStatus.OK,
        OutcomeStatus.FAILED,
        OutcomeStatus.UNAVAILABLE,
    ]
    assert any("okrig: running (quick)" in line for line in lines)
    assert any("broken: FAILED" in line for line in lines)

    page = summary.index_html.read_text()
    # Paper beside ours, formatted, with the note.
    assert re.search(
        r"largest θ, tracking design \(LMI\)</td><td class=\"num\">0.0334</td>"
        r"<td class=\"num\">0.0351</td>",
        page,
    )
    # Riccati beside LMI from both layouts.
    assert "Riccati beside LMI" in page and "0.0349" in page and "designs.combined.gamma" in page
    assert "solver exploded at theta = 0.05" in page and "Traceback" in page
    assert (
        "Reproduction absent not available: module tests_fake_absent_module is not installed"
        in page
    )
    assert f"<td>numpy</td><td>{np.__version__}</td>" in page
    # Figures embedded; the page pulls nothing from the network.
    assert page.count('src="data:image/png;base64,') == 4
    assert not re.search(r"(src|href)=\"https?://", page)
    # Replay links resolve to self-contained meshcat pages.
    links = re.findall(r'href="(replays/[^"]+)"', page)
    assert links == ["replays/okrig_tracking_limit_cycle.html"]
    replay = (summary.directory / links[0]).read_text()
    assert "MeshCat.Viewer" in replay and "<script src" not in replay

    figures = sorted(p.name for p in (summary.directory / "figures").iterdir())
    assert figures == [
        "okrig_closed_loop_tracking.png",
        "okrig_comparison.png",
        "okrig_osqp_solve_times_us.png",
        "okrig_tracking_limit_cycle.png",
    ]

    doc = json.loads(summary.summary_json.read_text())
    entries = doc["reproductions"]
    assert entries["okrig"]["status"] == "ok" and entries["okrig"]["result"]["comparison"] == ROWS
    assert (
        entries["broken"]["status"] == "failed" and "solver exploded" in entries["broken"]["error"]
    )
    assert entries["absent"]["status"] == "unavailable"
    assert entries["okrig"]["replays"] == links
    assert doc["environment"]["packages"]["numpy"] == np.__version__ and doc["quick"] is True


def test_a_bad_artifact_is_listed_as_a_problem_not_fatal(tmp_path: Path) -> None:
    def run(*, quick: bool = False, artifacts: dict[str, Any] | None = None) -> dict[str, Any]:
        assert artifacts is not None
        artifacts["weird_trajectory"] = types.SimpleNamespace(t=np.zeros(3), x=np.zeros((3, 7)))
        return {"comparison": []}

    module = types.ModuleType("tests_fake_weird")
    module.run = run  # type: ignore[attr-defined]
    sys.modules["tests_fake_weird"] = module
    try:
        summary = write_report(
            tmp_path, reproductions=[Reproduction("weird", "W", "tests_fake_weird")]
        )
    finally:
        sys.modules.pop("tests_fake_weird")
    assert summary.exit_code == 0
    assert any("replay 'weird_trajectory' failed" in p for p in summary.problems)
    assert "Problems while writing the report" in summary.index_html.read_text()


def test_a_non_dict_result_is_a_failure() -> None:
    module = types.ModuleType("tests_fake_list")
    module.run = lambda **_: [1, 2]  # type: ignore[attr-defined]
    sys.modules["tests_fake_list"] = module
    try:
        outcome = run_reproduction(Reproduction("list", "L", "tests_fake_list"))
    finally:
        sys.modules.pop("tests_fake_list")
    assert outcome.status is OutcomeStatus.FAILED and "expected a dict" in outcome.error


def test_tables_from_results() -> None:
    rows = comparison_rows({"comparison": [*ROWS, "garbage"]})
    assert rows[2]["note"].startswith("malformed comparison row")
    text = format_comparison_text(rows[:2])
    assert text.splitlines()[0].split() == ["quantity", "paper", "ours", "unit", "holds", "note"]
    assert "0.0334" in text and "180" in text
    pairs = riccati_vs_lmi_rows(_ok_run())
    by_name = {r.quantity: r for r in pairs}
    assert by_name["largest θ, tracking"].relative_difference == pytest.approx(0.0002 / 0.0351)
    assert by_name["designs.combined.order"].relative_difference == 0.0


def test_environment_names_the_installed_versions() -> None:
    import datetime as dt
    import importlib.metadata

    from frictionlab.report_environment import capture_environment

    env = capture_environment(("numpy", "no-such-distribution-xyz"))
    assert env.packages == {
        "numpy": importlib.metadata.version("numpy"),
        "no-such-distribution-xyz": "not installed",
    }
    when = dt.datetime.fromisoformat(env.date_utc)
    assert when.tzinfo is not None and abs((dt.datetime.now(dt.UTC) - when).total_seconds()) < 60
    assert env.cpu_count >= 1 and env.python.split()[-1].startswith("3.")


@pytest.mark.parametrize(
    ("missing", "status", "text"),
    [
        ("some_optional_solver", OutcomeStatus.UNAVAILABLE, "needs 'some_optional_solver'"),
        ("mpc.not_written_yet", OutcomeStatus.FAILED, "import failed: ModuleNotFoundError"),
    ],
)
def test_missing_dependencies_third_party_unavailable_ours_failed(
    missing: str, status: OutcomeStatus, text: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "tests_fake_needs.py").write_text(f"import {missing}\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    outcome = run_reproduction(Reproduction("needs", "N", "tests_fake_needs"))
    sys.modules.pop("tests_fake_needs", None)
    assert outcome.status is status and text in outcome.error


def test_runs_of_different_rigs_are_compared_per_rig(tmp_path: Path) -> None:
    def tora_run() -> types.SimpleNamespace:
        t = np.linspace(0.0, 1.0, 11)
        return types.SimpleNamespace(
            t=t,
            x=np.zeros((11, 4)),
            meta={"rig": "tora"},
            state_names=("e", "e_dot", "theta", "theta_dot"),
        )

    def run(*, quick: bool = False, artifacts: dict[str, Any] | None = None) -> dict[str, Any]:
        assert artifacts is not None
        artifacts.update(p1=_trajectory(), p2=_trajectory(), t1=tora_run(), t2=tora_run())
        return {"comparison": []}

    module = types.ModuleType("tests_fake_multi")
    module.run = run  # type: ignore[attr-defined]
    sys.modules["tests_fake_multi"] = module
    try:
        summary = write_report(
            tmp_path, reproductions=[Reproduction("multi", "M", "tests_fake_multi")], replay_fps=5.0
        )
    finally:
        sys.modules.pop("tests_fake_multi")
    keys = {a.key for a in summary.assets["multi"] if a.kind == "figure"}
    assert {"pendulum_runs", "tora_runs"} <= keys and not summary.problems
    replays = [a.key for a in summary.assets["multi"] if a.kind == "replay"]
    assert replays == ["p1", "t1", "p2", "t2"]  # every rig's first run comes first
