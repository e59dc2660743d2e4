"""Rig link benchmark: round trip over a pty, and control-loop lateness with MPC in the loop.

Measured in one run, each beside its peer:

* **round trip** — a :class:`hw_io.messages.TimeSyncRequest` to the rig emulator and its reply,
  through the pty and the full protocol stack (COBS, CRC, decode), against a bare echo of the
  same bytes by a process on another pty (the transport's floor);
* **loop lateness** — wake-up lateness after each deadline of :func:`hw_io.run` driving the
  emulated pendulum with MPC (``pendulum-mpc``; ``pendulum-lqg`` if MPC is missing) at 500 Hz and
  1 kHz, against a bare :class:`hw_io.realtime.DeadlineClock` loop doing nothing, with the same
  real-time settings. Goals: p99 within 1.5× of the bare loop's, zero deadline misses at 500 Hz
  on an idle machine;
* **where the time goes** — from the run's own log (``aux.read``, ``aux.work``): median/p99 of
  the read phase (poll, and waiting for a late sample) and of the work (controller update and
  command write), and the ticks that ended past the next deadline: ``stall`` if the tick took
  more than two periods (the process was not running: the OS, not the budget), else blamed on
  the part furthest above its median (``wake`` — woken late, ``read`` — a slow read or a wait
  for a late sample, ``work``); with the emulator's own missed sample instants (late samples
  start on the device side).

Run: ``frictionlab bench rig_io [--duration-s S] [--json]`` or ``python benchmarks/bench_rig_io.py``.
"""

from __future__ import annotations

import argparse
import json
import logging
import multiprocessing as mp
import os
import time
from typing import Any

import numpy as np

_log = logging.getLogger(__name__)


def _echo_main(conn: Any, stop: Any) -> None:
    """Child: echo every byte received on a fresh pty (the transport's floor)."""
    from hw_io.pseudo_terminal import PtyEndpoint
    from hw_io.realtime import RealtimeSettings, realtime_context

    # The same scheduling as the emulator gets, so the comparison is of the software only.
    rt = realtime_context(RealtimeSettings(fifo_priority=60, spin_s=0.0, lock_memory=False))
    with PtyEndpoint() as endpoint, rt:
        conn.send(endpoint.slave_path)
        while not stop.is_set():
            if endpoint.wait_readable(0.05):
                data = endpoint.read_available()
                if data:
                    endpoint.write(data)


def _stats_us(values_s: np.ndarray) -> dict[str, float]:
    return {
        "median_us": float(np.median(values_s) * 1e6),
        "p99_us": float(np.percentile(values_s, 99) * 1e6),
        "n": int(values_s.size),
    }


def _protocol_round_trips(port: str, n: int) -> np.ndarray:
    from hw_io.session import RigSession
    from hw_io.transport import SerialLink

    with SerialLink(port) as link:
        session = RigSession(link, heartbeat_interval_s=None)  # nothing but the time syncs
        session.handshake()
        rtts = [session.time_sync().round_trip_s for _ in range(n)]
    return np.array(rtts)


def _echo_round_trips(n: int, frame: bytes) -> np.ndarray:
    from hw_io.transport import SerialLink

    ctx = mp.get_context("forkserver")
    stop = ctx.Event()
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=_echo_main, args=(child, stop), daemon=True)
    proc.start()
    try:
        if not parent.poll(30.0):
            raise RuntimeError("echo process did not start")
        port = parent.recv()
        rtts = []
        with SerialLink(port) as link:
            for _ in range(n):
                t0 = time.perf_counter_ns()
                link.write(frame)
                got = b""
                while len(got) < len(frame) and link.wait_readable(1.0):
                    got += link.read_available()
                rtts.append((time.perf_counter_ns() - t0) * 1e-9)
        return np.array(rtts)
    finally:
        stop.set()
        proc.join(5.0)
        if proc.is_alive():
            proc.kill()
            proc.join(5.0)


def _bare_loop(rate_hz: float, duration_s: float, settings: Any) -> dict[str, float]:
    from hw_io.realtime import DeadlineClock, realtime_context

    n = int(duration_s * rate_hz)
    late = np.empty(n, dtype=np.int64)
    with realtime_context(settings):
        clock = DeadlineClock(1.0 / rate_hz, spin_s=settings.spin_s)
        for k in range(n):
            late[k] = clock.wait()
            clock.advance()
    return {
        "p50_us": float(np.median(late) * 1e-3),
        "p99_us": float(np.percentile(late, 99) * 1e-3),
        "misses": int(clock.missed),
        "ticks": n,
    }


