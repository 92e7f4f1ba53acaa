"""`OUT_DIR/manifest.json`: what a batch already produced, so that a second run can skip it.

Per clip name it stores the input's SHA-256, the digest of everything that shapes the outputs
(run options, formats, validation flag, MCAP settings, tool version, target MJCF and joint map
bytes), the outputs' SHA-256 and the clip's summary record. A clip is current when its input
and that digest are unchanged and every recorded output still exists with the same bytes.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..atomic import atomic_write_text
from ..errors import RetargetError

MANIFEST_NAME = "manifest.json"
MANIFEST_VERSION = 1
_CHUNK = 1 << 20


def file_sha256(path: str | Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        while chunk := stream.read(_CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


def settings_digest(settings: dict) -> str:
    """SHA-256 of a JSON-ready dict, independent of key order."""
    text = json.dumps(settings, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass
class Manifest:
    """The manifest of one output folder (mutable: updated as clips finish, saved atomically).

    entries: clip name -> {"source", "input_sha256", "settings_sha256", "outputs": {path
    relative to out_dir (POSIX): sha256}, "record": summary record}.
    """

    out_dir: Path
    entries: dict[str, dict] = field(default_factory=dict)

    @property
    def path(self) -> Path:
        return self.out_dir / MANIFEST_NAME

    @classmethod
    def load(cls, out_dir: str | Path) -> Manifest:
        """The folder's manifest, or an empty one when there is none yet."""
        out_dir = Path(out_dir)
        path = out_dir / MANIFEST_NAME
        if not path.is_file():
            return cls(out_dir)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise RetargetError(f"{path}: unreadable manifest ({exc}); delete it or use --force") from exc
        if not isinstance(data, dict) or data.get("manifest_version") != MANIFEST_VERSION:
            # Another layout: treat as empty rather than trusting fields we do not understand.
            return cls(out_dir)
        return cls(out_dir, dict(data.get("clips", {})))

    def save(self) -> None:
        payload = {"manifest_version": MANIFEST_VERSION, "tool": f"retarget {__version__}", "clips": self.entries}
        atomic_write_text(self.path, json.dumps(payload, indent=1, sort_keys=True) + "\n")

    def current_record(self, name: str, input_sha256: str, settings_sha256: str) -> dict | None:
        """The stored record of `name` if its outputs are up to date, else None."""
        entry = self.entries.get(name)
        if (
            not entry
            or entry.get("input_sha256") != input_sha256
            or entry.get("settings_sha256") != settings_sha256
            or not entry.get("outputs")
        ):
            return None
        for relative, digest in entry["outputs"].items():
            path = self.out_dir / relative
            if not path.is_file() or file_sha256(path) != digest:
                return None
        return entry.get("record")

    def record(
        self, name: str, source: str, input_sha256: str, settings_sha256: str, outputs: dict[str, str], record: dict
    ) -> None:
        self.entries[name] = {
            "source": source,
            "input_sha256": input_sha256,
            "settings_sha256": settings_sha256,
            "outputs": dict(outputs),
            "record": record,
        }

    def forget(self, name: str) -> None:
        self.entries.pop(name, None)
