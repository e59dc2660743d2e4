"""``frictionlab reproduce``: reproduce a lab paper in simulation, or all of them into a report.

Examples
--------
``frictionlab reproduce pendulum``            the comparison table (paper beside ours)
``frictionlab reproduce tora --json``         the full result as JSON
``frictionlab reproduce all --report report`` every reproduction, written to ``report/``

Exit status: 1 if a reproduction raised (after everything else ran and, with ``--report``, was
written); 2 if the one reproduction asked for by name is not installed; 0 otherwise. With
``all``, a reproduction that is not installed is reported but does not fail the command.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

NAMES = ("pendulum", "macha", "tora", "mpc", "all")


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``reproduce`` and its options on the CLI's subparsers."""
    parser = subparsers.add_parser(
        "reproduce",
        help="reproduce a lab paper (pendulum, macha, tora, mpc) or all, optionally as a report",
        description=(
            "Run a paper's reproduction and print the paper's numbers beside ours. With "
            "'all --report DIR', run every reproduction and write index.html, summary.json, "
            "figures and meshcat replays to DIR; a reproduction that fails is reported there "
            "and makes the command exit with status 1 after the rest is written."
        ),
    )
    parser.add_argument("name", choices=NAMES, help="which reproduction ('all' for every one)")
    parser.add_argument("--report", metavar="DIR", type=Path, help="write the report to DIR")
    parser.add_argument("--json", action="store_true", help="print the result(s) as JSON")
    parser.add_argument("--quick", action="store_true", help="shorter runs (for a first look)")
    parser.set_defaults(func=run_reproduce)
    return parser


def _progress(message: str) -> None:
    # Progress goes to stderr so that --json output on stdout stays one JSON document.
    print(f"[reproduce] {message}", file=sys.stderr, flush=True)


def run_reproduce(args: argparse.Namespace) -> int:
    """Run the command; the exit status is described in the module docstring."""
    from frictionlab import report
    from frictionlab.output import print_json
    from frictionlab.report_tables import comparison_rows, format_comparison_text

    chosen = (
        list(report.REPRODUCTIONS)
        if args.name == "all"
        else [report.find_reproduction(args.name, report.REPRODUCTIONS)]
    )
    if args.report is not None:
        from frictionlab.commands.output_paths import check_output_folder

        check_output_folder(args.report, "--report")
        summary = report.write_report(
            args.report, reproductions=chosen, quick=args.quick, progress=_progress
        )
        if args.json:
            print_json(_load(summary))
        else:
            for o in summary.outcomes:
                extra = f": {o.error}" if o.error else ""
                print(f"{o.reproduction.name:10s} {o.status.value}{extra}")
            print(f"report: {summary.index_html}")
        for problem in summary.problems:
            print(f"warning: {problem}", file=sys.stderr)
        return _exit_status(args.name, [o.status for o in summary.outcomes])
    outcomes = [report.run_reproduction(r, quick=args.quick, progress=_progress) for r in chosen]
    if args.json:
        if args.name == "all":
            print_json({o.reproduction.name: _json_entry(o) for o in outcomes})
        elif outcomes[0].status is report.OutcomeStatus.OK:
            print_json(outcomes[0].result)
    else:
        for o in outcomes:
            print(f"== {o.reproduction.title} ==")
            if o.status is report.OutcomeStatus.OK:
                print(format_comparison_text(comparison_rows(o.result)))
            print()
    for o in outcomes:
        if o.status is not report.OutcomeStatus.OK:
            print(
                f"frictionlab reproduce: {o.reproduction.name} {o.status.value}: {o.error}",
                file=sys.stderr,
            )
    return _exit_status(args.name, [o.status for o in outcomes])


def _exit_status(name: str, statuses: list[Any]) -> int:
    from frictionlab.report import OutcomeStatus

    if OutcomeStatus.FAILED in statuses:
        return 1
    if name != "all" and OutcomeStatus.UNAVAILABLE in statuses:
        return 2
    return 0


def _json_entry(outcome: Any) -> dict[str, Any]:
    return {"status": outcome.status.value, "error": outcome.error, "result": outcome.result}


def _load(summary: Any) -> Any:
    import json

    return json.loads(summary.summary_json.read_text(encoding="utf-8"))
