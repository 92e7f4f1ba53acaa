"""Batch summary: exit codes, CSV / JSON files, the table."""

from __future__ import annotations

import csv
import json

import pytest

from retarget.batch.summary import columns, exit_code, format_table, to_json, write_summary

OK = {
    "clip": "a",
    "status": "ok",
    "frames": 10,
    "time_s": 0.5,
    "frames_per_s": 20.0,
    "skate_left_source_cm_s": 3.0,
    "skate_left_result_cm_s": 0.1,
    "skate_right_source_cm_s": 2.0,
    "skate_right_result_cm_s": 0.2,
    "error_pelvis_median_mm": 4.0,
    "error_pelvis_p95_mm": 9.0,
    "error_head_median_mm": 6.0,
    "error_head_p95_mm": 7.0,
    "outputs": {"a.npz": "00", "a.bvh": "11"},
}
FAILED = {
    "clip": "b",
    "status": "failed_validation",
    "frames": 5,
    "validation": "fail",
    "validation_failed": ["rollout", "speeds"],
    "message": "validation failed: rollout, speeds",
}
ERROR = {"clip": "c", "status": "error", "message": "c.bvh:3: unexpected end of HIERARCHY"}
SKIPPED_FAILED = {**FAILED, "clip": "d", "status": "skipped", "previous_status": "failed_validation"}
SKIPPED_OK = {**OK, "clip": "e", "status": "skipped", "previous_status": "ok"}


@pytest.mark.parametrize(
    "records, code",
    [
        ([OK], 0),
        ([OK, SKIPPED_OK], 0),
        ([OK, FAILED], 1),
        ([SKIPPED_FAILED], 1),
        ([OK, ERROR], 2),
        ([FAILED, ERROR], 2),
        ([ERROR, SKIPPED_FAILED], 2),
        ([], 0),
    ],
)
def test_exit_code_two_wins_over_one(records, code):
    assert exit_code(records) == code


def test_columns_fixed_ends_effector_errors_between():
    cols = columns([OK, FAILED])
    assert cols[:2] == ["clip", "status"] and cols[-1] == "outputs"
    assert cols.index("error_pelvis_median_mm") < cols.index("error_head_p95_mm") < cols.index("validation")


def test_summary_files_one_row_per_clip(tmp_path):
    records = [OK, FAILED, ERROR, SKIPPED_OK]
    csv_path, json_path = write_summary(tmp_path, records, elapsed_s=2.0)
    with open(csv_path, newline="") as stream:
        rows = list(csv.DictReader(stream))
    assert [r["clip"] for r in rows] == ["a", "b", "c", "e"]
    assert rows[0]["outputs"] == "a.npz;a.bvh" and rows[1]["validation_failed"] == "rollout;speeds"
    assert rows[2]["message"] == ERROR["message"] and rows[2]["frames"] == ""
    data = json.loads(json_path.read_text())
    assert data["counts"] == {"ok": 1, "failed_validation": 1, "error": 1, "skipped": 1}
    assert data["exit_code"] == 2 and data["frames_processed"] == 15 and len(data["clips"]) == 4
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.csv", "summary.json"]


def test_table_lists_failures_with_their_reason():
    text = format_table([OK, ERROR, SKIPPED_FAILED], elapsed_s=1.0)
    assert "c: error: c.bvh:3: unexpected end of HIERARCHY" in text
    assert "skipped (failed_validation)" in text
    assert "3 clips: 1 ok, 0 failed validation, 1 errors, 1 skipped" in text
    row_a = next(line for line in text.splitlines() if line.startswith("a "))
    assert "3.00->0.10" in row_a and "6.0" in row_a and "9.0" in row_a  # worst median, worst p95


def test_to_json_without_elapsed():
    assert to_json([OK])["elapsed_s"] is None
