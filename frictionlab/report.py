"""The reproduction report: run the papers' reproductions and write one directory about them.

:func:`write_report` runs each reproduction (``frictionlab.reproductions.<name>.run``) with an
``artifacts`` dict, keeps going when one is missing or raises, and writes to the directory:

- ``index.html``: one self-contained page (inline CSS, figures embedded as PNG data) with, per
  reproduction, the paper's numbers beside ours, Riccati beside LMI, the scalar results, the
  figures and links to the replays; then the environment (date, machine, package versions);
- ``summary.json``: every result, status, error and file name;
- ``figures/*.png``: the figures (:mod:`viz.figures`) drawn from the results and artifacts;
- ``replays/*.html``: a static meshcat replay of each simulated trajectory (no server, no
  network).

Figures and replays are made from the artifacts by :mod:`frictionlab.report_assets`.
The reproductions to run are a parameter (:data:`REPRODUCTIONS` by default), so tests can pass
small fake ones. Nothing here reads files outside the installed packages.
"""

from __future__ import annotations

import enum
import importlib
import json
import logging
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from frictionlab.output import to_jsonable
from frictionlab.report_assets import Asset, figures_for, replays_for
from frictionlab.report_environment import Environment, capture_environment

logger = logging.getLogger(__name__)

Progress = Callable[[str], None]


@dataclass(frozen=True)
class Reproduction:
    """A reproduction the report can run.

    Attributes
    ----------
    name : str
        Short name (the CLI's ``reproduce NAME``).
    title : str
        Heading in the report.
    module : str
        Import path of the module with ``run(*, quick=False, artifacts=None) -> dict``.
    """

    name: str
    title: str
    module: str


#: The papers' reproductions, in report order.
REPRODUCTIONS: tuple[Reproduction, ...] = (
    Reproduction(
        "pendulum",
        "H∞ control of an inverted pendulum with dry friction (van der Linden & Lambrechts)",
        "frictionlab.reproductions.pendulum",
    ),
    Reproduction(
        "macha",
        "Sliding-mode and adaptive control of MACHA (Lucet, Liu, Mechbal & Vergé)",
        "frictionlab.reproductions.macha",
    ),
    Reproduction(
        "tora",
        "Nonlinear output regulation of the TORA (Pavlov, Janssen, van de Wouw & Nijmeijer)",
        "frictionlab.reproductions.tora",
    ),
    Reproduction(
        "mpc", "MPC with friction feedforward on the three rigs", "frictionlab.reproductions.mpc"
    ),
)


#: Top-level packages of this distribution: a missing module among them is a failure.
OUR_PACKAGES = frozenset(
    {"frictionlab", "lmi_design", "mpc", "plants", "controllers", "hw_io", "viz"}
)


class OutcomeStatus(enum.Enum):
    """How a reproduction went."""

    OK = "ok"
    #: ``run()`` raised; the error is in the report and the command exits non-zero.
    FAILED = "failed"
    #: The module is not installed (or not importable); reported with the reason.
    UNAVAILABLE = "unavailable"


@dataclass(frozen=True)
class ReproductionOutcome:
    """One reproduction's result, or why there is none.

    Attributes
    ----------
    reproduction : Reproduction
    status : OutcomeStatus
    result : dict
        ``run()``'s dict (empty unless ``OK``).
    artifacts : dict
        What ``run()`` put in its ``artifacts`` (trajectories, systems, solve times).
    error : str
        One-line reason for ``FAILED`` / ``UNAVAILABLE``.
    traceback : str
        The traceback of a ``FAILED`` run.
    duration_s : float
        Wall time of the run [s].
    """

    reproduction: Reproduction
    status: OutcomeStatus
    result: dict[str, Any] = field(default_factory=dict)
    artifacts: dict[str, Any] = field(default_factory=dict)
    error: str = ""
    traceback: str = ""
    duration_s: float = 0.0


