"""The rig_io benchmark's accounting: miss-rate bounds and the blame of each overrun.

Synthetic host logs with one known slow tick per cause; the breakdown must name that cause
and count the deadlines the tick skipped, and the misses of ticks without a sample apart.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from frictionlab.benchmarks.rig_io import CAUSES, _breakdown, _miss_rate_upper95
from hw_io.runlog import Column, RunLogWriter

PERIOD_S = 0.002
NAMES = ("lateness", "read", "work", "cpu", "run_delay", "end", "log_io", "page_faults")
NAMES += ("preemptions", "sleeps")


def _log(tmp_path: Path, rows: list[dict[str, float]], n_normal: int = 200) -> str:
    """A host log of ``n_normal`` ordinary ticks followed by ``rows`` (values in µs)."""
    normal = {"lateness": 0.1, "read": 50.0, "work": 450.0, "cpu": 480.0, "run_delay": 0.0}
    normal["log_io"] = 0.0
    path = tmp_path / "host.fllog"
    columns = [Column("t", "t", "s"), *(Column(n, "aux") for n in NAMES)]
    with RunLogWriter(path, columns) as w:
        for k, extra in enumerate([{}] * n_normal + rows):
            v = {**normal, **extra}
            end = v["lateness"] + v["read"] + v["work"] + 5.0
            w.append(
                [k * PERIOD_S]
                + [v[n] * 1e-6 for n in NAMES[:5]]
                + [end * 1e-6, v["log_io"] * 1e-6, extra.get("page_faults", 0.0), 0.0]
                + [extra.get("sleeps", 0.0)]
            )
    return str(path)


def test_each_overrun_is_blamed_on_its_cause_with_the_deadlines_it_skipped(
    tmp_path: Path,
) -> None:
    slow = [
        {"lateness": 1700.0},  # woken late
        {"lateness": 1700.0, "log_io": 1650.0},  # ... because the log write before ran long
        {"work": 2000.0, "cpu": 1830.0},  # computation
        {"work": 2000.0, "run_delay": 1300.0},  # runnable, another task on the CPU
        {"read": 2000.0, "sleeps": 1.0},  # neither, and it slept: a system call blocked
        {"read": 4500.0, "page_faults": 12.0},  # neither running nor queued: skips 2
    ]
    out = _breakdown(_log(tmp_path, slow), PERIOD_S, deadline_misses=7 + 3)
    assert out["overrunning_ticks"] == 6 and out["ticks_that_slept"] == 1
    assert out["overruns_by_cause"] == dict.fromkeys(CAUSES, 1)
    assert out["misses_by_cause"] == {**dict.fromkeys(CAUSES, 1), "off_cpu": 2, "no_sample_tick": 3}
    assert out["page_faults"] == 12 and out["page_faults_in_overruns"] == 12
    assert out["slowest_ticks"][0]["tick"] == 205 and out["slowest_ticks"][0]["page_faults"] == 12
    assert out["log_writes"] == 1
    assert out["work_max_us"] == pytest.approx(2000.0)  # the computation and run-queue ticks
    assert out["read_max_us"] == pytest.approx(4500.0)  # the tick that skipped two deadlines


def test_a_clean_log_has_no_overrun_and_all_misses_are_outside_it(tmp_path: Path) -> None:
    out = _breakdown(_log(tmp_path, []), PERIOD_S, deadline_misses=2)
    assert out["overrunning_ticks"] == 0
    assert out["misses_by_cause"] == {**dict.fromkeys(CAUSES, 0), "no_sample_tick": 2}
    assert out["work_p50_us"] == pytest.approx(450.0)


def test_miss_rate_bound_is_clopper_pearson() -> None:
    # No miss in n ticks: 1 - 0.05**(1/n) (about 3/n, the rule of three).
    assert _miss_rate_upper95(0, 5000) == pytest.approx(1 - 0.05 ** (1 / 5000), rel=1e-9)
    # One miss in n: the p solving P(X <= 1 | n, p) = 0.05.
    p = _miss_rate_upper95(1, 5000)
    assert (1 - p) ** 5000 + 5000 * p * (1 - p) ** 4999 == pytest.approx(0.05, rel=1e-6)
    assert _miss_rate_upper95(3, 3) == 1.0 and np.isnan(_miss_rate_upper95(0, 0))


def test_device_interrupts_count_numbered_lines_only(tmp_path: Path) -> None:
    from frictionlab.benchmarks.rig_io import _device_interrupts

    table = tmp_path / "interrupts"
    table.write_text(
        "           CPU0       CPU1       \n"
        " 36:          0     304421 PCI-MSIX-0000:00:02.0   1-edge      virtio1-req.0\n"
        " 39:      21105          0 PCI-MSIX-0000:00:03.0   2-edge      virtio2-output.0\n"
        "LOC:    2739544    2955646   Local timer interrupts\n"
        "TLB:     443378     143572   TLB shootdowns\n"
    )
    assert _device_interrupts([0, 1], str(table)) == {0: 21105, 1: 304421}
    assert _device_interrupts([0, 1], str(tmp_path / "missing")) == {0: 0, 1: 0}
