"""The batch summary: one record per clip, as a table, `summary.csv` and `summary.json`."""

from __future__ import annotations

import csv
import io
import json
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

from .. import __version__
from ..atomic import atomic_write_text
from ..summary import FootGeometry, HingeJumps


class Status:
    """Values of a record's "status"."""

    OK = "ok"
    FAILED_VALIDATION = "failed_validation"
    ERROR = "error"
    SKIPPED = "skipped"


LEADING_COLUMNS: tuple[str, ...] = (
    "clip",
    "status",
    "previous_status",
    "frames",
    "fps",
    "time_s",
    "frames_per_s",
    "skate_left_source_cm_s",
    "skate_left_result_cm_s",
    "skate_right_source_cm_s",
    "skate_right_result_cm_s",
)
#: Foot figures from the result's geometry (`validation.foot_geometry`), the tool's beside the
#: source's ("source_" prefix), and hinge jumps; filled by `foot_geometry_fields`.
FOOT_GEOMETRY_FIGURES = (
    "touching_share",
    "skid_mean_cm_s",
    "skid_p95_cm_s",
    "drag_share",
    "contact_skid_median_cm",
    "contact_skid_p95_cm",
    "penetration_max_mm",
    "tilt_median_deg",
    "tilt_p95_deg",
)
FOOT_GEOMETRY_COLUMNS = (
    *(f"feet_{k}" for k in FOOT_GEOMETRY_FIGURES),
    *(f"source_feet_{k}" for k in FOOT_GEOMETRY_FIGURES),
    "feet_hover_over_1cm_share",
    "hinge_jumps",
    "hinge_jumps_source_still",
)
LEADING_COLUMNS = (*LEADING_COLUMNS, *FOOT_GEOMETRY_COLUMNS)
TRAILING_COLUMNS = ("solved_fraction", "validation", "validation_failed", "message", "source", "outputs")

EXIT_OK, EXIT_FAILED_VALIDATION, EXIT_UNREADABLE = 0, 1, 2


def foot_geometry_fields(geometry: FootGeometry, jumps: HingeJumps) -> dict:
    """The FOOT_GEOMETRY_COLUMNS of a run summary's foot geometry and hinge jumps."""
    out = {f"feet_{k}": geometry.result[k] for k in FOOT_GEOMETRY_FIGURES}
    out.update({f"source_feet_{k}": geometry.source[k] for k in FOOT_GEOMETRY_FIGURES})
    out["feet_hover_over_1cm_share"] = geometry.hover_over_1cm["share"]
    out["hinge_jumps"] = jumps.count
    out["hinge_jumps_source_still"] = jumps.source_still
    return out


def effective_status(record: dict) -> str:
    """The status a skipped clip had when it was made; otherwise its own status."""
    if record.get("status") == Status.SKIPPED:
        return record.get("previous_status", Status.OK)
    return record.get("status", Status.ERROR)


def exit_code(records: Sequence[dict]) -> int:
    """2 if some clip could not be processed, else 1 if some clip failed validation, else 0."""
    statuses = {effective_status(r) for r in records}
    if Status.ERROR in statuses:
        return EXIT_UNREADABLE
    if Status.FAILED_VALIDATION in statuses:
        return EXIT_FAILED_VALIDATION
    return EXIT_OK


def columns(records: Sequence[dict]) -> list[str]:
    """Fixed leading and trailing columns; effector errors (and anything else) in between, in
    order of first appearance."""
    fixed = set(LEADING_COLUMNS) | set(TRAILING_COLUMNS)
    middle = []
    for record in records:
        middle += [k for k in record if k not in fixed and k not in middle]
    return [*LEADING_COLUMNS, *middle, *TRAILING_COLUMNS]


def counts(records: Sequence[dict]) -> dict[str, int]:
    tally = Counter(r.get("status") for r in records)
    return {
        status: tally.get(status, 0) for status in (Status.OK, Status.FAILED_VALIDATION, Status.ERROR, Status.SKIPPED)
    }


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, dict):
        return ";".join(value)
    if isinstance(value, (list, tuple)):
        return ";".join(map(str, value))
    return str(value)


