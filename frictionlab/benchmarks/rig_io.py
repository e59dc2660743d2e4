"""Rig link benchmark: round trip over a pty, and control-loop lateness with MPC in the loop.

Measured in one run, each beside its peer:

* **round trip** — a :class:`hw_io.messages.TimeSyncRequest` to the rig emulator and its reply,
  through the pty and the full protocol stack (COBS, CRC, decode), against a bare echo of the
  same bytes by a process on another pty that waits in ``select`` (the transport's floor; the
  emulator instead polls in 0.1 ms slices so as never to wait in the tty layer,
  :mod:`hw_io.pseudo_terminal`, which its round trip includes);
* **loop lateness** — wake-up lateness after each deadline of :func:`hw_io.run` driving the
  emulated pendulum with MPC (``pendulum-mpc``; ``pendulum-lqg`` if MPC is missing) at 500 Hz and
  1 kHz, against a bare :class:`hw_io.realtime.DeadlineClock` loop doing nothing, with the same
  real-time settings (by default the runner and the bare loop pinned to the allowed CPU with
  the fewest device interrupts, the emulator to the others). Goals: p99 within 1.5× of the bare loop's, zero deadline misses
  at 500 Hz on an idle machine. Each loop runs 10 s by default (5000 ticks at 500 Hz) and its
  misses come with a one-sided 95 % upper bound of the miss rate (Clopper–Pearson), so a clean
  run is stated as a bound, not as "never"; the 1-minute load average is printed with each
  loop, so a run on a busy machine can be told from a quiet one;
* **where the time goes** — from the run's own log (:mod:`hw_io.runner` lists the columns):
  median/p99 of the read phase and of the work, the CPU time of each tick, GC collections
  during the run (none: the GC is off in the loop), page faults, preemptions, the machine's
  steal time, and every overrunning tick with the deadlines it skipped, blamed on the part
  furthest above its median (:data:`CAUSES`: ``wake``, ``log``, ``compute``, ``run_queue``,
  ``off_cpu``; see :func:`_breakdown`), the five slowest ticks in full, and the emulator's
  own missed sample instants (late samples start on the device side).

Run: ``frictionlab bench rig_io [--duration-s S] [--json]`` or ``python benchmarks/bench_rig_io.py``.
"""

from __future__ import annotations

import argparse
import json
import logging
import multiprocessing as mp
import os
import select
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
            # select on the descriptor itself, not the endpoint's sliced wait (which the
            # emulator uses so as never to block in the tty layer): the floor of the transport.
            ready, _, _ = select.select([endpoint.fileno()], [], [], 0.05)
            if ready:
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


def _bare_loop(rate_hz: float, duration_s: float, settings: Any) -> dict[str, Any]:
    from hw_io.realtime import DeadlineClock, realtime_context

    n = int(duration_s * rate_hz)
    late = np.empty(n, dtype=np.int64)
    load = os.getloadavg()[0]
    with realtime_context(settings) as report:
        clock = DeadlineClock(1.0 / rate_hz, spin_s=settings.spin_s)
        for k in range(n):
            late[k] = clock.wait()
            clock.advance()
    return {
        "p50_us": float(np.median(late) * 1e-3),
        "p99_us": float(np.percentile(late, 99) * 1e-3),
        "max_us": float(late.max() * 1e-3) if n else float("nan"),
        "misses": int(clock.missed),
        "ticks": n,
        "miss_rate_upper95": _miss_rate_upper95(int(clock.missed), n),
        "affinity": None if report.affinity is None else sorted(report.affinity),
        "load_average_1min": load,
    }


def _miss_rate_upper95(misses: int, ticks: int) -> float:
    """One-sided 95 % upper bound of the miss probability (Clopper–Pearson).

    With no miss in ``n`` ticks it is ``1 − 0.05^(1/n)`` (≈ 3/n, the rule of three), so a
    clean 10 s run at 500 Hz bounds the rate below 6e-4, not at zero.
    """
    from scipy.stats import beta

    if ticks <= 0:
        return float("nan")
    if misses >= ticks:
        return 1.0
    return float(beta.ppf(0.95, misses + 1, ticks - misses))


#: Causes a tick's overrun is blamed on (the part furthest above its median in that tick).
CAUSES = ("wake", "log", "compute", "run_queue", "blocked", "off_cpu")


