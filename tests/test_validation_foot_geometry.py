"""The geometric foot measure on hand-made motions whose answers follow from their construction."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from validation_cases import FPS, FRAMES, MODELS, load, standing

from retarget.errors import InvariantError
from retarget.validation.foot_geometry import (
    DRAG_CM_S,
    JUMP_RAD,
    TOUCH_M,
    hinge_jumps,
    hover,
    measure_feet,
    measure_source_feet,
)


@pytest.fixture(params=sorted(MODELS))
def name(request):
    return request.param


def test_standing_still_touches_without_skid(name):
    m = measure_feet(load(name), standing(load(name)), FPS)
    f = m.figures
    assert f["touching_share"] == 1.0
    assert f["skid_mean_cm_s"] == pytest.approx(0.0, abs=1e-9)
    assert f["drag_share"] == 0.0
    assert f["contacts"] == 2  # one run per foot
    assert f["penetration_max_mm"] == pytest.approx(0.0, abs=1e-6)
    # qpos0 is the pose whose feet stand flat: no tilt, every frame but the last planted flat
    assert f["tilt_p95_deg"] == pytest.approx(0.0, abs=1e-6)
    assert f["flat_frames"] == 2 * (FRAMES - 1)


def test_feet_sliding_at_a_known_speed(name):
    model = load(name)
    qpos = standing(model)
    speed = 0.3  # m/s along x, both feet on the floor
    qpos[:, 0] += speed * np.arange(FRAMES) / FPS
    m = measure_feet(model, qpos, FPS)
    f = m.figures
    assert f["skid_mean_cm_s"] == pytest.approx(100 * speed, rel=1e-6)
    assert f["skid_p95_cm_s"] == pytest.approx(100 * speed, rel=1e-6)
    assert 100 * speed > DRAG_CM_S and f["drag_share"] == 1.0
    # one contact per foot, skidding (F-1) steps of speed / fps
    assert f["contact_skid_median_cm"] == pytest.approx(100 * speed * (FRAMES - 1) / FPS, rel=1e-6)
    assert np.all(m.skid_cm_s[-1] == 0.0)
    assert f["flat_frames"] == 0  # a dragged foot is not planted


def test_slow_slide_below_the_drag_speed(name):
    model = load(name)
    qpos = standing(model)
    qpos[:, 1] += 0.05 * np.arange(FRAMES) / FPS  # 5 cm/s sideways
    f = measure_feet(model, qpos, FPS).figures
    assert f["skid_mean_cm_s"] == pytest.approx(5.0, rel=1e-6)
    assert f["drag_share"] == 0.0


@pytest.mark.parametrize("height_m, touches", [(0.003, True), (0.008, False)])
def test_hovering_foot_touches_only_within_5_mm(name, height_m, touches):
    model = load(name)
    qpos = standing(model)
    qpos[:, 2] += height_m
    m = measure_feet(model, qpos, FPS)
    assert height_m < TOUCH_M if touches else height_m > TOUCH_M
    assert np.all(m.touching == touches)
    assert np.allclose(m.clearance_m, height_m, atol=1e-6)
    assert m.figures["touching_share"] == (1.0 if touches else 0.0)
    assert m.figures["penetration_max_mm"] == 0.0


def test_sunk_feet_give_their_depth(name):
    model = load(name)
    qpos = standing(model)
    qpos[:, 2] -= 0.004
    assert measure_feet(model, qpos, FPS).figures["penetration_max_mm"] == pytest.approx(4.0, abs=1e-6)


def _joint_column(model: mujoco.MjModel, joint: str) -> int:
    return int(model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)])


def test_tilted_sole_reads_its_angle():
    model = load("humanoid")
    qpos = standing(model)
    tilt = np.radians(10.0)
    qpos[:, _joint_column(model, "left_ankle_flexion")] = tilt  # a hinge of the foot body itself
    m = measure_feet(model, qpos, FPS)
    # lower the body so the tilted foot's lowest point is on the floor
    qpos[:, 2] -= m.clearance_m[0, 0]
    m = measure_feet(model, qpos, FPS)
    assert np.all(m.touching[:, 0])
    assert np.allclose(m.tilt_deg[:, 0], 10.0, atol=1e-6)
    assert np.all(m.flat[:-1, 0])  # stationary: planted, whatever its tilt
    assert np.allclose(m.tilt_deg[:, 1], 0.0, atol=1e-6)


def test_a_foot_rolling_over_its_heel_edge_does_not_skid():
    """A box sole turning about its own resting heel edge keeps that material edge in place."""
    model = load("humanoid")
    qpos = standing(model)
    col = _joint_column(model, "left_ankle_flexion")
    # tilt about the ankle hinge, then move the root so the heel edge stays where it was
    heel = np.array([0.075 - 0.13, 0.0, -0.055 - 0.025])  # foot-body coordinates of the heel's bottom edge
    data = mujoco.MjData(model)
    angles = np.linspace(0.0, np.radians(15.0), FRAMES)  # toe up, the sole turns about the heel
    anchor = None
    for f, a in enumerate(angles):
        qpos[f, col] = a
        data.qpos[:] = qpos[f]
        mujoco.mj_kinematics(model, data)
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "left_foot")
        point = data.xpos[body] + data.xmat[body].reshape(3, 3) @ heel
        anchor = point if anchor is None else anchor
        qpos[f, :3] -= point - anchor
    m = measure_feet(model, qpos, FPS)
    assert np.all(m.touching[:, 0])
    assert np.max(m.skid_cm_s[:, 0]) == pytest.approx(0.0, abs=0.05)  # cm/s


def test_source_points_measured_the_same_way():
    frames, fps = 100, 50.0
    heel = np.zeros((frames, 2, 3))
    heel[:, :, 2] = 0.08
    heel[:, 1, 1] = -0.2
    toe = heel + [0.15, 0.0, -0.05]
    # left foot planted; right foot slides at 10 cm/s, then hovers 8 mm up for the second half
    heel[:, 1, 0] += 0.10 * np.arange(frames) / fps
    toe[:, 1, 0] += 0.10 * np.arange(frames) / fps
    heel[50:, 1, 2] += 0.008
    toe[50:, 1, 2] += 0.008
    m = measure_source_feet(heel, toe, fps)
    assert np.all(m.touching[:, 0]) and np.all(m.touching[:50, 1]) and not m.touching[50:, 1].any()
    assert np.allclose(m.skid_cm_s[:49, 1], 10.0)
    assert np.allclose(m.skid_cm_s[:, 0], 0.0)
    assert m.figures["contacts"] == 2
    assert m.figures["contact_skid_p95_cm"] <= 10.0 * 50 / fps + 1e-9
    assert np.allclose(m.tilt_deg[:, 0], 0.0)


def test_source_tilt_is_the_heel_toe_pitch_off_its_planted_pitch():
    frames, fps = 40, 40.0
    heel = np.zeros((frames, 2, 3))
    heel[:, :, 2] = 0.08
    toe = heel + [0.2, 0.0, -0.05]
    toe[20:, 0, 2] += 0.2 * np.tan(np.radians(10.0))  # the left toe held 10 degrees up
    m = measure_source_feet(heel, toe, fps)
    assert np.allclose(m.tilt_deg[20:, 0], 10.0, atol=1e-6)


def test_hover_compares_the_result_to_the_source(name):
    model = load(name)
    qpos = standing(model)
    qpos[60:, 2] += 0.02  # 2 cm up for the second half
    result = measure_feet(model, qpos, FPS)
    heel = np.zeros((FRAMES, 2, 3))
    heel[:, 1, 1] = -0.2
    source = measure_source_feet(heel, heel + [0.15, 0, 0], FPS)  # the source stands throughout
    out = hover(result, source, 0.01)
    assert out["frames"] == 2 * 60
    assert out["max_mm"] == pytest.approx(20.0, abs=1e-6)
    assert out["first_frames"][0] == 60


def test_hinge_jumps_are_counted_with_the_source_step():
    model = load("humanoid")
    qpos = standing(model)
    col = _joint_column(model, "left_ankle_flexion")
    qpos[40:, col] += 0.5
    qpos[80:, col] -= 0.2  # below the threshold
    source = np.zeros(FRAMES - 1)
    out = hinge_jumps(model, qpos, source)  # the step from frame 39 to 40, the source still
    assert 0.2 < JUMP_RAD < 0.5
    assert out["count"] == 1 and out["source_still"] == 1
    assert out["largest"][0] == {"frame": 39, "joint": "left_ankle_flexion", "step_rad": 0.5, "source_step_rad": 0.0}
    source[39] = 0.45  # the source turns there too
    out = hinge_jumps(model, qpos, source)
    assert out["source_still"] == 0 and out["largest"][0]["source_step_rad"] == 0.45
    assert hinge_jumps(model, qpos)["source_still"] is None


def test_bad_input_is_named():
    model = load("humanoid")
    with pytest.raises(InvariantError, match="qpos"):
        measure_feet(model, np.zeros((3, model.nq + 1)), FPS)
    with pytest.raises(InvariantError, match="fps"):
        measure_feet(model, standing(model, 3), 0.0)
    with pytest.raises(InvariantError, match="heel_pos"):
        measure_source_feet(np.zeros((3, 3)), np.zeros((3, 3)), FPS)
