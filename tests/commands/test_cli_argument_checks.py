"""Bad CLI arguments fail before any work, with the option's name, what it must be and the value.

Output paths follow one rule (frictionlab.commands.output_paths): the folder must exist; nothing
is created, and the error comes before the run / design, not after it.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest

from frictionlab.cli import main
from frictionlab.commands.output_paths import check_output_file, check_output_folder


@pytest.mark.parametrize("value", ["0", "nan", "-0.01", "inf"])
def test_simulate_rejects_a_bad_sample_time_by_name(capsys, value):
    assert main(["simulate", "pendulum", "--sample-time", value]) == 2
    err = capsys.readouterr().err
    assert f"--sample-time must be a finite controller period > 0 s; got {float(value)!r}" in err
    assert "Traceback" not in err and "timebase" not in err


def test_pendulum_lqr_rejects_a_bad_sample_time_by_name():
    from controllers.law_errors import InvalidParameter
    from controllers.state_feedback import pendulum_lqr

    for bad in (0.0, float("nan"), -0.01):
        with pytest.raises(InvalidParameter, match=r"sample_time must be a finite float > 0") as e:
            pendulum_lqr(sample_time=bad)
        assert e.value.name == "sample_time" and e.value.received is bad
    with pytest.raises(InvalidParameter, match=r"got 'fast'"):
        pendulum_lqr(sample_time="fast")  # type: ignore[arg-type]


def test_output_file_checks(tmp_path: Path):
    assert check_output_file(tmp_path / "a.npz", "--save") == tmp_path / "a.npz"
    missing = tmp_path / "nope" / "a.npz"
    with pytest.raises(ValueError, match=r"--save: expected a file in an existing folder") as e:
        check_output_file(missing, "--save")
    assert str(missing) in str(e.value) and "does not exist" in str(e.value)
    with pytest.raises(ValueError, match=r"--save: expected a file path; got .*which is a folder"):
        check_output_file(tmp_path, "--save")
    (tmp_path / "f").write_text("x")
    with pytest.raises(ValueError, match=r"is not a folder"):
        check_output_file(tmp_path / "f" / "a.npz", "--save")
    assert check_output_folder(tmp_path / "new", "--report") == tmp_path / "new"
    with pytest.raises(ValueError, match=r"--report: expected a folder in an existing folder"):
        check_output_folder(tmp_path / "nope" / "new", "--report")
    with pytest.raises(ValueError, match=r"--report: expected a folder; got .*which is a file"):
        check_output_folder(tmp_path / "f", "--report")
    assert not (tmp_path / "nope").exists()


@pytest.mark.parametrize(
    "argv, option",
    [
        (["simulate", "pendulum", "--t-final", "1", "--save", "{missing}/t.npz"], "--save"),
        (["design", "pendulum", "--save", "{missing}/K.npz"], "--save"),
        (["view", "{log}", "--html", "{missing}/x.html"], "--html"),
        (["reproduce", "pendulum", "--report", "{missing}/report"], "--report"),
    ],
)
def test_an_output_in_a_missing_folder_fails_first_and_creates_nothing(
    capsys, tmp_path, monkeypatch, argv, option
):
    import plants
    from frictionlab import report
    from frictionlab.reproductions import pendulum

    replay = importlib.import_module("viz.replay")

    def work(*args, **kwargs):
        raise AssertionError("the work ran before the output path was checked")

    for module, name in [
        (plants, "simulate"),
        (pendulum, "find_design"),
        (replay, "load_run"),
        (report, "write_report"),
    ]:
        monkeypatch.setattr(module, name, work)
    missing = tmp_path / "missing" / "dir"
    log = tmp_path / "run.npz"
    log.write_bytes(b"")  # never read: the output path is checked first
    argv = [a.format(missing=missing, log=log) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"{option}: expected " in err and f"'{missing}' does not exist" in err
    assert not (tmp_path / "missing").exists()