def _breakdown(log_path: str, period_s: float) -> dict[str, Any]:
    """Read/work percentiles and the overrunning ticks by cause, from a host run log."""
    from hw_io.runlog import load_run_log

    ch = load_run_log(log_path).channels
    wake, read, work = ch["aux.lateness"], ch["aux.read"], ch["aux.work"]
    total = wake + read + work
    over = total > period_s
    stalled = total > 2.0 * period_s
    parts = np.stack([wake, read, work])
    excess = parts - np.median(parts, axis=1, keepdims=True)
    budget = over & ~stalled
    blamed = np.argmax(excess[:, budget], axis=0) if budget.any() else np.zeros(0, dtype=int)
    causes = {name: int(np.sum(blamed == i)) for i, name in enumerate(("wake", "read", "work"))}
    return {
        "read_p50_us": float(np.median(read) * 1e6),
        "read_p99_us": float(np.percentile(read, 99) * 1e6),
        "work_p50_us": float(np.median(work) * 1e6),
        "work_p99_us": float(np.percentile(work, 99) * 1e6),
        "overrunning_ticks": int(over.sum()),
        "overruns_by_cause": {"stall": int(stalled.sum()), **causes},
    }


def _controlled_loop(
    rate_hz: float, duration_s: float, controller_name: str, settings: Any, watchdog_periods: float
) -> dict[str, Any]:
    import tempfile

    from frictionlab.controller_registry import build_controller
    from hw_io.emulator import EmulatorConfig, EmulatorProcess
    from hw_io.runner import RunOptions, run

    controller = build_controller(controller_name, sample_time_s=1.0 / rate_hz)
    config = EmulatorConfig(
        "pendulum",
        rate_hz=rate_hz,
        x0=(0.02, 0.0, 0.0, 0.0),
        seed=1,
        watchdog_periods=watchdog_periods,
    )
    emu = EmulatorProcess(config, start_timeout_s=60.0)
    with tempfile.TemporaryDirectory() as tmp:
        log_path = os.path.join(tmp, "host.fllog")
        try:
            emu.start()
            assert emu.port is not None
            # A long silence timeout: a scheduling stall of the shared machine shows up as
            # misses in the measurement instead of ending it.
            options = RunOptions(
                duration_s=duration_s,
                realtime=settings,
                silence_timeout_s=0.25,
                log_path=log_path,
            )
            summary = run(controller, emu.port, options)
        finally:
            report = emu.stop()
        breakdown = _breakdown(log_path, 1.0 / rate_hz)
    return {
        "p50_us": summary.lateness_p50_us,
        "p99_us": summary.lateness_p99_us,
        "misses": summary.deadline_misses,
        "samples": summary.samples,
        "ticks_without_sample": summary.ticks_without_sample,
        "stop_reason": summary.stop_reason.value,
        "fifo": summary.realtime.fifo,
        "memory_locked": summary.realtime.memory_locked,
        "emulator_overruns": None if report is None else report.overruns,
        **breakdown,
    }


def measure(
    *,
    duration_s: float,
    rates_hz: list[float],
    round_trips: int,
    controller: str | None,
    watchdog_periods: float = 25.0,
) -> dict[str, Any]:
    """Run every measurement and return the JSON-ready result."""
    from frictionlab.controller_registry import available_controllers
    from hw_io.emulator import EmulatorConfig, EmulatorProcess
    from hw_io.messages import TimeSyncRequest
    from hw_io.protocol import encode_frame
    from hw_io.realtime import RealtimeSettings

    if controller is None:
        controller = "pendulum-mpc" if "pendulum-mpc" in available_controllers() else "pendulum-lqg"
    settings = RealtimeSettings()
    emu = EmulatorProcess(EmulatorConfig("pendulum", rate_hz=500.0), start_timeout_s=60.0)
    try:
        port = emu.start()
        protocol = _protocol_round_trips(port, round_trips)
    finally:
        emu.stop()
    frame = encode_frame(TimeSyncRequest(2**40), seq=1, timestamp_us=1)
    echo = _echo_round_trips(round_trips, frame)
    result: dict[str, Any] = {
        "round_trip": {
            "protocol": _stats_us(protocol),
            "raw_echo": _stats_us(echo),
            "ratio_median": float(np.median(protocol) / np.median(echo)),
            "ratio_p99": float(np.percentile(protocol, 99) / np.percentile(echo, 99)),
            "frame_bytes": len(frame),
        },
        "loops": [],
        "controller": controller,
        "watchdog_periods": watchdog_periods,
        "load_average_1min": os.getloadavg()[0],
    }
    for rate in rates_hz:
        bare = _bare_loop(rate, duration_s, settings)
        ctrl = _controlled_loop(rate, duration_s, controller, settings, watchdog_periods)
        ratio = ctrl["p99_us"] / bare["p99_us"] if bare["p99_us"] > 0 else float("nan")
        result["loops"].append(
            {
                "rate_hz": rate,
                "bare": bare,
                "controlled": ctrl,
                "ratio_p99": ratio,
                "goal_p99_within_1_5x": bool(ratio <= 1.5),
                "goal_zero_misses": ctrl["misses"] == 0 if rate <= 500 else None,
            }
        )
    return result


