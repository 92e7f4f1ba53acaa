"""The JSON form of a report."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from validation_cases import FPS, load, planted, standing

from retarget.errors import InvariantError
from retarget.validation import ValidationConfig, Verdict, to_json, validate


def test_json_has_verdict_every_check_and_no_nan():
    model = load("humanoid")
    qpos = standing(model, 30)
    qpos[:, 2] -= 0.1
    report = validate(model, qpos, FPS, planted(30), ValidationConfig())
    payload = to_json(report)
    text = json.dumps(payload, allow_nan=False)
    back = json.loads(text)
    assert back["verdict"] == "fail" and "floor_penetration" in back["failed"]
    assert {c["name"] for c in back["checks"]} == {
        "floor_penetration",
        "self_penetration",
        "floating",
        "foot_skate",
        "joint_limits",
        "speeds",
        "root_residual",
        "torque_limits",
        "rollout",
        "tracking",
        "assistance",
        "actuator_saturation",
    }
    assert len(back["kinematic"]["per_frame"]["penetration_m"]) == 30
    assert np.allclose(back["kinematic"]["per_frame"]["penetration_m"], 0.1)
    for section in ("kinematic", "dynamic", "rollout"):
        assert back[section]["summary"]
    assert "per_frame" not in to_json(report, per_frame=False)["kinematic"]


def test_skipped_rollout_is_reported_as_skipped():
    model = load("humanoid")
    report = validate(model, standing(model, 10), FPS, planted(10), ValidationConfig().without_rollout())
    rollout = [c for c in to_json(report)["checks"] if c["name"] == "rollout"][0]
    assert rollout["skipped"] and rollout["passed"]
    assert report.rollout is None and report.verdict is Verdict.PASS and report.passed


def test_verdict_is_an_enum_whose_json_is_the_plain_string():
    model = load("humanoid")
    report = validate(model, standing(model, 10), FPS, planted(10), ValidationConfig().without_rollout())
    payload = to_json(report, per_frame=False)
    assert type(payload["verdict"]) is str and payload["verdict"] == "pass"
    assert json.loads(json.dumps(payload))["verdict"] == "pass"
    assert f"{Verdict.FAIL}" == "fail" and Verdict("fail") is Verdict.FAIL
    failed = dataclasses.replace(report, verdict="fail")  # a plain string is taken as the enum
    assert failed.verdict is Verdict.FAIL and not failed.passed
    for wrong in ("error", "passed", None):
        with pytest.raises(InvariantError, match="ValidationReport.verdict"):
            dataclasses.replace(report, verdict=wrong)


def test_per_frame_metrics_are_one_value_per_frame():
    from retarget.validation import per_frame_metrics

    model = load("humanoid")
    report = validate(model, standing(model, 12), FPS, planted(12), ValidationConfig().without_rollout())
    series = per_frame_metrics(report)
    assert "residual_force" in series and "left_foot_height_m" in series
    assert all(np.shape(v) == (12,) for v in series.values())
