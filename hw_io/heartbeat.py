"""Heartbeats: the liveness of each end of the link, apart from commands and samples.

Two signals, each checked by the other end (``docs/protocol.md``, section 3):

* **Host → device.** The device announces in its :class:`hw_io.messages.Hello` the interval
  at which it expects host heartbeats and its host-lost timeout (the emulator's defaults:
  :data:`HOST_HEARTBEAT_INTERVAL_S` and :data:`HOST_LOST_TIMEOUT_S`). From a successful handshake
  until it closes the link the host sends a :class:`hw_io.messages.Heartbeat` at least that
  often, armed or not. A device that has received one and then hears none for its timeout
  declares the host lost (:attr:`hw_io.messages.FaultCode.HOST_LOST`): actuators to zero, disarmed, fault
  latched until the next arm. The device refuses ``Arm`` from a host whose last heartbeat is
  older than that. Commands do not count as heartbeats, and heartbeats do not feed the actuator
  watchdog: the watchdog (fed only by valid commands) guards the actuator at the loop's rate,
  the heartbeat guards the session, disarmed phases included.
* **Device → host.** The device answers every host heartbeat with its own, from its main loop
  after it has handled everything received before it. Samples can go on flowing from a timer
  interrupt while that loop is wedged; an unanswered heartbeat shows it. A host heartbeat left
  unanswered for :data:`DEVICE_UNRESPONSIVE_TIMEOUT_S` ⇒ the host stops
  (:attr:`hw_io.runner.StopReason.DEVICE_UNRESPONSIVE`).

:class:`HeartbeatSchedule` is the host's bookkeeping of both; it does no I/O and no timing of its
own (the caller passes the monotonic clock in ns).
"""

from __future__ import annotations

import math

#: Host heartbeat period [s] a device announces by default (the emulator's).
HOST_HEARTBEAT_INTERVAL_S = 0.1

#: Device: no host heartbeat for longer than this [s] ⇒ host lost (5 missed heartbeats); the
#: emulator's default announcement.
HOST_LOST_TIMEOUT_S = 0.5

#: A host refuses a device whose host-lost timeout is shorter than this many heartbeat
#: intervals (one late heartbeat would lose the host).
MIN_TIMEOUT_INTERVALS = 2.0

#: Host: a heartbeat unanswered for longer than this [s] ⇒ device unresponsive.
DEVICE_UNRESPONSIVE_TIMEOUT_S = 0.5

#: The heartbeat intervals a Hello may announce [s]: below 1 ms the host would heartbeat on every
#: poll of a 1 kHz loop; above 60 s a lost host would go unnoticed for minutes.
HEARTBEAT_INTERVAL_RANGE_S = (1e-3, 60.0)

#: The longest host-lost timeout a Hello may announce [s] (the wire field is u32 µs, 4295 s).
MAX_HOST_LOST_TIMEOUT_S = 600.0


def heartbeat_announcement_problem(interval_s: float, lost_s: float) -> str | None:
    """What is wrong with an announced heartbeat interval and host-lost timeout, or None.

    Parameters
    ----------
    interval_s : float
        Host heartbeat interval [s]; must lie in :data:`HEARTBEAT_INTERVAL_RANGE_S`.
    lost_s : float
        Host-lost timeout [s]; at least :data:`MIN_TIMEOUT_INTERVALS` intervals and at most
        :data:`MAX_HOST_LOST_TIMEOUT_S`.

    Returns
    -------
    str or None
        A sentence naming the value, what was expected and what arrived; None when both are
        acceptable.

    Examples
    --------
    >>> heartbeat_announcement_problem(0.1, 0.5) is None
    True
    >>> heartbeat_announcement_problem(1e-6, 2e-6)
    'heartbeat_interval_s must be finite and in [0.001, 60] s; got 1e-06'
    """
    lo, hi = HEARTBEAT_INTERVAL_RANGE_S
    if not (math.isfinite(interval_s) and lo <= interval_s <= hi):
        return f"heartbeat_interval_s must be finite and in [{lo:g}, {hi:g}] s; got {interval_s!r}"
    least = MIN_TIMEOUT_INTERVALS * interval_s
    if not (math.isfinite(lost_s) and least <= lost_s <= MAX_HOST_LOST_TIMEOUT_S):
        return (
            f"host_lost_timeout_s must be finite and in [{MIN_TIMEOUT_INTERVALS:g} x "
            f"heartbeat_interval_s = {least:g}, {MAX_HOST_LOST_TIMEOUT_S:g}] s; got {lost_s!r}"
        )
    return None


