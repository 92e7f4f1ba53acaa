"""retarget_cli.main: every error one line, with the documented exit code; only the command
being run is imported."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path

import pytest
import retarget_cli.inspect_cmd as inspect_cmd
from retarget_cli.main import (
    EXIT_BAD_INPUT,
    EXIT_WRITE_FAILED,
    SUBCOMMANDS,
    build_parser,
    main,
    one_line,
    requested_command,
)

from retarget.errors import InvariantError, ModelError, OutputWriteError, ValidationError


def test_one_line_joins_the_lines_of_a_message():
    assert (
        one_line("model.xml: compile error:\n  line 3: bad\n\n  line 4: worse\n")
        == "model.xml: compile error: | line 3: bad | line 4: worse"
    )
    assert one_line("plain") == "plain"


@pytest.mark.parametrize(
    "error, code, line",
    [
        (
            ModelError("m.xml: MuJoCo could not compile it:\nline 1\nline 2"),
            EXIT_BAD_INPUT,
            "retarget inspect: error: m.xml: MuJoCo could not compile it: | line 1 | line 2",
        ),
        (
            OutputWriteError("o.npz", "No space left on device"),
            EXIT_WRITE_FAILED,
            "retarget inspect: error: o.npz: cannot write: No space left on device; nothing was written",
        ),
        (
            InvariantError("qpos", "finite values", "NaN or infinite entries"),
            EXIT_BAD_INPUT,
            "retarget inspect: error: qpos: expected finite values, got NaN or infinite entries",
        ),
        (
            ValidationError("fps", "a positive frame rate", "0.0"),
            EXIT_BAD_INPUT,  # the former name
            "retarget inspect: error: fps: expected a positive frame rate, got 0.0",
        ),
        (
            OSError(errno.EIO, os.strerror(errno.EIO), "/mnt/x.bvh"),
            EXIT_WRITE_FAILED,
            "retarget inspect: error: /mnt/x.bvh: Input/output error",
        ),
    ],
)
def test_errors_become_one_line_and_their_exit_code(monkeypatch, capsys, error, code, line):
    def fail(args):
        raise error

    monkeypatch.setattr(inspect_cmd, "register", _register_with(fail))
    assert main(["inspect", "x.bvh"]) == code
    out, err = capsys.readouterr()
    assert err.splitlines() == [line] and out == ""


def _register_with(handler):
    """An `inspect` subcommand whose handler is `handler`."""

    def register(subparsers):
        parser = subparsers.add_parser("inspect")
        parser.add_argument("clip")
        parser.set_defaults(handler=handler)

    return register


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["run", "clip.bvh"], "run"),
        (["batch", "--workers", "2", "in", "out"], "batch"),
        (["--version"], None),
        ([], None),
        (["runn"], None),  # mistyped: every command, so argparse can list them
        (["-h", "validate"], "validate"),
    ],
)
def test_requested_command(argv, expected):
    assert requested_command(argv) == expected


def test_parser_for_one_command_has_only_that_command():
    parser = build_parser("run")
    sub = next(a for a in parser._actions if a.dest == "command")
    assert list(sub.choices) == ["run"]
    full = build_parser()
    assert list(next(a for a in full._actions if a.dest == "command").choices) == SUBCOMMANDS


def test_run_parser_does_not_import_validation():
    # scipy.signal (validation's filters) costs about a second of start-up; `run` without
    # --validate never uses it.
    code = (
        "import sys; from retarget_cli.main import build_parser; build_parser('run');"
        "print('retarget.validation.dynamic' in sys.modules, 'scipy.signal' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]


def test_mistyped_command_lists_every_command(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["runn"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'runn'" in err
    for name in SUBCOMMANDS:
        assert name in err


def test_an_invariant_broken_by_the_input_exits_2(tmp_path, capsys):
    # An MCAP clip is Z-up by Foxglove's convention: asking for Y breaks the reader's invariant.
    clip = Path(__file__).parent / "data" / "mixamo_free_frametransforms.mcap"
    out = tmp_path / "x.npz"
    assert main(["run", str(clip), "--up", "Y", "-o", str(out)]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert err.splitlines() == [
        "retarget run: error: up axis of an MCAP clip: expected Z (Foxglove's convention), got 'Y'"
    ]
    assert not out.exists()
