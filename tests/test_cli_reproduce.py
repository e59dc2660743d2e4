"""The ``reproduce``, ``view`` and ``bench`` commands, run in-process through ``frictionlab.cli``."""

from __future__ import annotations

import json
import logging
import sys
import types
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from frictionlab import cli, report

pytestmark = pytest.mark.filterwarnings("ignore:zmq.eventloop.ioloop is deprecated")

RESULT = {
    "gamma_tracking": 0.0351,
    "comparison": [
        {
            "quantity": "largest θ, tracking",
            "paper": 0.0334,
            "ours": 0.0351,
            "unit": "rad/s",
            "holds": True,
            "note": "within a factor 2",
        },
    ],
}


def _run(*, quick: bool = False, artifacts: dict[str, Any] | None = None) -> dict[str, Any]:
    return {**RESULT, "quick": quick}


def _boom(*, quick: bool = False, artifacts: dict[str, Any] | None = None) -> dict[str, Any]:
    raise ValueError("weights are inconsistent")


@pytest.fixture
def fakes(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    for name, run in (("tests_cli_ok", _run), ("tests_cli_boom", _boom)):
        module = types.ModuleType(name)
        module.run = run  # type: ignore[attr-defined]
        monkeypatch.setitem(sys.modules, name, module)
    monkeypatch.setattr(
        report,
        "REPRODUCTIONS",
        (
            report.Reproduction("pendulum", "Fake pendulum", "tests_cli_ok"),
            report.Reproduction("tora", "Fake TORA", "tests_cli_boom"),
            report.Reproduction("macha", "Fake MACHA", "tests_cli_not_there"),
        ),
    )
    yield


def test_reproduce_json_prints_the_run_dict(
    fakes: None, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(["reproduce", "pendulum", "--json", "--quick"]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out) == {**RESULT, "quick": True}
    assert "pendulum: running (quick)" in out.err  # progress on stderr, JSON alone on stdout


def test_reproduce_prints_the_comparison_table(
    fakes: None, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(["reproduce", "pendulum"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "== Fake pendulum =="
    assert lines[1].split() == ["quantity", "paper", "ours", "unit", "holds", "note"]
    assert lines[3].split()[:6] == ["largest", "θ,", "tracking", "0.0334", "0.0351", "rad/s"]


def test_reproduce_failures_and_missing_modules_set_the_exit_code(
    fakes: None, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(["reproduce", "tora"]) == 1
    assert (
        "tora failed: run() raised: ValueError: weights are inconsistent" in capsys.readouterr().err
    )
    assert cli.main(["reproduce", "macha"]) == 2
    assert "module tests_cli_not_there is not installed" in capsys.readouterr().err


def test_reproduce_all_report_writes_everything_then_exits_non_zero(
    fakes: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = cli.main(["reproduce", "all", "--report", str(tmp_path / "r"), "--quick"])
    out = capsys.readouterr().out
    assert code == 1
    assert "pendulum   ok" in out and "tora       failed" in out and "macha      unavailable" in out
    page = (tmp_path / "r" / "index.html").read_text()
    assert "weights are inconsistent" in page and "0.0351" in page
    summary = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert summary["reproductions"]["pendulum"]["result"]["quick"] is True


def _run_log(tmp_path: Path) -> Path:
    runlog = pytest.importorskip("hw_io.runlog", reason="hw_io.runlog not available")
    t = np.linspace(0.0, 2.0, 201)
    x = np.column_stack([0.1 * t, np.zeros_like(t), 0.05 * np.sin(t), np.zeros_like(t)])
    traj = types.SimpleNamespace(
        t=t,
        x=x,
        y=x,
        u=np.zeros((201, 1)),
        d=np.zeros((201, 1)),
        state_names=("x", "theta", "x_dot", "theta_dot"),
        output_names=("x", "theta", "x_dot", "theta_dot"),
        input_names=("F2",),
        disturbance_names=("F_d",),
        meta={},
        events=(),
    )
    return runlog.write_trajectory_log(traj, tmp_path / "macha.fllog")


def test_view_writes_a_static_replay(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = _run_log(tmp_path)
    assert cli.main(["view", str(log), "--html", str(tmp_path / "out.html"), "--fps", "10"]) == 0
    out = capsys.readouterr().out
    assert "macha, 201 samples, 2.00 s" in out and "replay written to" in out
    html = (tmp_path / "out.html").read_text()
    assert "MeshCat.Viewer" in html and html.count('run("') > 20


def test_view_serves_live_for_a_duration_and_stops(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = _run_log(tmp_path)
    assert cli.main(["view", str(log), "--duration", "0.3"]) == 0
    assert "open http://127.0.0.1:" in capsys.readouterr().out


def test_view_refuses_a_file_that_is_not_a_log(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "notes.txt"
    bad.write_text("hello")
    assert cli.main(["view", str(bad)]) == 2
    assert "run log" in capsys.readouterr().err


@pytest.fixture
def bench_package(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    pkg = tmp_path / "fake_benchmarks_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text('"""Fake benchmarks."""\n')
    (pkg / "echo.py").write_text(
        '"""Echo benchmark: prints its argv."""\n\n'
        "def main(argv=None):\n    print('argv=' + ' '.join(argv or []))\n    return 3\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    from frictionlab.commands import bench

    monkeypatch.setattr(bench, "PACKAGE", "fake_benchmarks_pkg")
    return "fake_benchmarks_pkg"


def test_bench_lists_and_dispatches(bench_package: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["bench", "--list"]) == 0
    assert capsys.readouterr().out.split(None, 1) == ["echo", "Echo benchmark: prints its argv.\n"]
    assert cli.main(["bench", "echo", "--json", "--repeats", "5"]) == 3
    assert capsys.readouterr().out.strip() == "argv=--json --repeats 5"
    assert cli.main(["bench", "nope"]) == 2
    assert "unknown benchmark 'nope'; available: echo" in capsys.readouterr().err


def test_bench_list_of_the_real_package_runs(capsys: pytest.CaptureFixture[str]) -> None:
    import importlib

    assert cli.main(["bench", "--list"]) == 0
    listed = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert {"simulate", "hinf", "mpc", "empc", "rig_io"} <= set(listed)
    for name in listed:  # every listed benchmark can be run: it has a main(argv)
        assert callable(importlib.import_module(f"frictionlab.benchmarks.{name}").main), name
    assert "hinf_discrete" not in listed  # a section `bench hinf --discrete` runs, not a benchmark


def test_view_follow_shows_a_closed_log_and_returns(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = _run_log(tmp_path)
    assert cli.main(["view", str(log), "--follow", "--idle-timeout", "5"]) == 0
    out = capsys.readouterr().out
    assert "following" in out and "(macha)" in out and "finished: 201 rows, last t = 2.000 s" in out


def test_reproduce_all_without_failures_tolerates_a_missing_one(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    module = types.ModuleType("tests_cli_ok2")
    module.run = _run  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "tests_cli_ok2", module)
    monkeypatch.setattr(
        report,
        "REPRODUCTIONS",
        (
            report.Reproduction("pendulum", "Fake pendulum", "tests_cli_ok2"),
            report.Reproduction("macha", "Fake MACHA", "tests_cli_not_there"),
        ),
    )
    assert cli.main(["reproduce", "all", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["pendulum"]["status"] == "ok" and out["macha"]["status"] == "unavailable"


def test_repeat_counter_shows_the_first_message_formatted(capsys) -> None:
    # Library warnings are %-templates; the closing line must show a real message, not the
    # template ("'%s failed: %s' repeated 15 more times" was printed before).
    once = cli._OncePerMessage()

    def record(*args: object) -> logging.LogRecord:
        return logging.LogRecord(
            "lmi_design.solve", logging.WARNING, __file__, 1, "%s failed: %s", args, None
        )

    passed = [once.filter(record("CLARABEL", f"status {k}")) for k in range(16)]
    assert passed == [True] + [False] * 15
    odd = logging.LogRecord("mpc", logging.WARNING, __file__, 1, "%d of %s", ("x",), None)
    assert once.filter(odd) and not once.filter(odd)  # arguments that don't fit the template
    once.report()
    err = capsys.readouterr().err.splitlines()
    assert err == [
        "(lmi_design.solve: a message like 'CLARABEL failed: status 0' was repeated 15 more times)",
        "(mpc: a message like '%d of %s' was repeated 1 more times)",
    ]
