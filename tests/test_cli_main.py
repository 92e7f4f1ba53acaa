"""retarget_cli.main: every error one line, with the documented exit code."""

from __future__ import annotations

import errno
import os

import pytest

import retarget_cli.inspect_cmd as inspect_cmd
from retarget.errors import ModelError, OutputWriteError
from retarget_cli.main import EXIT_BAD_INPUT, EXIT_WRITE_FAILED, main, one_line


def test_one_line_joins_the_lines_of_a_message():
    assert one_line("model.xml: compile error:\n  line 3: bad\n\n  line 4: worse\n") == \
        "model.xml: compile error: | line 3: bad | line 4: worse"
    assert one_line("plain") == "plain"


@pytest.mark.parametrize("error, code, line", [
    (ModelError("m.xml: MuJoCo could not compile it:\nline 1\nline 2"), EXIT_BAD_INPUT,
     "retarget inspect: error: m.xml: MuJoCo could not compile it: | line 1 | line 2"),
    (OutputWriteError("o.npz", "No space left on device"), EXIT_WRITE_FAILED,
     "retarget inspect: error: o.npz: cannot write: No space left on device; nothing was written"),
    (OSError(errno.EIO, os.strerror(errno.EIO), "/mnt/x.bvh"), EXIT_WRITE_FAILED,
     "retarget inspect: error: /mnt/x.bvh: Input/output error"),
])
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
