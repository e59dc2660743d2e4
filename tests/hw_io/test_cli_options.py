"""``frictionlab emulate`` / ``run`` refuse bad options in one line naming the option, before a
pty or port is opened."""

from __future__ import annotations

import pytest

from frictionlab.cli import main


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--duration-s", "-1"], "--duration-s: expected > 0 s (default: until Ctrl-C); got -1.0"),
        (["--duration-s", "nan"], "--duration-s: expected > 0 s (default: until Ctrl-C); got nan"),
        (["--latency-s", "1e9", "--duration-s", "0.5"], "--latency-s: latency_s must be finite and <= 1 s"),
        (["--latency-s", "inf", "--duration-s", "0.5"], "--latency-s: latency_s must be finite and <= 1 s"),
        (["--seed", "-1", "--duration-s", "0.5"], "--seed: seed must be None or an int >= 0; got -1"),
        (["--drop-rate", "1.5"], "--drop-rate: drop_rate must be in [0, 1); got 1.5"),
    ],
)  # fmt: skip
def test_emulate_names_the_bad_option(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    # A finite --duration-s with the others: were the option accepted, the test fails, not hangs.
    assert main(["emulate", "pendulum", "--pty", *argv]) != 0
    out, err = capsys.readouterr()
    assert message in err, err
    assert "emulating" not in out  # nothing was served


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--duration-s", "-1"], "--duration-s: duration_s must be a finite number of seconds > 0; got -1.0"),
        (["--duration-s", "inf"], "--duration-s: duration_s must be a finite number of seconds > 0; got inf"),
        (["--silence-timeout-s", "nan"], "--silence-timeout-s: silence_timeout_s must be a finite number"),
        (["--warmup-steps", "-2"], "--warmup-steps: warmup_steps must be an int >= 0; got -2"),
    ],
)  # fmt: skip
def test_run_names_the_bad_option_before_opening_the_port(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str], tmp_path
) -> None:
    port = str(tmp_path / "no-such-port")  # opening it would fail with another message
    code = main(["run", "pendulum", "--port", port, "--controller", "pendulum-lqr", *argv])
    assert code != 0
    err = capsys.readouterr().err
    assert message in err, err
