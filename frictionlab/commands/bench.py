"""``frictionlab bench``: run a benchmark of ``frictionlab.benchmarks``, or list them.

Examples
--------
``frictionlab bench --list``
``frictionlab bench mpc --json``   runs ``frictionlab.benchmarks.mpc.main(["--json"])``
"""

from __future__ import annotations

import argparse
import ast
import importlib
import importlib.util
import pkgutil
import sys
from typing import Any

PACKAGE = "frictionlab.benchmarks"


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``bench`` and its options on the CLI's subparsers."""
    parser = subparsers.add_parser(
        "bench",
        help="run a performance benchmark (frictionlab bench --list shows them)",
        description=(
            "Run frictionlab.benchmarks.NAME.main(ARGS): a table against a peer measured in "
            "the same run (JSON with --json). Everything after NAME goes to the benchmark."
        ),
    )
    parser.add_argument("--list", action="store_true", help="list the available benchmarks")
    parser.add_argument("name", nargs="?", help="benchmark module name")
    parser.add_argument("args", nargs=argparse.REMAINDER, help="arguments for the benchmark")
    parser.set_defaults(func=run_bench)
    return parser


def available_benchmarks() -> dict[str, str]:
    """Benchmark module names with the first line of their docstring (read without importing)."""
    spec = importlib.util.find_spec(PACKAGE)
    if spec is None or not spec.submodule_search_locations:
        return {}
    found: dict[str, str] = {}
    for info in sorted(pkgutil.iter_modules(spec.submodule_search_locations), key=lambda m: m.name):
        if info.name.startswith("_") or info.ispkg:
            continue
        summary = ""
        mod_spec = importlib.util.find_spec(f"{PACKAGE}.{info.name}")
        if mod_spec is not None and mod_spec.origin and mod_spec.origin.endswith(".py"):
            try:
                with open(mod_spec.origin, encoding="utf-8") as f:
                    tree = ast.parse(f.read())
            except (OSError, SyntaxError):
                found[info.name] = "(unreadable)"
                continue
            # A benchmark is a module with a top-level main(argv); helper modules (e.g. a
            # section another benchmark runs) are not listed.
            if not any(isinstance(n, ast.FunctionDef) and n.name == "main" for n in tree.body):
                continue
            doc = ast.get_docstring(tree)
            summary = doc.strip().splitlines()[0] if doc else ""
        found[info.name] = summary
    return found


def run_bench(args: argparse.Namespace) -> int:
    """Run the command; the benchmark's own exit code, or 2 for an unknown name."""
    benchmarks = available_benchmarks()
    if args.list or not args.name:
        if not benchmarks:
            print("no benchmarks installed in frictionlab.benchmarks")
        for name, summary in benchmarks.items():
            print(f"{name:12s} {summary}")
        return 0 if args.list else 2
    if args.name not in benchmarks:
        known = ", ".join(benchmarks) or "none"
        print(
            f"frictionlab bench: unknown benchmark {args.name!r}; available: {known}",
            file=sys.stderr,
        )
        return 2
    module = importlib.import_module(f"{PACKAGE}.{args.name}")
    main = getattr(module, "main", None)
    if not callable(main):
        print(f"frictionlab bench: {PACKAGE}.{args.name} has no main(argv)", file=sys.stderr)
        return 2
    return int(main(list(args.args)) or 0)