def _print_table(result: dict[str, Any]) -> None:
    rt = result["round_trip"]
    print(
        f"rig_io benchmark (controller {result['controller']}, load {result['load_average_1min']:.2f})"
    )
    print("round trip over a pty            median [µs]   p99 [µs]      n")
    for key, label in (
        ("protocol", "TimeSync via emulator+protocol"),
        ("raw_echo", "raw echo (peer)"),
    ):
        s = rt[key]
        print(f"  {label:<30} {s['median_us']:>11.1f} {s['p99_us']:>10.1f} {s['n']:>6d}")
    print(f"  ratio protocol / echo          {rt['ratio_median']:>11.2f} {rt['ratio_p99']:>10.2f}")
    print()
    print("loop lateness   rate [Hz]  p50 [µs]  p99 [µs]  misses  ratio p99  goal  samples  stop")
    for row in result["loops"]:
        for key, label in (("bare", "bare loop"), ("controlled", "run+ctrl")):
            s = row[key]
            extra = ""
            if key == "controlled":
                goals = [row["goal_p99_within_1_5x"]] + (
                    [row["goal_zero_misses"]] if row["goal_zero_misses"] is not None else []
                )
                extra = (
                    f"{row['ratio_p99']:>9.2f}  {'met' if all(goals) else 'MISSED':<6}"
                    f"{s['samples']:>7d}  {s['stop_reason']}"
                )
            print(
                f"  {label:<12} {row['rate_hz']:>10.0f} {s['p50_us']:>9.1f} {s['p99_us']:>9.1f}"
                f" {s['misses']:>7d}  {extra}"
            )
    print()
    print("where the time goes (run+ctrl, from its log)")
    print(
        "  rate [Hz]  read p50/p99 [µs]  work p50/p99 [µs]  no-sample ticks  emu missed  overruns"
    )
    for row in result["loops"]:
        c = row["controlled"]
        causes = ", ".join(f"{k} {v}" for k, v in c["overruns_by_cause"].items())
        print(
            f"  {row['rate_hz']:>9.0f} {c['read_p50_us']:>8.1f}/{c['read_p99_us']:<8.1f}"
            f" {c['work_p50_us']:>8.1f}/{c['work_p99_us']:<8.1f} {c['ticks_without_sample']:>16d}"
            f" {c['emulator_overruns']!s:>11}  {c['overrunning_ticks']} ({causes})"
        )


def main(argv: list[str] | None = None) -> int:
    """Entry point: print the table (or JSON with ``--json``); returns 0."""
    parser = argparse.ArgumentParser(prog="rig_io", description=__doc__.splitlines()[0])
    parser.add_argument("--duration-s", type=float, default=5.0, help="per loop measurement [s]")
    parser.add_argument("--rates-hz", type=float, nargs="+", default=[500.0, 1000.0])
    parser.add_argument("--round-trips", type=int, default=1000)
    parser.add_argument("--controller", default=None, help="registry name (default MPC)")
    parser.add_argument(
        "--watchdog-periods",
        type=float,
        default=25.0,
        help="emulator watchdog (generous by default so a stall of a shared machine is measured "
        "as misses rather than ending the run; 3 is firmware-like)",
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    result = measure(
        duration_s=args.duration_s,
        rates_hz=args.rates_hz,
        round_trips=args.round_trips,
        controller=args.controller,
        watchdog_periods=args.watchdog_periods,
    )
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        _print_table(result)
    return 0
