"""The report's files made from a reproduction's result and artifacts: figures and replays.

Figures are chosen from the artifacts by type and key (:func:`artifact_figure`):

- the result's ``comparison`` rows: paper vs ours (:func:`viz.figures.comparison_figure`);
- two or more trajectories of one rig: their cart positions on one axis;
- a trajectory whose key contains ``limit_cycle``: cart position and phase plot;
- a trajectory whose key contains ``disturbance``: force-disturbance response;
- any other trajectory (``t``, ``x``): time response;
- a ``control.StateSpace`` (e.g. a weighted closed loop): singular values;
- an array whose key contains ``solve`` or ends in ``_us``: solve-time histogram [µs].

Replays: each trajectory artifact (up to a cap) becomes a static meshcat page
(:func:`viz.replay.export_replay_html`). A figure or replay that cannot be made is returned as
a problem line; it never stops the report.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from frictionlab.report import ReproductionOutcome

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Asset:
    """A file written for a reproduction (figure or replay), relative to the report directory."""

    kind: str
    key: str
    path: str
    caption: str


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_").lower() or "item"


def _is_trajectory(value: Any) -> bool:
    return hasattr(value, "t") and hasattr(value, "x") and not isinstance(value, Mapping)


def _is_state_space(value: Any) -> bool:
    return all(hasattr(value, m) for m in ("A", "B", "C", "D")) and hasattr(value, "dt")


def _trajectories_by_rig(artifacts: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Trajectory artifacts grouped by rig (from ``meta["rig"]`` or the state names)."""
    from viz.replay import infer_rig

    groups: dict[str, dict[str, Any]] = {}
    for key, value in artifacts.items():
        if not _is_trajectory(value):
            continue
        meta = getattr(value, "meta", None) or {}
        rig = meta.get("rig") if isinstance(meta, Mapping) else None
        rig = rig or infer_rig(tuple(getattr(value, "state_names", ()) or ())) or "unknown"
        groups.setdefault(str(rig), {})[key] = value
    return groups


#: Figure for an artifact: ``draw(value, label, png_path)``.
_Draw = Callable[[Any, str, Path], Any]


def artifact_figure(key: str, value: Any) -> tuple[str, _Draw] | None:
    """Which figure an artifact gets (by its type and key), or ``None``."""
    import numpy as np

    from viz import figures

    if _is_trajectory(value):
        if "limit_cycle" in key:
            return "cart position and phase plot", lambda v, k, p: figures.limit_cycle_figure(
                v, title=k, path=p
            )
        if "disturbance" in key:
            return "response to a force disturbance", (
                lambda v, k, p: figures.disturbance_response_figure(v, title=k, path=p)
            )
        return "time response", lambda v, k, p: figures.time_response_figure(v, title=k, path=p)
    if _is_state_space(value):
        return "singular values", lambda v, k, p: figures.singular_value_figure(v, title=k, path=p)
    if isinstance(value, np.ndarray | list) and ("solve" in key or key.endswith("_us")):
        return "solve-time histogram [µs]", lambda v, k, p: figures.solve_time_histogram(
            np.asarray(v, dtype=float), label=k, title=k, path=p
        )
    return None


def figures_for(outcome: ReproductionOutcome, directory: Path) -> tuple[list[Asset], list[str]]:
    """Draw the figures of one reproduction; return the assets and what failed."""
    from frictionlab.report_tables import comparison_rows
    from viz import figures

    name = outcome.reproduction.name
    assets: list[Asset] = []
    problems: list[str] = []

    def attempt(key: str, caption: str, draw: _Draw, value: Any, label: str) -> None:
        rel = f"figures/{name}_{_slug(key)}.png"
        try:
            draw(value, label, directory / rel)
        except Exception as exc:  # one bad figure must not cost the report
            problems.append(f"{name}: figure {key!r} failed: {type(exc).__name__}: {exc}")
            logger.warning("%s", problems[-1])
            return
        assets.append(Asset("figure", key, rel, caption))

    rows = comparison_rows(outcome.result)
    if rows:
        attempt(
            "comparison",
            "Our numbers relative to the paper's (1 = equal).",
            lambda v, k, p: figures.comparison_figure(v, title=k, path=p),
            rows,
            f"{name}: paper vs ours",
        )
    for rig, runs in _trajectories_by_rig(outcome.artifacts).items():
        if len(runs) >= 2:
            attempt(
                f"{rig}_runs",
                f"The simulated {rig} runs side by side (cart position).",
                lambda v, k, p: figures.trajectory_comparison_figure(v, title=k, path=p),
                {k.replace("_", " "): v for k, v in runs.items()},
                f"{name}: the simulated {rig} runs",
            )
    for key, value in outcome.artifacts.items():
        choice = artifact_figure(key, value)
        if choice is not None:
            label = key.replace("_", " ")
            attempt(key, f"{label}: {choice[0]}.", choice[1], value, label)
    return assets, problems


def replays_for(
    outcome: ReproductionOutcome, directory: Path, *, fps: float, max_replays: int
) -> tuple[list[Asset], list[str]]:
    """Write a static meshcat replay per trajectory artifact, at least one per rig.

    The first run of every rig comes first, then the others in artifact order, until
    ``max_replays`` pages (or one per rig, if there are more rigs than that) are written.
    """
    from viz.replay import as_run_record, export_replay_html

    name = outcome.reproduction.name
    assets: list[Asset] = []
    problems: list[str] = []
    groups = _trajectories_by_rig(outcome.artifacts)
    firsts = [next(iter(runs)) for runs in groups.values()]
    rest = [k for runs in groups.values() for k in runs if k not in firsts]
    order = sorted(firsts, key=list(outcome.artifacts).index) + sorted(
        rest, key=list(outcome.artifacts).index
    )
    for key in order[: max(max_replays, len(firsts))]:
        value = outcome.artifacts[key]
        rel = f"replays/{name}_{_slug(key)}.html"
        try:
            record = as_run_record(value, source=key)
            export_replay_html(
                record, directory / rel, fps=fps, title=f"{name}: {key.replace('_', ' ')}"
            )
        except Exception as exc:  # a trajectory we cannot draw is listed, not fatal
            problems.append(f"{name}: replay {key!r} failed: {type(exc).__name__}: {exc}")
            logger.warning("%s", problems[-1])
            continue
        assets.append(Asset("replay", key, rel, f"{record.rig}, {record.duration_s:.1f} s"))
    return assets, problems