@dataclass(frozen=True)
class ReportSummary:
    """What :func:`write_report` wrote.

    Attributes
    ----------
    directory : Path
    index_html, summary_json : Path
    outcomes : tuple of ReproductionOutcome
    assets : dict of str to tuple of Asset
        Figures and replays per reproduction name.
    problems : tuple of str
        Figures or replays that could not be made (the report still lists them).
    """

    directory: Path
    index_html: Path
    summary_json: Path
    outcomes: tuple[ReproductionOutcome, ...]
    assets: dict[str, tuple[Asset, ...]]
    problems: tuple[str, ...]

    @property
    def failed(self) -> tuple[str, ...]:
        """Names of the reproductions that raised."""
        return tuple(o.reproduction.name for o in self.outcomes if o.status is OutcomeStatus.FAILED)

    @property
    def exit_code(self) -> int:
        """0 when no reproduction raised, 1 otherwise (missing ones are reported, not fatal)."""
        return 1 if self.failed else 0


def find_reproduction(
    name: str, reproductions: Sequence[Reproduction] = REPRODUCTIONS
) -> Reproduction:
    """The reproduction called ``name``.

    Raises
    ------
    ValueError
        Naming the known reproductions.
    """
    for r in reproductions:
        if r.name == name:
            return r
    known = ", ".join(r.name for r in reproductions)
    raise ValueError(f"reproduction: expected one of {known}; got {name!r}")


def run_reproduction(
    reproduction: Reproduction, *, quick: bool = False, progress: Progress | None = None
) -> ReproductionOutcome:
    """Import and run one reproduction, turning every failure into an outcome.

    The reproduction's module not being installed, or a third-party package it needs missing,
    gives ``UNAVAILABLE`` with the reason; any other exception from the import (including a
    missing module of ours) or from ``run()`` gives ``FAILED`` with the traceback. Never raises
    (except ``KeyboardInterrupt``).
    """
    say = progress or (lambda _msg: None)
    try:
        module = importlib.import_module(reproduction.module)
    except ModuleNotFoundError as exc:
        missing = exc.name or ""
        if missing and reproduction.module.startswith(missing):
            reason = f"module {reproduction.module} is not installed"
        elif missing.split(".")[0] in OUR_PACKAGES:
            # One of our own modules missing is a broken install or a bug, not an option.
            return _failed(reproduction, exc, 0.0, say, "import failed")
        else:
            reason = f"importing {reproduction.module} needs {missing!r}, which is not installed"
        say(f"{reproduction.name}: not available ({reason})")
        return ReproductionOutcome(reproduction, OutcomeStatus.UNAVAILABLE, error=reason)
    except Exception as exc:  # a broken module is reported, the others still run
        return _failed(reproduction, exc, 0.0, say, "import failed")
    run = getattr(module, "run", None)
    if not callable(run):
        reason = f"{reproduction.module} has no run() function"
        say(f"{reproduction.name}: not available ({reason})")
        return ReproductionOutcome(reproduction, OutcomeStatus.UNAVAILABLE, error=reason)
    say(f"{reproduction.name}: running{' (quick)' if quick else ''} ...")
    artifacts: dict[str, Any] = {}
    start = time.perf_counter()
    try:
        result = run(quick=quick, artifacts=artifacts)
    except Exception as exc:  # reported in the page; the command exits non-zero at the end
        return _failed(reproduction, exc, time.perf_counter() - start, say, "run() raised")
    elapsed = time.perf_counter() - start
    if not isinstance(result, Mapping):
        err = TypeError(f"run() returned {type(result).__name__}, expected a dict")
        return _failed(reproduction, err, elapsed, say, "bad result")
    say(f"{reproduction.name}: done in {elapsed:.1f} s")
    return ReproductionOutcome(
        reproduction,
        OutcomeStatus.OK,
        result=dict(result),
        artifacts=artifacts,
        duration_s=elapsed,
    )