def _breakdown(log_path: str, period_s: float, deadline_misses: int) -> dict[str, Any]:
    """Percentiles of the tick's parts and every overrun (and miss) by cause, from a host log.

    A tick overran when its row was complete more than one period after its deadline
    (``aux.end``); it skipped ``(end − T) // T + 1`` deadlines. Its cause is the part furthest
    above that part's median: ``wake`` (woken late although the loop spins before each
    deadline), ``log`` (a log write done after the previous tick ran into this one),
    ``compute`` (CPU time of read + update + write: the controller's iterations, the observer,
    Python), ``run_queue`` (runnable but another task had the CPU), ``blocked`` (neither
    running nor waiting for a CPU, and the thread slept: a system call waited, e.g. on a tty
    lock held by the kernel worker that delivers received bytes; the loop itself never sleeps
    there) or ``off_cpu`` (neither, without a sleep: interrupts, or the hypervisor not running
    the vCPU). Misses of ticks without a
    sample are not in the log and are counted apart.
    """
    from hw_io.runlog import load_run_log

    ch = load_run_log(log_path).channels
    late, read, work = ch["aux.lateness"], ch["aux.read"], ch["aux.work"]
    cpu, queue, end, log_io = ch["aux.cpu"], ch["aux.run_delay"], ch["aux.end"], ch["aux.log_io"]
    off = np.maximum(end - late - cpu - queue, 0.0)
    slept = ch["aux.sleeps"] > 0
    # A log write done after the previous tick takes the blame for as much of a late wake as
    # it lasted.
    log_late = np.minimum(late, log_io)
    parts = np.stack([late - log_late, log_late, cpu, queue, off * slept, off * ~slept])
    excess = parts - np.median(parts, axis=1, keepdims=True)
    over = end > period_s
    skipped = np.where(over, np.floor((end - period_s) / period_s) + 1, 0).astype(int)
    blamed = np.argmax(excess[:, over], axis=0) if over.any() else np.zeros(0, dtype=int)
    overruns = {c: int(np.sum(blamed == i)) for i, c in enumerate(CAUSES)}
    misses = {c: int(np.sum(skipped[over][blamed == i])) for i, c in enumerate(CAUSES)}
    misses["no_sample_tick"] = max(0, deadline_misses - int(skipped.sum()))
    faults, preempt = ch["aux.page_faults"], ch["aux.preemptions"]

    def pct(v: np.ndarray) -> list[float]:
        return [float(x) * 1e6 for x in np.percentile(v, [50, 99, 100])] if v.size else []

    slowest = np.argsort(end)[-5:][::-1]
    return {
        "read_p50_us": float(np.median(read) * 1e6),
        "read_p99_us": float(np.percentile(read, 99) * 1e6),
        "work_p50_us": float(np.median(work) * 1e6),
        "work_p99_us": float(np.percentile(work, 99) * 1e6),
        "read_max_us": float(read.max() * 1e6) if read.size else float("nan"),
        "work_max_us": float(work.max() * 1e6) if work.size else float("nan"),
        "cpu_p50_p99_max_us": pct(cpu),
        "end_p50_p99_max_us": pct(end),
        "lateness_max_us": float(late.max() * 1e6) if late.size else float("nan"),
        "log_writes": int(np.count_nonzero(log_io)),
        "log_write_p50_max_us": pct(log_io[log_io > 0])[::2],
        "page_faults": int(faults.sum()),
        "page_faults_in_overruns": int(faults[over].sum()),
        "preemptions": int(preempt.sum()),
        "ticks_that_slept": int(slept.sum()),
        "ticks_with_run_queue_wait": int(np.count_nonzero(queue > 0)),
        "overrunning_ticks": int(over.sum()),
        "overruns_by_cause": overruns,
        "misses_by_cause": misses,
        "slowest_ticks": [
            {
                "tick": int(i),
                **{
                    f"{name}_us": round(float(v[i]) * 1e6, 1)
                    for name, v in (
                        ("end", end),
                        ("wake", late),
                        ("read", read),
                        ("work", work),
                        ("cpu", cpu),
                        ("run_queue", queue),
                        ("off_cpu", off),
                        ("log", log_io),
                    )
                },
                "page_faults": int(faults[i]),
                "sleeps": int(ch["aux.sleeps"][i]),
            }
            for i in slowest
        ],
    }


def _steal_jiffies() -> tuple[int, int]:
    """(steal, total) CPU jiffies of the machine so far (``/proc/stat``; (0, 0) elsewhere)."""
    try:
        with open("/proc/stat") as f:
            fields = [int(v) for v in f.readline().split()[1:]]
    except (OSError, ValueError):
        return 0, 0
    return (fields[7] if len(fields) > 7 else 0), sum(fields[:8])


