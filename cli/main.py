"""`retarget` console command: a thin layer over the library.

Each subcommand lives in its own module `<name>_cmd.py` exposing `register(subparsers)`, which
adds a parser whose `handler(args) -> int` runs it. Any `RetargetError` becomes one line on
stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from retarget import __version__
from retarget.errors import RetargetError

SUBCOMMANDS = ["inspect", "map", "run", "cleanup", "validate", "batch"]


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Shows every option's default and keeps the description's line breaks."""


def add_command(subparsers, name: str, help: str, description: str | None = None) -> argparse.ArgumentParser:
    """Add a subcommand parser that lists defaults in its --help."""
    return subparsers.add_parser(name, help=help, description=description or help, formatter_class=HelpFormatter)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="retarget",
        description="Retarget BVH and MCAP motion capture onto MuJoCo humanoids.",
        formatter_class=HelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"retarget {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in SUBCOMMANDS:
        importlib.import_module(f"{__package__}.{name}_cmd").register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except RetargetError as exc:
        print(f"retarget {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"retarget {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (`retarget inspect --json | head`): stop quietly, as Unix tools do.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


if __name__ == "__main__":
    sys.exit(main())