def _failed(
    reproduction: Reproduction, exc: BaseException, elapsed: float, say: Progress, what: str
) -> ReproductionOutcome:
    message = f"{what}: {type(exc).__name__}: {exc}"
    logger.error("reproduction %s failed: %s", reproduction.name, message)
    say(f"{reproduction.name}: FAILED ({message})")
    return ReproductionOutcome(
        reproduction,
        OutcomeStatus.FAILED,
        error=message,
        traceback="".join(traceback.format_exception(exc)),
        duration_s=elapsed,
    )


def summary_document(
    outcomes: Sequence[ReproductionOutcome],
    assets: Mapping[str, Sequence[Asset]],
    environment: Environment,
    *,
    quick: bool,
    problems: Sequence[str] = (),
) -> dict[str, Any]:
    """The JSON-ready content of ``summary.json``."""
    return to_jsonable(
        {
            "generator": "frictionlab reproduce all --report",
            "quick": quick,
            "environment": environment.as_dict(),
            "reproductions": {
                o.reproduction.name: {
                    "title": o.reproduction.title,
                    "status": o.status.value,
                    "duration_s": o.duration_s,
                    "error": o.error,
                    "result": o.result,
                    "artifacts": sorted(o.artifacts),
                    "figures": [
                        a.path for a in assets.get(o.reproduction.name, ()) if a.kind == "figure"
                    ],
                    "replays": [
                        a.path for a in assets.get(o.reproduction.name, ()) if a.kind == "replay"
                    ],
                }
                for o in outcomes
            },
            "problems": list(problems),
        }
    )


def write_report(
    directory: str | Path,
    *,
    reproductions: Sequence[Reproduction] = REPRODUCTIONS,
    quick: bool = False,
    progress: Progress | None = None,
    replay_fps: float = 30.0,
    max_replays_per_reproduction: int = 6,
) -> ReportSummary:
    """Run ``reproductions`` and write the report into ``directory`` (created if needed).

    Parameters
    ----------
    directory : str or Path
        Output directory; existing files of the same names are replaced.
    reproductions : sequence of Reproduction
        What to run, in order (default: the four of :data:`REPRODUCTIONS`).
    quick : bool
        Pass ``quick=True`` to every ``run()``.
    progress : callable, optional
        Receives one line per step (the CLI prints them).
    replay_fps : float
        Frame rate of the meshcat replays [1/s].
    max_replays_per_reproduction : int
        At most this many trajectories of one reproduction are replayed (each page carries the
        ~0.9 MB meshcat viewer).

    Returns
    -------
    ReportSummary
        ``exit_code`` is 1 if any reproduction raised; the report is complete either way.
    """
    from frictionlab.report_html import render_index

    say = progress or (lambda _msg: None)
    out = Path(directory)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    (out / "replays").mkdir(parents=True, exist_ok=True)
    outcomes = tuple(run_reproduction(r, quick=quick, progress=say) for r in reproductions)
    assets: dict[str, tuple[Asset, ...]] = {}
    problems: list[str] = []
    for outcome in outcomes:
        if outcome.status is not OutcomeStatus.OK:
            continue
        name = outcome.reproduction.name
        say(f"{name}: figures and replays ...")
        figs, fig_problems = figures_for(outcome, out)
        reps, rep_problems = replays_for(
            outcome, out, fps=replay_fps, max_replays=max_replays_per_reproduction
        )
        assets[name] = (*figs, *reps)
        problems += fig_problems + rep_problems
    environment = capture_environment()
    summary_path = out / "summary.json"
    document = summary_document(outcomes, assets, environment, quick=quick, problems=problems)
    summary_path.write_text(json.dumps(document, indent=2), encoding="utf-8")
    index_path = out / "index.html"
    index_path.write_text(
        render_index(outcomes, assets, environment, out, quick=quick, problems=problems),
        encoding="utf-8",
    )
    say(f"report written to {index_path}")
    return ReportSummary(
        directory=out,
        index_html=index_path,
        summary_json=summary_path,
        outcomes=outcomes,
        assets=assets,
        problems=tuple(problems),
    )
