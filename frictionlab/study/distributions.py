"""Distributions and grids over study parameters.

A parameter entry in a spec is one of

- ``{dist = "uniform", low = a, high = b}``
- ``{dist = "normal", mean = m, std = s}`` (optionally ``low``/``high`` to truncate by rejection)
- ``{dist = "lognormal", median = m, sigma = s}`` (``sigma`` of the underlying normal)
- ``{dist = "choice", values = [...]}``
- ``{grid = [v1, v2, ...]}`` or ``{linspace = [start, stop, count]}`` — a grid axis
- a plain number — a fixed value.

Random entries are sampled per Monte-Carlo run; grid entries span a Cartesian product.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from frictionlab.study.errors import SpecError


@dataclass(frozen=True)
class Fixed:
    """A constant value."""

    value: float

    def sample(self, rng: np.random.Generator) -> float:
        return self.value


@dataclass(frozen=True)
class Uniform:
    """Uniform on [low, high]."""

    low: float
    high: float

    def sample(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(self.low, self.high))


@dataclass(frozen=True)
class Normal:
    """Normal(mean, std²), optionally truncated to [low, high] by rejection."""

    mean: float
    std: float
    low: float = -math.inf
    high: float = math.inf

    def sample(self, rng: np.random.Generator) -> float:
        for _ in range(1000):
            value = float(rng.normal(self.mean, self.std))
            if self.low <= value <= self.high:
                return value
        raise RuntimeError(
            f"truncated normal N({self.mean}, {self.std}²) on [{self.low}, {self.high}] "
            "rejected 1000 draws: the interval holds almost no mass"
        )


@dataclass(frozen=True)
class LogNormal:
    """Log-normal with the given median and log-standard deviation ``sigma``."""

    median: float
    sigma: float

    def sample(self, rng: np.random.Generator) -> float:
        return float(self.median * math.exp(rng.normal(0.0, self.sigma)))


@dataclass(frozen=True)
class Choice:
    """Uniform choice among ``values``."""

    values: tuple[Any, ...]

    def sample(self, rng: np.random.Generator) -> Any:
        return self.values[int(rng.integers(len(self.values)))]


@dataclass(frozen=True)
class Grid:
    """A grid axis: every value is used once per combination."""

    values: tuple[Any, ...]


Random = Fixed | Uniform | Normal | LogNormal | Choice
Entry = Random | Grid


def _number(key: str, entry: dict[str, Any], name: str) -> float:
    if name not in entry:
        raise SpecError(key, f"needs {name!r}; got keys {sorted(entry)}")
    value = entry[name]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise SpecError(key, f"{name!r} must be a finite number; got {value!r}")
    return float(value)


def parse_entry(key: str, entry: Any) -> Entry:
    """Turn one spec entry into a distribution or grid, with errors that name ``key``.

    Raises
    ------
    SpecError
        On an unknown distribution, missing or non-finite numbers, an empty grid or choice, or
        an interval with ``low >= high``.
    """
    if isinstance(entry, bool):
        raise SpecError(key, f"expected a number or a table; got {entry!r}")
    if isinstance(entry, int | float):
        if not math.isfinite(entry):
            raise SpecError(key, f"must be finite; got {entry!r}")
        return Fixed(float(entry))
    if isinstance(entry, str):
        return Choice((entry,))
    if not isinstance(entry, dict):
        raise SpecError(key, f"expected a number or a table; got {type(entry).__name__}")
    if "grid" in entry:
        values = entry["grid"]
        if not isinstance(values, list) or not values:
            raise SpecError(key, f"'grid' must be a non-empty list; got {values!r}")
        return Grid(tuple(values))
    if "linspace" in entry:
        spec = entry["linspace"]
        if not (isinstance(spec, list) and len(spec) == 3 and int(spec[2]) >= 1):
            raise SpecError(key, f"'linspace' must be [start, stop, count >= 1]; got {spec!r}")
        return Grid(tuple(float(v) for v in np.linspace(spec[0], spec[1], int(spec[2]))))
    kind = entry.get("dist")
    if kind == "uniform":
        low, high = _number(key, entry, "low"), _number(key, entry, "high")
        if not low < high:
            raise SpecError(key, f"uniform needs low < high; got low={low}, high={high}")
        return Uniform(low, high)
    if kind == "normal":
        mean, std = _number(key, entry, "mean"), _number(key, entry, "std")
        if std < 0:
            raise SpecError(key, f"normal needs std >= 0; got {std}")
        low = float(entry.get("low", -math.inf))
        high = float(entry.get("high", math.inf))
        if not low < high:
            raise SpecError(key, f"truncation needs low < high; got low={low}, high={high}")
        return Normal(mean, std, low, high)
    if kind == "lognormal":
        median, sigma = _number(key, entry, "median"), _number(key, entry, "sigma")
        if median <= 0 or sigma < 0:
            raise SpecError(key, f"lognormal needs median > 0, sigma >= 0; got {median}, {sigma}")
        return LogNormal(median, sigma)
    if kind == "choice":
        values = entry.get("values")
        if not isinstance(values, list) or not values:
            raise SpecError(key, f"'choice' needs a non-empty 'values' list; got {values!r}")
        return Choice(tuple(values))
    raise SpecError(
        key,
        f"unknown distribution {kind!r}; expected one of uniform, normal, lognormal, choice, "
        "or a 'grid'/'linspace' axis",
    )
