"""`retarget` console command: a thin layer over the library.

Each subcommand lives in its own module `<name>_cmd.py` exposing `register(subparsers)`, which
adds a parser whose `handler(args) -> int` runs it. Any `RetargetError` becomes one line on
stderr and exit code 2. Only the module of the command being run is imported (the others pull in
scipy.signal, MuJoCo rollouts, ...: about a second of start-up); `retarget --help` and a
mistyped command import them all, to list every command. The console script runs `entry`:
`main` in the command's own process, with the garbage collector set for it (`collector.py`);
tests and scripts call `main` in theirs.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

# The commands draw nothing: without this, importing mujoco looks for an OpenGL library (GLFW)
# for its renderer, about 50 ms of every start. A value the user set is kept.
os.environ.setdefault("MUJOCO_GL", "disable")

from retarget import __version__  # noqa: E402
from retarget.errors import RetargetError  # noqa: E402

from . import collector  # noqa: E402

SUBCOMMANDS = ["inspect", "map", "run", "cleanup", "validate", "batch"]

#: Exit codes (README "Exit codes"): 0 done (validation passed), 1 validation failed, 2 bad
#: input or request (nothing was written), 3 an output could not be written (disk full, I/O
#: error; nothing was left behind), 130 interrupted.
EXIT_BAD_INPUT = 2
EXIT_WRITE_FAILED = 3


def one_line(text: str) -> str:
    """A message on one line: the lines of a multi-line one (a compiler's report) joined by ' | '."""
    return " | ".join(line.strip() for line in text.splitlines() if line.strip())


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Shows every option's default and keeps the description's line breaks."""


def add_command(subparsers, name: str, help: str, description: str | None = None) -> argparse.ArgumentParser:
    """Add a subcommand parser that lists defaults in its --help."""
    return subparsers.add_parser(name, help=help, description=description or help, formatter_class=HelpFormatter)


def requested_command(argv: list[str]) -> str | None:
    """The subcommand named by argv (the first word that is not an option), if it is one."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in SUBCOMMANDS else None
    return None


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser with every subcommand, or only `command`'s (the one being run)."""
    parser = argparse.ArgumentParser(
        prog="retarget",
        description="Retarget BVH and MCAP motion capture onto MuJoCo humanoids.",
        formatter_class=HelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"retarget {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in SUBCOMMANDS if command is None else [command]:
        importlib.import_module(f"{__package__}.{name}_cmd").register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(requested_command(argv))
    args = parser.parse_args(argv)
    collector.imports_done()
    try:
        return int(args.handler(args))
    except RetargetError as exc:
        print(f"retarget {args.command}: error: {one_line(str(exc))}", file=sys.stderr)
        return int(getattr(exc, "exit_code", EXIT_BAD_INPUT))
    except OSError as exc:  # the system refused a read or write no check foresaw (I/O error, disk full)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"retarget {args.command}: error: {where}{one_line(exc.strerror or str(exc))}", file=sys.stderr)
        return EXIT_WRITE_FAILED
    except KeyboardInterrupt:
        print(f"retarget {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (`retarget inspect --json | head`): stop quietly, as Unix tools do.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


def entry() -> int:
    """The `retarget` command as a process of its own (the console script, `python -m
    retarget_cli.main`): `main` with the garbage collector set for a short-lived process
    (`collector`)."""
    collector.own_process()
    return main()


if __name__ == "__main__":
    sys.exit(entry())