def _controlled_loop(
    rate_hz: float,
    duration_s: float,
    controller_name: str,
    settings: Any,
    watchdog_periods: float,
    emulator_cpus: frozenset[int] | None,
) -> dict[str, Any]:
    import gc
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
        cpus=emulator_cpus,
    )
    emu = EmulatorProcess(config, start_timeout_s=60.0)
    load = os.getloadavg()[0]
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
            collections0 = sum(s["collections"] for s in gc.get_stats())
            steal0, total0 = _steal_jiffies()
            summary = run(controller, emu.port, options)
            steal1, total1 = _steal_jiffies()
            collections = sum(s["collections"] for s in gc.get_stats()) - collections0
        finally:
            report = emu.stop()
        breakdown = _breakdown(log_path, 1.0 / rate_hz, summary.deadline_misses)
    return {
        "p50_us": summary.lateness_p50_us,
        "p99_us": summary.lateness_p99_us,
        "misses": summary.deadline_misses,
        "ticks": summary.ticks,
        "miss_rate_upper95": _miss_rate_upper95(summary.deadline_misses, summary.ticks),
        "samples": summary.samples,
        "ticks_without_sample": summary.ticks_without_sample,
        "stop_reason": summary.stop_reason.value,
        "fifo": summary.realtime.fifo,
        "memory_locked": summary.realtime.memory_locked,
        "affinity": None
        if summary.realtime.affinity is None
        else sorted(summary.realtime.affinity),
        "emulator_affinity": None if emulator_cpus is None else sorted(emulator_cpus),
        "gc_collections_during_run": collections,
        "steal_percent": 100.0 * (steal1 - steal0) / max(1, total1 - total0),
        "load_average_1min": load,
        "emulator_overruns": None if report is None else report.overruns,
        **breakdown,
    }


def _device_interrupts(cpus: list[int], path: str = "/proc/interrupts") -> dict[int, int]:
    """Device interrupts (numbered IRQ lines, not timer or IPIs) served so far by each CPU."""
    counts = dict.fromkeys(cpus, 0)
    try:
        with open(path) as f:
            header = f.readline().split()
            columns = [int(name[3:]) for name in header if name.startswith("CPU")]
            for line in f:
                label, _, rest = line.partition(":")
                if not label.strip().isdigit():
                    continue
                for cpu, value in zip(columns, rest.split()[: len(columns)], strict=False):
                    if cpu in counts and value.isdigit():
                        counts[cpu] += int(value)
    except OSError:
        pass
    return counts


def _cpu_split(pin: bool) -> tuple[frozenset[int] | None, frozenset[int] | None]:
    """(runner CPUs, emulator CPUs) when pinning and two or more CPUs are allowed.

    The runner gets the allowed CPU that has served the fewest device interrupts (on the
    2-vCPU VM this was measured on, every disk-completion interrupt and its block softirq went
    to CPU 1, and a runner pinned there woke up to 1.2 ms late while other helpers wrote to
    disk), the emulator the others.
    """
    if not pin or not hasattr(os, "sched_getaffinity"):
        return None, None
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) < 2:
        return None, None
    interrupts = _device_interrupts(cpus)
    runner = min(cpus, key=lambda c: (interrupts[c], c))
    return frozenset({runner}), frozenset(c for c in cpus if c != runner)


