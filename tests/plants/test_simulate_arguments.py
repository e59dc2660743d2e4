"""simulate() and ``frictionlab simulate``: t_final and seed checks agree with their messages."""

from __future__ import annotations

import numpy as np
import pytest

import plants
from frictionlab.cli import main
from plants.errors import InvalidSignal


def _run(**kw):
    return plants.simulate(
        plants.Tora(), plants.OpenLoop([0.0], 0.01), kw.pop("t_final", 0.02), **kw
    )


@pytest.mark.parametrize("t_final", [0, 0.0, -0.1, np.inf, np.nan])
def test_t_final_must_be_positive(t_final):
    # Before the fix t_final = 0 was accepted though the message says "positive".
    with pytest.raises(InvalidSignal) as err:
        _run(t_final=t_final)
    assert err.value.argument == "t_final"
    assert str(err.value) == (
        f"t_final must be a positive finite number of seconds; got {t_final!r}"
    )


def test_shortest_run_keeps_its_sample_count():
    # A t_final below one sample period still gives the single initial sample.
    traj = _run(t_final=0.005)
    assert len(traj) == 1 and traj.t[0] == 0.0


@pytest.mark.parametrize(
    ("seed", "received"),
    [(-1, "-1"), (np.int64(-3), "np.int64(-3)"), (1.5, "1.5 (float)"), (True, "True (bool)")],
)
def test_bad_seed_names_the_argument(seed, received):
    with pytest.raises(InvalidSignal) as err:
        _run(seed=seed, sensors="default")
    assert err.value.argument == "seed"
    assert str(err.value) == (
        f"seed must be None, an integer >= 0 or a numpy.random.Generator; got {received}"
    )


def test_good_seeds_give_reproducible_noise():
    a = _run(seed=7, sensors="default")
    b = _run(seed=np.random.default_rng(7), sensors="default")
    c = _run(seed=np.int64(7), sensors="default")
    np.testing.assert_array_equal(a.y, b.y)
    np.testing.assert_array_equal(a.y, c.y)
    assert not np.array_equal(a.y, _run(seed=8, sensors="default").y)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--t-final", "0"], "--t-final must be a finite duration > 0 s; got 0.0"),
        (["--t-final", "-2"], "--t-final must be a finite duration > 0 s; got -2.0"),
        (["--seed", "-1"], "--seed must be an integer >= 0 (or omitted); got -1"),
    ],
)
def test_cli_names_the_option(capsys, argv, message):
    assert main(["simulate", "tora", *argv]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"frictionlab simulate: error: {message}"
