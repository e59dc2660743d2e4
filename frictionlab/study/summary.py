"""Summaries of a finished (or partly finished) study: distributions, worst cases, trade-offs."""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class MetricSummary:
    """Distribution of one metric for one controller over the finite values of its runs."""

    controller: str
    metric: str
    count: int
    median: float
    p90: float
    maximum: float
    minimum: float


@dataclass(frozen=True)
class WorstCase:
    """The run with the largest value of a metric, with the parameters that produced it."""

    controller: str
    metric: str
    value: float
    task_id: str
    parameters: Mapping[str, Any]
    design: Mapping[str, Any]


@dataclass(frozen=True)
class StudySummary:
    """Everything the CLI prints and the figures draw."""

    n_rows: int
    n_failed: int
    failures: tuple[tuple[str, str], ...]
    metrics: tuple[MetricSummary, ...]
    worst: tuple[WorstCase, ...]
    tradeoffs: Mapping[str, Mapping[str, list[tuple[float, float]]]]

    def as_dict(self) -> dict[str, Any]:
        from dataclasses import asdict

        return {
            "n_rows": self.n_rows,
            "n_failed": self.n_failed,
            "failures": [list(f) for f in self.failures],
            "metrics": [asdict(m) for m in self.metrics],
            "worst": [asdict(w) for w in self.worst],
            "tradeoffs": {k: dict(v) for k, v in self.tradeoffs.items()},
        }


def _prefixed(row: Mapping[str, Any], prefix: str) -> dict[str, Any]:
    return {k[len(prefix) :]: v for k, v in row.items() if k.startswith(prefix) and v is not None}


def _finite(values: Sequence[Any]) -> np.ndarray:
    arr = np.array([v for v in values if v is not None], dtype=float)
    return arr[np.isfinite(arr)]


def summarize(rows: Sequence[Mapping[str, Any]], metrics: Sequence[str]) -> StudySummary:
    """Summarise result rows (as :meth:`ResultStore.read` returns them).

    For every controller and metric: count, median, 90th percentile, min and max of the finite
    values; the worst run per (controller, metric) with its plant parameters and design; and
    for every swept numeric design option, the trade-off curve (option value → median metric).
    """
    ok = [r for r in rows if r.get("status") == "ok"]
    failed = [r for r in rows if r.get("status") != "ok"]
    by_controller: dict[str, list[Mapping[str, Any]]] = defaultdict(list)
    for row in ok:
        by_controller[row["controller"]].append(row)

    summaries: list[MetricSummary] = []
    worst: list[WorstCase] = []
    tradeoffs: dict[str, dict[str, list[tuple[float, float]]]] = {}
    for controller in sorted(by_controller):
        runs = by_controller[controller]
        for metric in metrics:
            values = _finite([r.get(metric) for r in runs])
            if values.size == 0:
                continue
            summaries.append(
                MetricSummary(
                    controller,
                    metric,
                    int(values.size),
                    float(np.median(values)),
                    float(np.percentile(values, 90)),
                    float(values.max()),
                    float(values.min()),
                )
            )
            candidates = [r for r in runs if r.get(metric) is not None and math.isfinite(r[metric])]
            top = max(candidates, key=lambda r: r[metric])
            worst.append(
                WorstCase(
                    controller,
                    metric,
                    float(top[metric]),
                    top["task_id"],
                    _prefixed(top, "param."),
                    _prefixed(top, "design."),
                )
            )
        design_keys = sorted({k for r in runs for k in _prefixed(r, "design.")})
        for key in design_keys:
            levels = sorted(
                {
                    float(r[f"design.{key}"])
                    for r in runs
                    if isinstance(r.get(f"design.{key}"), int | float)
                }
            )
            if len(levels) < 2:
                continue
            for metric in metrics:
                curve = []
                for level in levels:
                    vals = _finite([r.get(metric) for r in runs if r.get(f"design.{key}") == level])
                    if vals.size:
                        curve.append((level, float(np.median(vals))))
                if len(curve) >= 2:
                    tradeoffs.setdefault(f"{controller}:{key}", {})[metric] = curve
    return StudySummary(
        n_rows=len(rows),
        n_failed=len(failed),
        failures=tuple((r["task_id"], str(r.get("error"))) for r in failed),
        metrics=tuple(summaries),
        worst=tuple(worst),
        tradeoffs=tradeoffs,
    )


def format_table(summary: StudySummary) -> str:
    """A plain-text table of the metric distributions."""
    lines = [f"{'controller':<22} {'metric':<24} {'n':>5} {'median':>12} {'p90':>12} {'max':>12}"]
    for m in summary.metrics:
        lines.append(
            f"{m.controller:<22} {m.metric:<24} {m.count:>5} {m.median:>12.4g} {m.p90:>12.4g} {m.maximum:>12.4g}"
        )
    if summary.n_failed:
        lines.append(f"{summary.n_failed} task(s) failed; first: {summary.failures[0]}")
    return "\n".join(lines)
