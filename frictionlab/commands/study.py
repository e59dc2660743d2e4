"""``frictionlab study SPEC.toml``: a Monte-Carlo / sweep study, local or on Dask."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "study",
        help="run a design study (Monte-Carlo friction robustness, weight sweeps)",
        description="Run every task of a TOML study spec, writing results as tasks finish; "
        "an interrupted study resumes where it stopped.",
    )
    p.add_argument("spec", type=Path, help="study spec (TOML)")
    p.add_argument("--scheduler", help="address of an existing Dask scheduler (tcp://host:8786)")
    p.add_argument(
        "--workers",
        type=int,
        default=os.cpu_count() or 1,
        help="local worker processes (default: all cores; 1 runs in this process)",
    )
    p.add_argument("--out", type=Path, help="results folder (default: <spec name>-results)")
    p.add_argument("--retry-failed", action="store_true", help="run failed tasks again")
    p.add_argument("--chunk-size", type=int, help="tasks per chunk (default: automatic)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--figures", action="store_true", help="also write summary figures (PNG)")
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from frictionlab.output import print_json
    from frictionlab.study.execute import Progress, execute
    from frictionlab.study.runner import run_chunk
    from frictionlab.study.spec import load_spec
    from frictionlab.study.store import ResultStore
    from frictionlab.study.summary import format_table, summarize
    from frictionlab.study.tasks import expand

    spec = load_spec(args.spec)
    tasks = list(expand(spec))
    out = args.out or args.spec.with_name(f"{spec.name}-results")
    if args.out is not None:
        from frictionlab.commands.output_paths import check_output_folder

        check_output_folder(args.out, "--out")
    store = ResultStore(out, spec, n_tasks=len(tasks))
    done = store.finished_ids(include_failed=not args.retry_failed)
    todo = [t for t in tasks if t.task_id not in done]
    where = args.scheduler or (f"{args.workers} local worker(s)")
    print(
        f"study {spec.name!r} on {spec.rig}: {len(tasks)} tasks, {len(tasks) - len(todo)} "
        f"already done, {len(todo)} to run on {where}; results in {out}",
        file=sys.stderr,
    )

    def progress(p: Progress) -> None:
        width = 30
        filled = int(width * p.done / max(1, len(todo)))
        print(
            f"\r[{'#' * filled}{'.' * (width - filled)}] done {p.done} failed {p.failed} "
            f"remaining {p.remaining} ({p.elapsed_s:.0f} s)",
            end="",
            file=sys.stderr,
            flush=True,
        )

    try:
        execute(
            spec,
            todo,
            runner=run_chunk,
            workers=args.workers,
            scheduler=args.scheduler,
            chunk_size=args.chunk_size,
            on_rows=store.add_many,
            on_progress=progress,
        )
    finally:
        store.flush()
        print(file=sys.stderr)
    summary = summarize(store.read(), spec.metrics)
    if args.figures:
        from frictionlab.study.figures import write_figures

        for path in write_figures(summary, store.read(), out):
            print(f"wrote {path}", file=sys.stderr)
    if args.json:
        print_json(summary.as_dict())
    else:
        print(format_table(summary))
    return 1 if summary.n_failed else 0
