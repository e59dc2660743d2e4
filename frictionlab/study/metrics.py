"""Metrics of one simulated run, as pure functions of its time series.

All take the time vector ``t`` [s] and a signal (SI units) and look at the *tail* of the run —
the last ``tail_fraction`` of the time span — where a limit cycle or a static error has settled.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

TAIL_FRACTION = 0.3


def _tail(t: ArrayLike, signal: ArrayLike, tail_fraction: float) -> tuple[NDArray, NDArray]:
    t = np.asarray(t, dtype=float)
    signal = np.asarray(signal, dtype=float)
    if t.ndim != 1 or signal.shape[0] != t.shape[0]:
        raise ValueError(
            f"t and signal must have the same length; got {t.shape} and {signal.shape}"
        )
    if not 0 < tail_fraction <= 1:
        raise ValueError(f"tail_fraction must be in (0, 1]; got {tail_fraction}")
    start = t[0] + (1 - tail_fraction) * (t[-1] - t[0])
    mask = t >= start
    return t[mask], signal[mask]


def peak_to_peak(t: ArrayLike, signal: ArrayLike, tail_fraction: float = TAIL_FRACTION) -> float:
    """Peak-to-peak amplitude of ``signal`` over the tail (the limit-cycle size)."""
    _, tail = _tail(t, signal, tail_fraction)
    return float(np.ptp(tail))


def oscillation_period(
    t: ArrayLike, signal: ArrayLike, tail_fraction: float = TAIL_FRACTION, *, min_pp: float = 1e-6
) -> float:
    """Mean period [s] of the tail's oscillation from its upward mean crossings; NaN if none.

    A tail whose peak-to-peak is below ``min_pp`` (a stuck or settled run) has no period.
    """
    tt, tail = _tail(t, signal, tail_fraction)
    if np.ptp(tail) < min_pp:
        return float("nan")
    centred = tail - 0.5 * (tail.max() + tail.min())
    up = np.flatnonzero((centred[:-1] < 0) & (centred[1:] >= 0))
    if up.size < 2:
        return float("nan")
    # Linear interpolation of the crossing instants.
    frac = -centred[up] / (centred[up + 1] - centred[up])
    crossings = tt[up] + frac * (tt[up + 1] - tt[up])
    return float(np.mean(np.diff(crossings)))


def static_error(
    t: ArrayLike, signal: ArrayLike, reference: float, tail_fraction: float = TAIL_FRACTION
) -> float:
    """|mean of the tail − reference|, in the signal's unit."""
    _, tail = _tail(t, signal, tail_fraction)
    return float(abs(np.mean(tail) - reference))


def peak_abs(signal: ArrayLike) -> float:
    """max |signal| over the whole run."""
    return float(np.max(np.abs(np.asarray(signal, dtype=float))))


def limit_violations(signal: ArrayLike, low: float, high: float) -> int:
    """Number of samples outside [low, high]."""
    s = np.asarray(signal, dtype=float)
    return int(np.count_nonzero((s < low) | (s > high)))


#: Metric name → function of a :class:`frictionlab.study.runner.RunRecord`-like mapping with
#: ``t``, ``position``, ``reference``, ``u``, ``limited`` (signal, low, high) and ``extras``.
METRICS: dict[str, Callable[[Mapping[str, Any]], float]] = {
    "limit_cycle_pp_m": lambda r: peak_to_peak(r["t"], r["position"]),
    "limit_cycle_period_s": lambda r: oscillation_period(r["t"], r["position"]),
    "static_error_m": lambda r: static_error(r["t"], r["position"], r["reference"]),
    "peak_input": lambda r: peak_abs(r["u"]),
    "constraint_violations": lambda r: float(
        sum(limit_violations(s, lo, hi) for s, lo, hi in r["limited"])
    ),
    "mpc_solve_p99_us": lambda r: float(r["extras"].get("mpc_solve_p99_us", np.nan)),
    "gamma": lambda r: float(r["extras"].get("gamma", np.nan)),
}
