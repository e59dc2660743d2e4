"""Device-side safety of the emulated rig, as firmware implements it.

The state machine, independent of time sources and transports (the emulator feeds it the device
clock ``t`` in seconds):

* **Disarmed** at power-up: actuators at zero, commands refused (reported, not latched).
* :meth:`DeviceSafety.on_arm` arms (and clears a latched fault) unless a soft limit is violated.
* **Watchdog**: armed and no *valid command frame* for longer than ``watchdog_timeout_s`` ⇒
  actuators to zero, disarmed, fault latched until the host re-arms. Nothing else (heartbeats,
  time syncs, garbage) feeds it. Between arming and the first command the host gets a longer
  grace, ``arm_grace_s``, to start its loop.
* **Soft limits** (track ends, angle limits; :attr:`plants.Rig.state_limits`): a state outside
  its range ⇒ e-stop: actuators to zero, disarmed, fault latched.
* Commands outside the actuator range are clipped (the amplifier saturates) and flagged
  :attr:`DeviceFlags.SATURATED` in the next sample.
* **Host heartbeat** (:mod:`hw_io.heartbeat`): once a host heartbeat has arrived, none for
  longer than ``host_lost_timeout_s`` ⇒ host lost, reported once, supervision off until the next
  heartbeat. Armed: actuators to zero, disarmed, fault latched. Disarmed: reported, not latched
  (nothing to make safe). ``Arm`` is refused while no heartbeat younger than that timeout has
  arrived. Commands do not feed this timer.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hw_io.heartbeat import HOST_LOST_TIMEOUT_S
from hw_io.messages import DeviceFlags, FaultCode, FaultReport

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SoftLimit:
    """A range a state must stay in while the rig runs.

    Attributes
    ----------
    state_index : int
        Index into the state vector.
    state_name : str
        Its name.
    lo, hi : float
        Allowed range, SI units of the state.
    unit : str
        The state's SI unit (``"rad"``, ``"m"``; ``""`` if not given), for messages.
    """

    state_index: int
    state_name: str
    lo: float
    hi: float
    unit: str = ""

    def violated_by(self, x: NDArray[np.float64]) -> bool:
        """Whether ``x[state_index]`` is outside ``[lo, hi]`` (or not finite)."""
        value = float(x[self.state_index])
        return not (self.lo <= value <= self.hi)


class DeviceSafety:
    """Arm state, command watchdog and soft limits of one device.

    Parameters
    ----------
    lo, hi : array_like, shape (n_actuators,)
        Actuator range.
    watchdog_timeout_s : float
        Longest allowed gap between valid commands while armed [s].
    soft_limits : sequence of SoftLimit
        Checked by :meth:`check`.
    arm_grace_s : float
        Longest wait for the first command after arming [s].
    host_lost_timeout_s : float
        Longest allowed gap between host heartbeats once the first has arrived [s].
    """

    def __init__(
        self,
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        *,
        watchdog_timeout_s: float,
        soft_limits: tuple[SoftLimit, ...] = (),
        arm_grace_s: float = 0.25,
        host_lost_timeout_s: float = HOST_LOST_TIMEOUT_S,
    ) -> None:
        self.lo = np.asarray(lo, dtype=float).reshape(-1)
        self.hi = np.asarray(hi, dtype=float).reshape(-1)
        if self.lo.shape != self.hi.shape or np.any(self.lo > self.hi):
            raise ValueError(f"actuator range must satisfy lo <= hi; got {self.lo}, {self.hi}")
        if not watchdog_timeout_s > 0:
            raise ValueError(f"watchdog_timeout_s must be > 0; got {watchdog_timeout_s!r}")
        self.watchdog_timeout_s = float(watchdog_timeout_s)
        if not arm_grace_s >= watchdog_timeout_s:
            raise ValueError(
                f"arm_grace_s must be >= watchdog_timeout_s ({watchdog_timeout_s}); got {arm_grace_s!r}"
            )
        self.arm_grace_s = float(arm_grace_s)
        if not host_lost_timeout_s > 0:
            raise ValueError(f"host_lost_timeout_s must be > 0; got {host_lost_timeout_s!r}")
        self.host_lost_timeout_s = float(host_lost_timeout_s)
        self.last_heartbeat_s = -math.inf
        self.host_supervised = False
        self.commanded_since_arm = False
        self.soft_limits = tuple(soft_limits)
        self.u = np.zeros_like(self.lo)
        self.armed = False
        self.latched: FaultCode | None = None
        self.estop = False
        self.saturated = False
        self.last_command_s = -math.inf

    @property
    def flags(self) -> DeviceFlags:
        """Current state as :class:`DeviceFlags`."""
        f = DeviceFlags.NONE
        if self.armed:
            f |= DeviceFlags.ARMED
        if self.latched is not None:
            f |= DeviceFlags.FAULT_LATCHED
        if self.estop:
            f |= DeviceFlags.ESTOP
        if self.saturated:
            f |= DeviceFlags.SATURATED
        return f

    def _zero(self) -> None:
        self.u = np.zeros_like(self.lo)
        self.armed = False

    def _latch(self, code: FaultCode, channel: int = 255, value: float = math.nan) -> FaultReport:
        self._zero()
        self.latched = code
        _log.warning(
            "device fault %s (channel %d, value %g): actuators zero", code.name, channel, value
        )
        return FaultReport(code, self.flags, channel, value)

    def on_heartbeat(self, t: float) -> None:
        """A host heartbeat arrived at ``t`` [s]: the host is alive (supervision starts)."""
        self.last_heartbeat_s = t
        self.host_supervised = True

    def host_deadline(self) -> float:
        """Device time [s] at which the host is declared lost (inf while not supervised)."""
        if not self.host_supervised:
            return math.inf
        return self.last_heartbeat_s + self.host_lost_timeout_s

    def next_deadline(self) -> float:
        """The earlier of the watchdog's and the host heartbeat's deadlines [s]."""
        return min(self.watchdog_deadline(), self.host_deadline())

    def on_arm(self, t: float, x: NDArray[np.float64]) -> FaultReport | None:
        """Arm and clear a latched fault; returns the report if refused.

        Refused (nothing changes but the report) when no host heartbeat arrived within
        ``host_lost_timeout_s`` (``HOST_LOST``, ``value`` = the age of the last one [s]) and
        latched when a soft limit is violated (``SOFT_LIMIT``).
        """
        heartbeat_age_s = t - self.last_heartbeat_s
        if not heartbeat_age_s <= self.host_lost_timeout_s:
            _log.warning("arm refused: no host heartbeat for %g s", heartbeat_age_s)
            return FaultReport(FaultCode.HOST_LOST, self.flags, 255, heartbeat_age_s)
        for i, lim in enumerate(self.soft_limits):
            if lim.violated_by(x):
                return self._latch(FaultCode.SOFT_LIMIT, i, float(x[lim.state_index]))
        self.latched = None
        self.estop = False
        self.saturated = False
        self.armed = True
        self.u = np.zeros_like(self.lo)
        self.last_command_s = t  # the grace runs from the moment of arming
        self.commanded_since_arm = False
        return None

    def on_disarm(self) -> None:
        """Actuators to zero; commands refused until re-armed (no fault)."""
        self._zero()

    def on_estop(self) -> FaultReport:
        """Emergency stop requested by the host."""
        self.estop = True
        return self._latch(FaultCode.ESTOP_REQUESTED)

    def on_command(self, t: float, values: tuple[float, ...]) -> FaultReport | None:
        """Apply a valid command frame at time ``t`` [s]; returns a report if it is refused."""
        if not self.armed:
            return FaultReport(FaultCode.COMMAND_WHILE_DISARMED, self.flags)
        if len(values) != self.u.size:
            return FaultReport(FaultCode.BAD_COMMAND, self.flags, 255, float(len(values)))
        u = np.asarray(values, dtype=float)
        clipped = np.clip(u, self.lo, self.hi)
        self.saturated = bool(np.any(clipped != u))
        self.u = clipped
        self.last_command_s = t
        self.commanded_since_arm = True
        return None

    def watchdog_deadline(self) -> float:
        """Device time [s] at which the watchdog trips if no command comes (inf if disarmed)."""
        if not self.armed:
            return math.inf
        limit = self.watchdog_timeout_s if self.commanded_since_arm else self.arm_grace_s
        return self.last_command_s + limit

    def check(self, t: float, x: NDArray[np.float64]) -> FaultReport | None:
        """Host heartbeat, watchdog and soft limits at time ``t`` [s] with true state ``x``."""
        if t > self.host_deadline():
            self.host_supervised = False  # one report per loss; the next heartbeat restarts it
            age_s = t - self.last_heartbeat_s
            if self.armed:
                return self._latch(FaultCode.HOST_LOST, 255, age_s)
            _log.info("host lost while disarmed (no heartbeat for %g s)", age_s)
            return FaultReport(FaultCode.HOST_LOST, self.flags, 255, age_s)
        if t > self.watchdog_deadline():
            return self._latch(FaultCode.WATCHDOG, 255, t - self.last_command_s)
        if self.latched is None:
            for i, lim in enumerate(self.soft_limits):
                if lim.violated_by(x) and (self.armed or np.any(self.u)):
                    self.estop = True
                    return self._latch(FaultCode.SOFT_LIMIT, i, float(x[lim.state_index]))
        return None
