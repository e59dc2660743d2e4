"""The ``frictionlab`` command line.

Each subcommand lives in its own module ``frictionlab.commands.<name>`` exposing
``add_parser(subparsers)`` (which registers its arguments and sets ``func``) and imports its heavy
dependencies only when it runs. The CLI prints; the libraries log.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Sequence

from frictionlab import __version__

#: Subcommand modules, in the order ``--help`` lists them.
COMMANDS = ("reproduce", "design", "simulate", "emulate", "run", "view", "bench", "study")


class _OncePerMessage(logging.Filter):
    """Let each distinct warning through once; count the repeats for a closing line.

    The libraries log every inaccurate solve (that is honest and right for a log file); a user
    at the terminal needs to see each kind once, not a wall of identical lines.
    """

    def __init__(self) -> None:
        super().__init__()
        #: Per (logger name, message template): how many records came, and the first one's
        #: formatted message (the template filled with its arguments).
        self.repeats: dict[tuple[str, str], int] = {}
        self.first_message: dict[tuple[str, str], str] = {}

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno >= logging.ERROR:
            return True
        key = (record.name, str(record.msg))
        count = self.repeats.get(key, 0)
        self.repeats[key] = count + 1
        if count == 0:
            self.first_message[key] = _formatted(record)
        return count == 0

    def report(self) -> None:
        for key, count in self.repeats.items():
            if count > 1:
                print(
                    f"({key[0]}: a message like {self.first_message[key]!r} was repeated "
                    f"{count - 1} more times)",
                    file=sys.stderr,
                )


def _formatted(record: logging.LogRecord) -> str:
    """The record's message with its arguments filled in (the raw template if they don't fit)."""
    try:
        return record.getMessage()
    except (TypeError, ValueError):
        return str(record.msg)


def _package_errors() -> tuple[type[BaseException], ...]:
    """The exception base classes of frictionlab's packages (for one-line CLI errors)."""
    from controllers.errors import ControllerError
    from frictionlab.controller_registry import ControllerRegistryError
    from frictionlab.study.errors import StudyError
    from hw_io.errors import RigLinkError
    from lmi_design.errors import LmiDesignError
    from mpc.errors import MPCError
    from plants.errors import PlantError
    from viz.errors import VizError

    return (
        ControllerError,
        ControllerRegistryError,
        LmiDesignError,
        MPCError,
        PlantError,
        RigLinkError,
        StudyError,
        VizError,
    )


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every available subcommand."""
    parser = argparse.ArgumentParser(
        prog="frictionlab",
        description="Design and run controllers for mechanical rigs with dry friction.",
    )
    parser.add_argument("--version", action="version", version=f"frictionlab {__version__}")
    parser.add_argument(
        "-v", "--verbose", action="count", default=0, help="log more (-v info, -vv debug)"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"frictionlab.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"frictionlab.commands.{name}":
                raise
            continue
        module.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``frictionlab`` console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    level = {0: logging.WARNING, 1: logging.INFO}.get(args.verbose, logging.DEBUG)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    once = _OncePerMessage()
    handlers = list(logging.getLogger().handlers) if args.verbose < 2 else []
    for handler in handlers:
        handler.addFilter(once)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (ValueError, TypeError, OSError, *_package_errors()) as exc:
        # Bad input and the packages' own errors reach the user as one clear line, not a
        # traceback (exit 2; exit 1 is kept for "ran, but stopped/failed").
        if args.verbose >= 2:
            raise
        print(f"frictionlab {args.command}: error: {exc}", file=sys.stderr)
        return 2
    finally:
        for handler in handlers:
            handler.removeFilter(once)
        once.report()


if __name__ == "__main__":
    sys.exit(main())
