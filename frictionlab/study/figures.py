"""Figures of a study: metric distributions per controller and trade-off curves (PNG)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from frictionlab.study.summary import StudySummary


def write_figures(
    summary: StudySummary, rows: Sequence[Mapping[str, Any]], folder: str | Path
) -> list[Path]:
    """Write one box plot per metric (controllers side by side) and one plot per trade-off.

    Returns
    -------
    list of Path
        The PNG files written into ``folder``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    ok = [r for r in rows if r.get("status") == "ok"]
    controllers = sorted({r["controller"] for r in ok})
    for metric in sorted({m.metric for m in summary.metrics}):
        data = []
        for c in controllers:
            vals = np.array(
                [r[metric] for r in ok if r["controller"] == c and r.get(metric) is not None],
                dtype=float,
            )
            data.append(vals[np.isfinite(vals)])
        fig, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
        ax.boxplot(data, tick_labels=controllers)
        ax.set_ylabel(metric)
        ax.set_title(f"{metric} over {sum(len(d) for d in data)} runs")
        path = folder / f"distribution_{metric}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    for name, curves in summary.tradeoffs.items():
        fig, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
        for metric, curve in curves.items():
            xs, ys = zip(*curve, strict=True)
            ax.plot(xs, ys, marker="o", label=metric)
        ax.set_xlabel(name.split(":", 1)[1])
        ax.set_ylabel("median of the metric")
        ax.set_title(f"trade-off: {name}")
        ax.legend()
        path = folder / f"tradeoff_{name.replace(':', '_')}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    return written