def measure(
    *,
    duration_s: float,
    rates_hz: list[float],
    round_trips: int,
    controller: str | None,
    watchdog_periods: float = 25.0,
    pin: bool = True,
) -> dict[str, Any]:
    """Run every measurement and return the JSON-ready result."""
    from frictionlab.controller_registry import available_controllers
    from hw_io.emulator import EmulatorConfig, EmulatorProcess
    from hw_io.messages import TimeSyncRequest
    from hw_io.protocol import encode_frame
    from hw_io.realtime import RealtimeSettings

    if controller is None:
        controller = "pendulum-mpc" if "pendulum-mpc" in available_controllers() else "pendulum-lqg"
    runner_cpus, emulator_cpus = _cpu_split(pin)
    settings = RealtimeSettings(cpus=runner_cpus)
    load_start = os.getloadavg()[0]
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
        "load_average_1min_start": load_start,
        "load_average_1min": os.getloadavg()[0],
        "runner_cpus": None if runner_cpus is None else sorted(runner_cpus),
        "emulator_cpus": None if emulator_cpus is None else sorted(emulator_cpus),
    }
    for rate in rates_hz:
        bare = _bare_loop(rate, duration_s, settings)
        ctrl = _controlled_loop(
            rate, duration_s, controller, settings, watchdog_periods, emulator_cpus
        )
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
    pins = (
        "not pinned"
        if result["runner_cpus"] is None
        else f"runner on CPU {result['runner_cpus']}, emulator on {result['emulator_cpus']}"
    )
    print(
        f"rig_io benchmark (controller {result['controller']}, {pins}; load average "
        f"{result['load_average_1min_start']:.2f} at start, {result['load_average_1min']:.2f} "
        "at end)"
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
    print(
        "loop lateness   rate [Hz]  p50 [µs]  p99 [µs]  max [µs]  misses/ticks  rate<(95%)"
        "  ratio p99  goal    load  stop"
    )
    for row in result["loops"]:
        for key, label in (("bare", "bare loop"), ("controlled", "run+ctrl")):
            s = row[key]
            extra = ""
            if key == "controlled":
                goals = [row["goal_p99_within_1_5x"]] + (
                    [row["goal_zero_misses"]] if row["goal_zero_misses"] is not None else []
                )
                extra = f"{row['ratio_p99']:>9.2f}  {'met' if all(goals) else 'MISSED':<6}"
            else:
                extra = " " * 17
            stop = s.get("stop_reason", "")
            peak = s["max_us"] if key == "bare" else s["lateness_max_us"]
            print(
                f"  {label:<12} {row['rate_hz']:>10.0f} {s['p50_us']:>9.1f} {s['p99_us']:>9.1f}"
                f" {peak:>9.1f} {s['misses']:>6d}/{s['ticks']:<6d} {s['miss_rate_upper95']:>10.1e}  {extra}"
                f"{s['load_average_1min']:>6.2f}  {stop}"
            )
    print()
    print("where the time goes (run+ctrl, from its log; cpu = CPU time of read+work)")
    print(
        "  rate [Hz]  read p50/p99/max [µs]  work p50/p99/max [µs]  cpu p50/p99/max [µs]"
        "  no-sample ticks  emu missed  gc  faults  preempt  slept  steal %"
    )
    for row in result["loops"]:
        c = row["controlled"]
        cpu = "/".join(f"{v:.0f}" for v in c["cpu_p50_p99_max_us"])
        read = f"{c['read_p50_us']:.0f}/{c['read_p99_us']:.0f}/{c['read_max_us']:.0f}"
        work = f"{c['work_p50_us']:.0f}/{c['work_p99_us']:.0f}/{c['work_max_us']:.0f}"
        print(
            f"  {row['rate_hz']:>9.0f} {read:>21} {work:>22} {cpu:>20}"
            f" {c['ticks_without_sample']:>16d} {c['emulator_overruns']!s:>11}"
            f" {c['gc_collections_during_run']:>3d} {c['page_faults']:>7d}"
            f" {c['preemptions']:>8d} {c['ticks_that_slept']:>6d} {c['steal_percent']:>8.2f}"
        )
    print()
    print("deadline misses by cause (overrunning ticks in brackets)")
    for row in result["loops"]:
        c = row["controlled"]
        causes = ", ".join(
            f"{k} {v}" + (f" [{c['overruns_by_cause'][k]}]" if k in c["overruns_by_cause"] else "")
            for k, v in c["misses_by_cause"].items()
        )
        print(f"  {row['rate_hz']:>6.0f} Hz: {c['misses']} misses: {causes}")
        for t in c["slowest_ticks"][:3]:
            print(
                f"      slowest tick {t['tick']}: end {t['end_us']:.0f} µs = wake {t['wake_us']:.0f}"
                f" + read {t['read_us']:.0f} + work {t['work_us']:.0f} (cpu {t['cpu_us']:.0f},"
                f" run queue {t['run_queue_us']:.0f}, off cpu {t['off_cpu_us']:.0f} with"
                f" {t['sleeps']} sleeps; log before"
                f" {t['log_us']:.0f}; page faults {t['page_faults']})"
            )


def main(argv: list[str] | None = None) -> int:
    """Entry point: print the table (or JSON with ``--json``); returns 0."""
    parser = argparse.ArgumentParser(prog="rig_io", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--duration-s",
        type=float,
        default=10.0,
        help="per loop measurement [s] (10 s: 5000 ticks at 500 Hz, enough to bound a rare miss)",
    )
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
    parser.add_argument(
        "--no-pin",
        action="store_true",
        help="leave CPU affinity alone (default: the runner on the allowed CPU with the fewest "
        "device interrupts, the emulator on the others, when there are two or more)",
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    result = measure(
        duration_s=args.duration_s,
        rates_hz=args.rates_hz,
        round_trips=args.round_trips,
        controller=args.controller,
        watchdog_periods=args.watchdog_periods,
        pin=not args.no_pin,
    )
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        _print_table(result)
    return 0