class HeartbeatSchedule:
    """When the host's next heartbeat is due, and how long the oldest one is unanswered.

    Parameters
    ----------
    interval_s : float or None
        Heartbeat period [s]; ``None`` sends none (a test of the device's host-lost rule).

    Attributes
    ----------
    sent, answered : int
        Host heartbeats sent, device heartbeats received.

    Examples
    --------
    >>> hb = HeartbeatSchedule(0.1)
    >>> hb.start(0)
    >>> hb.due(0)
    True
    >>> hb.on_sent(0); hb.due(50_000_000), hb.due(100_000_000)
    (False, True)
    >>> round(hb.unanswered_s(300_000_000), 6)
    0.3
    >>> hb.on_answer(); hb.unanswered_s(300_000_000)
    0.0
    """

    def __init__(self, interval_s: float | None = HOST_HEARTBEAT_INTERVAL_S) -> None:
        if interval_s is not None and not (math.isfinite(interval_s) and interval_s > 0):
            raise ValueError(
                f"interval_s must be a finite period > 0 s or None; got {interval_s!r}"
            )
        self.interval_ns = None if interval_s is None else round(interval_s * 1e9)
        self._next_ns: int | None = None
        self._unanswered_since_ns: int | None = None
        self.sent = 0
        self.answered = 0

    def set_interval(self, interval_s: float) -> None:
        """Heartbeat at least every ``interval_s`` [s] from now on (a device's announcement).

        The period becomes the shorter of the current one and ``interval_s``; a schedule made
        with ``None`` (no heartbeats) stays without. The next heartbeat is not delayed.
        """
        if not (math.isfinite(interval_s) and interval_s > 0):
            raise ValueError(f"interval_s must be a finite period > 0 s; got {interval_s!r}")
        if self.interval_ns is None:
            return
        new_ns = min(self.interval_ns, round(interval_s * 1e9))
        if self._next_ns is not None:
            self._next_ns -= self.interval_ns - new_ns
        self.interval_ns = new_ns

    def start(self, now_ns: int) -> None:
        """Begin heartbeating (after the handshake): the first one is due at ``now_ns``."""
        if self.interval_ns is not None:
            self._next_ns = now_ns

    def stop(self) -> None:
        """Send no more heartbeats (the device will declare the host lost)."""
        self._next_ns = None

    @property
    def running(self) -> bool:
        """Whether heartbeats are being sent."""
        return self._next_ns is not None

    def due(self, now_ns: int) -> bool:
        """Whether a heartbeat should be sent at ``now_ns`` [ns]."""
        return self._next_ns is not None and now_ns >= self._next_ns

    def on_sent(self, now_ns: int) -> None:
        """Record a heartbeat sent at ``now_ns`` [ns]; the next is due one interval later.

        The schedule stays on its grid; after a stall longer than an interval it restarts from
        ``now_ns`` instead of sending a burst.
        """
        self.sent += 1
        if self._unanswered_since_ns is None:
            self._unanswered_since_ns = now_ns
        if self._next_ns is not None and self.interval_ns is not None:
            self._next_ns += self.interval_ns
            if self._next_ns <= now_ns:
                self._next_ns = now_ns + self.interval_ns

    def on_answer(self) -> None:
        """Record a device heartbeat: every heartbeat sent so far counts as answered."""
        self.answered += 1
        self._unanswered_since_ns = None

    def unanswered_s(self, now_ns: int) -> float:
        """How long the oldest unanswered heartbeat has waited at ``now_ns`` [s] (0 if none)."""
        if self._unanswered_since_ns is None:
            return 0.0
        return max(0, now_ns - self._unanswered_since_ns) * 1e-9