def to_csv(records: Sequence[dict]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    header = columns(records)
    writer.writerow(header)
    for record in records:
        writer.writerow([_cell(record.get(c)) for c in header])
    return buffer.getvalue()


def to_json(records: Sequence[dict], elapsed_s: float | None = None) -> dict:
    frames = sum(r.get("frames") or 0 for r in records if r.get("status") != Status.SKIPPED)
    return {
        "tool": f"retarget {__version__}",
        "counts": counts(records),
        "exit_code": exit_code(records),
        "elapsed_s": None if elapsed_s is None else round(elapsed_s, 3),
        "frames_processed": frames,
        "clips": list(records),
    }


def write_summary(out_dir: str | Path, records: Sequence[dict], elapsed_s: float | None = None) -> tuple[Path, Path]:
    """OUT_DIR/summary.csv and OUT_DIR/summary.json (atomic); returns their paths."""
    out_dir = Path(out_dir)
    csv_path, json_path = out_dir / "summary.csv", out_dir / "summary.json"
    atomic_write_text(csv_path, to_csv(records))
    atomic_write_text(json_path, json.dumps(to_json(records, elapsed_s), indent=1) + "\n")
    return csv_path, json_path


def _number(value, digits: int = 2) -> str:
    return "" if value is None else f"{value:.{digits}f}"


def _skate(record: dict, foot: str) -> str:
    src, res = record.get(f"skate_{foot}_source_cm_s"), record.get(f"skate_{foot}_result_cm_s")
    return "" if src is None else f"{src:.2f}->{res:.2f}"


def _worst_error(record: dict, stat: str) -> float | None:
    values = [v for k, v in record.items() if k.startswith("error_") and k.endswith(f"_{stat}_mm")]
    return max(values) if values else None


TABLE_HEADER = (
    "clip",
    "status",
    "frames",
    "time s",
    "frames/s",
    "skate L src->res cm/s",
    "skate R src->res cm/s",
    "err med mm",
    "err p95 mm",
    "validation",
)


def table_rows(records: Sequence[dict]) -> list[tuple[str, ...]]:
    """One row per clip: skate in the scaled source -> retargeted, and the worst effector's
    median and p95 error."""
    rows: list[tuple[str, ...]] = []
    for r in records:
        status = r.get("status", "")
        if status == Status.SKIPPED:
            status = f"skipped ({r.get('previous_status', Status.OK)})"
        rows.append(
            (
                r.get("clip", ""),
                status,
                _cell(r.get("frames")),
                _number(r.get("time_s")),
                _number(r.get("frames_per_s"), 0),
                _skate(r, "left"),
                _skate(r, "right"),
                _number(_worst_error(r, "median"), 1),
                _number(_worst_error(r, "p95"), 1),
                r.get("validation", ""),
            )
        )
    return rows


def failure_lines(records: Sequence[dict]) -> list[str]:
    return [
        f"{r['clip']}: {effective_status(r)}: {r.get('message', '')}"
        for r in records
        if effective_status(r) in (Status.ERROR, Status.FAILED_VALIDATION)
    ]


def totals_line(records: Sequence[dict], elapsed_s: float | None) -> str:
    c = counts(records)
    line = (
        f"{len(records)} clips: {c[Status.OK]} ok, {c[Status.FAILED_VALIDATION]} failed validation, "
        f"{c[Status.ERROR]} errors, {c[Status.SKIPPED]} skipped"
    )
    if elapsed_s is not None:
        frames = to_json(records)["frames_processed"]
        line += f" in {elapsed_s:.1f} s ({frames / max(elapsed_s, 1e-9):.0f} frames/s)"
    return line


def format_table(records: Sequence[dict], elapsed_s: float | None = None) -> str:
    """Plain-text table, the failures with their reasons, and the totals."""
    rows = [TABLE_HEADER, *table_rows(records)]
    widths = [max(len(row[i]) for row in rows) for i in range(len(TABLE_HEADER))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip() for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    failures = failure_lines(records)
    if failures:
        lines += ["", "failures:", *(f"  {f}" for f in failures)]
    lines += ["", totals_line(records, elapsed_s)]
    return "\n".join(lines)


def print_table(records: Sequence[dict], elapsed_s: float | None = None, file=None) -> None:
    """The table through rich when it is installed (and `file` is a terminal), else plain text."""
    import sys

    file = file or sys.stdout
    try:
        from rich.console import Console
        from rich.table import Table
    except ImportError:
        Console = None
    if Console is None or not getattr(file, "isatty", lambda: False)():
        print(format_table(records, elapsed_s), file=file)
        return
    console = Console(file=file)
    table = Table(*TABLE_HEADER, title="retarget batch")
    for row in table_rows(records):
        table.add_row(*row, style="red" if row[1] in (Status.ERROR,) else None)
    console.print(table)
    failures = failure_lines(records)
    if failures:
        console.print("failures:", style="bold")
        for line in failures:
            console.print(f"  {line}", markup=False, highlight=False)
    console.print(totals_line(records, elapsed_s))
