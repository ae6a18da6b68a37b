"""The ``platoonopt`` command line: a thin layer over the library.

Each subcommand lives in its own module exposing ``register(subparsers)``; the module's handler is
set as ``func`` on its parser and returns the exit status. Bad input is reported as one line on
stderr with exit status 2 and no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from platoonopt.errors import PlatoonoptError

#: Subcommand modules, in the order ``--help`` lists them.
SUBCOMMANDS: tuple[str, ...] = (
    "threshold",
    "build",
    "run",
    "compare",
    "validate",
    "sweep",
    "reproduce",
    "plot",
)


class OneLineErrorParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line and exit with status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineErrorParser(
        prog="platoonopt",
        description="Coordinated truck platooning at highway junctions, evaluated in closed-loop SUMO.",
    )
    from platoonopt import __version__

    parser.add_argument("--version", action="version", version=f"platoonopt {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineErrorParser)
    subparsers.required = True
    for name in SUBCOMMANDS:
        importlib.import_module(f"platoonopt.cli.{name}_cmd").register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except PlatoonoptError as exc:
        print(f"platoonopt {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"platoonopt {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader (``| head``) went away: stop quietly, as Unix tools do.
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
