"""The run summary's foot geometry section: built from two measures, printed result beside source."""

from __future__ import annotations

import numpy as np
import pytest
from validation_cases import FPS, FRAMES, load, standing

from retarget.batch.summary import FOOT_GEOMETRY_COLUMNS, columns, foot_geometry_fields
from retarget.summary import HingeJumps, foot_geometry_summary, format_foot_geometry
from retarget.validation.foot_geometry import measure_feet, measure_source_feet


@pytest.fixture(scope="module")
def geometry():
    model = load("humanoid")
    qpos = standing(model)
    qpos[:, 0] += 0.3 * np.arange(FRAMES) / FPS  # the result drags both feet at 30 cm/s
    heel = np.zeros((FRAMES, 2, 3))
    heel[:, 1, 1] = -0.2
    source = measure_source_feet(heel, heel + [0.15, 0.0, 0.0], FPS)  # the source stands still
    return foot_geometry_summary(measure_feet(model, qpos, FPS), source)


def test_summary_holds_both_sides_and_the_hover(geometry):
    assert geometry.result["skid_mean_cm_s"] == pytest.approx(30.0, rel=1e-6)
    assert geometry.source["skid_mean_cm_s"] == 0.0
    assert geometry.hover_over_1cm["frames"] == 0


def test_text_shows_the_result_beside_the_source(geometry):
    text = "\n".join(format_foot_geometry(geometry))
    assert "skid mean 30.00 (source 0.00) cm/s" in text
    assert "dragging > 20 cm/s 100.0% (source 0.0%)" in text


def test_batch_columns_carry_the_figures(geometry):
    fields = foot_geometry_fields(geometry, HingeJumps(count=3, source_still=1, max_rad=0.5))
    assert set(fields) == set(FOOT_GEOMETRY_COLUMNS)
    assert fields["feet_skid_mean_cm_s"] == pytest.approx(30.0, rel=1e-6)
    assert fields["source_feet_skid_mean_cm_s"] == 0.0
    assert (fields["hinge_jumps"], fields["hinge_jumps_source_still"]) == (3, 1)
    header = columns([{"clip": "a", **fields}])
    assert header.index("feet_skid_mean_cm_s") < header.index("solved_fraction")
