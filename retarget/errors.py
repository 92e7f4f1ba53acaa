"""One exception hierarchy, rooted at `RetargetError`.

Every error the library raises on bad input derives from `RetargetError`; the CLI turns any of
them into one line on stderr and exit code 2. Messages say what was expected, what came, and,
where there is a choice, which names are valid.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path


def _names(valid: Iterable[str], limit: int = 40) -> str:
    valid = list(valid)
    shown = ", ".join(valid[:limit])
    return shown + (f", ... ({len(valid) - limit} more)" if len(valid) > limit else "")


class RetargetError(Exception):
    """Base of every error this package raises on bad input or impossible requests."""


class ParseError(RetargetError):
    """A file could not be read; names the file and, where known, the line."""

    def __init__(self, path: str | Path, message: str, line: int | None = None):
        self.path = str(path)
        self.line = line
        self.reason = message
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")


class BvhParseError(ParseError):
    """Malformed BVH input."""


class McapReadError(ParseError):
    """An MCAP file that cannot be read as skeletal motion."""


class ModelError(RetargetError):
    """An MJCF model that cannot be compiled or lacks what is needed."""


class JointMapError(RetargetError):
    """A joint map that cannot be found, parsed or applied."""

    def __init__(self, message: str, found: Iterable[str] | None = None):
        self.found = list(found) if found is not None else None
        if self.found is not None:
            message = f"{message}; joint names found: {_names(self.found)}"
        super().__init__(message)


class UnknownNameError(RetargetError):
    """A name (body, joint, effector, option value) that is not among the valid ones."""

    def __init__(self, kind: str, name: str, valid: Iterable[str]):
        self.kind = kind
        self.name = name
        self.valid = list(valid)
        super().__init__(f"unknown {kind} {name!r}; valid: {_names(self.valid)}")


class InvariantError(RetargetError):
    """Data that breaks a dataclass invariant (shape, dtype, finiteness, ranges).

    Not to be confused with the physics check `retarget validate`: that reports its findings in
    a `ValidationReport` and raises nothing for a motion that fails it.
    """

    def __init__(self, what: str, expected: str, actual: str):
        self.what = what
        self.expected = expected
        self.actual = actual
        super().__init__(f"{what}: expected {expected}, got {actual}")


#: The former name of `InvariantError`, kept for code that imports it.
ValidationError = InvariantError


class SolverInputError(InvariantError):
    """An IK problem with NaN/inf or inconsistent shapes."""


class UsageError(RetargetError):
    """A library object used out of order (a writer used outside its `with` block)."""


class ResourceMissingError(RetargetError):
    """A data file that should ship with the package is missing from the installation."""


class OutputPathError(RetargetError):
    """An output that cannot be written where asked (a folder, under a plain file, an unwritable
    folder, given twice, or the input itself); found before any work is done."""

    def __init__(self, path: str | Path, message: str):
        self.path = str(path)
        super().__init__(f"{self.path}: {message}")


class OutputWriteError(RetargetError):
    """Writing an output failed midway (disk full, quota, I/O error); nothing is left under its
    name. The CLI exits with `exit_code` (3) rather than 2: the input was fine."""

    exit_code = 3

    def __init__(self, path: str | Path, message: str):
        self.path = str(path)
        super().__init__(f"{self.path}: cannot write: {message}; nothing was written")
