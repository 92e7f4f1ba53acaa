"""Support planning: bases per frame, one planted pose per contact phase, blended swing targets."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from retarget.planting import MAX_DRIFT_M, MAX_TURN_RAD, blend_toward_planted, plan_support, split_drifting_phases
from retarget.result import Support

FRAMES = 40


def walk_contacts() -> np.ndarray:
    contacts = np.zeros((FRAMES, 2), bool)
    contacts[0:15, 0] = True  # left stance
    contacts[10:30, 1] = True  # right lands at 10 (double support 10-14), left lifts at 15
    contacts[25:40, 0] = True  # left lands again at 25 (double support 25-29)
    return contacts


def sliding_feet(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    pos = np.zeros((FRAMES, 2, 3))
    pos[:, :, 0] = np.linspace(0.0, 0.4, FRAMES)[:, None]  # slides forward 1 cm per frame
    pos[:, 1, 1] = -0.2
    pos[:, :, 2] = 0.09 + 0.003 * rng.standard_normal((FRAMES, 2))
    yaw = 0.1 + 0.02 * rng.standard_normal((FRAMES, 2))
    pitch = 0.05 * rng.standard_normal((FRAMES, 2))
    quat = Rotation.from_euler("zy", np.stack([yaw, pitch], -1).reshape(-1, 2)).as_quat(scalar_first=True)
    return pos, quat.reshape(FRAMES, 2, 4)


def test_support_codes_and_base_follow_the_contacts():
    pos, quat = sliding_feet()
    plan = plan_support(walk_contacts(), pos, quat, np.array([0.08, 0.08]), np.tile([1.0, 0, 0, 0], (2, 1)))
    assert plan.support[5] == Support.LEFT and plan.base_foot[5] == 0
    assert plan.support[12] == Support.BOTH and plan.base_foot[12] == 0  # left was planted first
    assert plan.support[20] == Support.RIGHT and plan.base_foot[20] == 1
    assert plan.support[27] == Support.BOTH and plan.base_foot[27] == 1  # right was planted first now
    assert plan.support[35] == Support.LEFT
    assert [len(p) for p in plan.phases] == [2, 1]


def test_planted_pose_is_constant_flat_and_on_the_floor_for_the_whole_phase():
    pos, quat = sliding_feet()
    plan = plan_support(walk_contacts(), pos, quat, np.array([0.08, 0.07]), np.tile([1.0, 0, 0, 0], (2, 1)))
    for foot, (start, end) in ((0, (0, 15)), (1, (10, 30)), (0, (25, 40))):
        held = plan.planted_pos[start:end, foot]
        np.testing.assert_array_equal(held, np.broadcast_to(held[0], held.shape))
        assert held[0, 2] == [0.08, 0.07][foot]
        np.testing.assert_allclose(held[0, :2], pos[start:end, foot, :2].mean(axis=0), atol=1e-12)
        turned = Rotation.from_quat(plan.planted_quat[start, foot], scalar_first=True)
        tilt = np.degrees(np.arccos(np.clip(turned.apply([0, 0, 1])[2], -1, 1)))
        assert tilt < 1e-6  # sole flat: only a turn about the vertical is kept
        yaw = turned.as_euler("zyx")[0]
        assert abs(yaw - 0.1) < 0.02  # the phase's mean heading (noise 0.02 rad per frame)
    assert np.all(np.isnan(plan.planted_pos[15:25, 0]))


def test_without_a_rest_pose_the_phase_mean_pose_is_kept():
    pos, quat = sliding_feet(seed=2)
    plan = plan_support(walk_contacts(), pos, quat)
    np.testing.assert_allclose(plan.planted_pos[0, 0, 2], pos[0:15, 0, 2].mean(), atol=1e-12)
    mean = Rotation.from_quat(quat[0:15, 0], scalar_first=True).mean()
    got = Rotation.from_quat(plan.planted_quat[0, 0], scalar_first=True)
    assert (got * mean.inv()).magnitude() < 1e-9


def test_swing_targets_arrive_exactly_at_the_planted_pose_without_a_jump():
    pos, quat = sliding_feet()
    plan = plan_support(walk_contacts(), pos, quat, np.array([0.08, 0.08]), np.tile([1.0, 0, 0, 0], (2, 1)))
    target, target_quat = blend_toward_planted(pos[:, 0], quat[:, 0], plan, foot=0, blend_frames=4)
    np.testing.assert_allclose(target[0:15], plan.planted_pos[0:15, 0], atol=0.0)
    np.testing.assert_allclose(target[25:40], plan.planted_pos[25:40, 0], atol=0.0)
    np.testing.assert_allclose(target[20], pos[20, 0], atol=0.0)  # mid-swing: the free target
    steps = np.linalg.norm(np.diff(target, axis=0), axis=1)
    free_steps = np.linalg.norm(np.diff(pos[:, 0], axis=0), axis=1)
    # Around landing and take-off the eased target never jumps more than the free motion plus
    # a share of the planted offset spread over the blend window.
    offset = np.linalg.norm(plan.planted_pos[25, 0] - pos[24, 0])
    assert steps[14:25].max() <= free_steps.max() + offset / 2 + 1e-9
    assert np.all(np.isfinite(target_quat)) and np.allclose(np.linalg.norm(target_quat, axis=1), 1.0)


def test_a_take_off_turns_the_foot_about_its_toe_edge_and_keeps_both_ends_down():
    """The left foot lifts at frame 15 while the source's foot is yawed 0.3 rad and pitched
    0.4 rad (heel up). Given its toe edge (two sole points 8 cm apart across the foot), the
    first frame after the plant holds both ends of that edge where the plant had them and turns
    only about the edge (its pitch); given one toe point, only that point is held and the foot
    also yaws about it, swinging the edge's other end over the floor."""
    pos, quat = sliding_feet()
    plan = plan_support(walk_contacts(), pos, quat, np.array([0.08, 0.08]), np.tile([1.0, 0, 0, 0], (2, 1)))
    free = Rotation.from_euler("zy", [0.3, 0.4]).as_quat(scalar_first=True)
    quat[15:, 0] = free
    edge = np.array([[0.1, -0.04, -0.08], [0.1, 0.04, -0.08]])  # body frame [m]

    def ends(p, q):
        return p + Rotation.from_quat(q, scalar_first=True).apply(edge)

    planted = ends(plan.planted_pos[14, 0], plan.planted_quat[14, 0])
    target, target_quat = blend_toward_planted(pos[:, 0], quat[:, 0], plan, 0, 4, edge)
    np.testing.assert_allclose(ends(target[15], target_quat[15]), planted, atol=1e-9)  # m
    turn = (
        Rotation.from_quat(plan.planted_quat[14, 0], scalar_first=True).inv()
        * Rotation.from_quat(target_quat[15], scalar_first=True)
    ).as_rotvec()
    assert np.linalg.norm(turn) > 0.01  # rad: it does turn (heel up)...
    assert np.linalg.norm(np.cross(turn, [0.0, 1.0, 0.0])) < 1e-9  # ...about the edge (body y) only
    one_point, one_quat = blend_toward_planted(pos[:, 0], quat[:, 0], plan, 0, 4, edge[0])
    moved = ends(one_point[15], one_quat[15]) - planted
    assert np.linalg.norm(moved[0]) < 1e-9 and np.linalg.norm(moved[1, :2]) > 1e-3  # m


def test_the_last_take_off_of_a_clip_eases_too():
    """A foot lifting two frames before the clip ends (the 30 fps jumping jacks' last frames):
    the frame after its plant keeps the planted pose, as every take-off does, instead of
    jumping to the source's moving foot (there is no next plant to step to)."""
    pos, quat = sliding_feet()
    contacts = np.zeros((FRAMES, 2), bool)
    contacts[: FRAMES - 2, 0] = True
    contacts[:, 1] = True
    plan = plan_support(contacts, pos, quat, np.array([0.08, 0.08]), np.tile([1.0, 0, 0, 0], (2, 1)))
    free = pos[:, 0].copy()
    free[FRAMES - 2 :, 1] += 0.05  # the source's foot moves 5 cm sideways as it lifts [m]
    target, _ = blend_toward_planted(free, quat[:, 0], plan, foot=0, blend_frames=4)
    np.testing.assert_allclose(target[FRAMES - 2], plan.planted_pos[FRAMES - 3, 0], atol=0.0)


TOE_FOOT = """
<mujoco>
  <worldbody>
    <body name="shin" pos="0 0 0.5">
      <freejoint/>
      <geom type="capsule" size="0.03" fromto="0 0 0 0 0 -0.4"/>
      <body name="foot" pos="0 0 -0.4">
        <joint name="ankle" axis="0 1 0"/>
        <geom type="box" size="0.1 0.05 0.02"/>
        <body name="toe" pos="0.1 0 0">
          <joint name="toe" axis="0 1 0" range="-1 1"/>
          <geom type="box" size="0.03 0.05 0.02"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_toes_hold_still_while_their_foot_is_planted(tmp_path):
    from retarget.mjcf import compile_mjcf
    from retarget.planting import steady_toes

    path = tmp_path / "foot.xml"
    path.write_text(TOE_FOOT)
    tree = compile_mjcf(path)
    rng = np.random.default_rng(3)
    qpos = np.tile(tree.qpos0, (FRAMES, 1))
    toe, ankle = (int(tree.jnt_qposadr[tree.joint(n)]) for n in ("toe", "ankle"))
    qpos[:, toe] = 0.2 * rng.standard_normal(FRAMES)  # the source's toe flapping
    qpos[:, ankle] = 0.1 * rng.standard_normal(FRAMES)
    pos, quat = sliding_feet()
    contacts = walk_contacts()
    contacts[:, 1] = False  # one model foot stands for both: only the left one plants
    plan = plan_support(contacts, pos, quat)
    foot = tree.body("foot")
    out = steady_toes(tree, qpos, [foot, foot], plan)
    for start, end in plan.phases[0]:
        assert np.allclose(out[start:end, toe], qpos[start:end, toe].mean(), atol=1e-12)
    assert np.array_equal(out[:, ankle], qpos[:, ankle])  # the foot's own joint is the solve's
    assert np.array_equal(out[15:25, toe], qpos[15:25, toe])  # the left foot's swing


def test_after_a_take_off_the_pelvis_base_starts_where_the_stance_left_it():
    from retarget.jointmap import load_target_map
    from retarget.mjcf import compile_mjcf, forward_kinematics
    from retarget.planting import ease_flight_bases
    from retarget.resources import skeleton_path

    tree = compile_mjcf(skeleton_path())
    pelvis = tree.body(load_target_map(tree, None, tree.model).roles["pelvis"])
    frames, window, foot = 30, 4, 5
    qpos = np.tile(tree.qpos0, (frames, 1))
    xpos, xquat = forward_kinematics(tree, qpos)
    pelvis_pos, pelvis_quat = xpos[:, pelvis], xquat[:, pelvis]
    base_body = np.full(frames, foot)
    base_body[10:20] = pelvis  # flight from frame 10 to 19, stance around it
    solved = qpos.copy()
    adr = tree.jnt_qposadr[tree.root_free_joint()]
    solved[:10, adr + 2] -= 0.02  # the stance solve left the pelvis 2 cm below its goal
    solved[20:, adr + 2] += 0.03
    base_pos, base_quat = pelvis_pos.copy(), pelvis_quat.copy()
    pos, quat, changed = ease_flight_bases(tree, pelvis, base_body, base_pos, base_quat, pelvis_pos, solved, window)
    assert changed.tolist() == [10, 11, 12, 13]
    drop = pos[:, 2] - pelvis_pos[:, 2]
    assert abs(drop[10] + 0.02) < 1e-12  # the first flight frame keeps the whole offset
    assert np.all(np.diff(drop[10:15]) > 0) and drop[14] == 0.0  # then fades out over the window
    assert np.array_equal(pos[14:], base_pos[14:])  # landings are left alone (the foot eases onto its plant)
    assert np.array_equal(quat, base_quat)  # the orientation stays the transferred one


def _split_frame_by_frame(contacts, foot_pos, foot_yaw, gap_frames, max_drift_m=MAX_DRIFT_M, max_turn_rad=MAX_TURN_RAD):
    """The definition of split_drifting_phases, one frame after the other."""
    from retarget.contacts import contact_phases

    out = np.array(contacts, bool)
    for foot in range(2):
        for start, end in contact_phases(out[:, foot]):
            seg = f = start
            while f < end:
                xy = foot_pos[seg : f + 1, foot, :2]
                yaw = foot_yaw[seg : f + 1, foot]
                mean_yaw = np.arctan2(np.sin(yaw).mean(), np.cos(yaw).mean())
                turn = abs(np.angle(np.exp(1j * (yaw[-1] - mean_yaw))))
                drifted = np.linalg.norm(xy[-1] - xy.mean(axis=0)) > max_drift_m or turn > max_turn_rad
                stop = min(end, f + gap_frames)
                if drifted and out[f:stop, 1 - foot].all():
                    out[f:stop, foot] = False
                    seg = f = stop
                    continue
                f += 1
    return out


def test_drifting_phases_split_where_the_frame_by_frame_test_splits_them():
    rng = np.random.default_rng(11)
    splits = 0
    for _ in range(60):
        frames = int(rng.integers(5, 300))
        contacts = np.repeat(rng.random((frames // 5 + 1, 2)) < 0.8, 5, axis=0)[:frames]
        # Feet sliding a few mm to cm a frame, far from the origin; headings drifting.
        pos = np.cumsum(rng.normal(0.0, rng.uniform(0.001, 0.02), (frames, 2, 3)), axis=0) + rng.uniform(-50, 50, 3)
        yaw = np.cumsum(rng.normal(0.0, rng.uniform(0.001, 0.1), (frames, 2)), axis=0)
        gap = int(rng.integers(1, 8))
        expected = _split_frame_by_frame(contacts, pos, yaw, gap)
        np.testing.assert_array_equal(split_drifting_phases(contacts, pos, yaw, gap), expected)
        splits += int((expected != contacts).sum())
    assert splits > 100  # the data did make the feet step


def test_a_foot_exactly_at_the_drift_limit_stays_planted():
    # Frame 1 is exactly 0.06 m from the mean of frames 0-1 (0.12 m apart): not farther, so no
    # split there; frame 2 (0.16 m from the mean 0.08) is, and the foot lifts for the gap.
    contacts = np.ones((4, 2), bool)
    pos = np.zeros((4, 2, 3))
    pos[:, 0, 0] = [0.0, 0.12, 0.24, 0.24]
    yaw = np.zeros((4, 2))
    out = split_drifting_phases(contacts, pos, yaw, 1)
    np.testing.assert_array_equal(out[:, 0], _split_frame_by_frame(contacts, pos, yaw, 1)[:, 0])
    assert out[1, 0] and not out[2, 0]


def test_swing_slerp_equals_scipys_slerp_per_frame():
    from scipy.spatial.transform import Slerp

    from retarget.planting import _slerp

    rng = np.random.default_rng(5)
    a = Rotation.random(300, random_state=1).as_quat(scalar_first=True) * rng.uniform(0.5, 2.0, (300, 1))
    b = Rotation.random(1, random_state=2).as_quat(scalar_first=True)[0]
    w = rng.uniform(0.0, 1.0, 300)
    w[:3] = [0.0, 1.0, 0.5]
    expected = np.array(
        [
            Slerp([0.0, 1.0], Rotation.from_quat(np.stack([a[i], b]), scalar_first=True))([w[i]]).as_quat(
                scalar_first=True
            )[0]
            for i in range(w.size)
        ]
    )
    np.testing.assert_array_equal(_slerp(a, b, w), expected)
    assert _slerp(a[:0], b, w[:0]).shape == (0, 4)


def test_a_drift_that_rounding_puts_on_either_side_of_the_limit_is_decided_as_the_mean_decides():
    # Frame 2 of this plant is 0.0600000000000005 m from the plant's mean (np.mean), just over the
    # limit, while a running sum of the same positions rounds to 0.05999999999999872: the split
    # must follow the mean (the foot lifts at frame 2).
    contacts = np.ones((4, 2), bool)
    pos = np.zeros((4, 2, 3))
    pos[:3, 0, 0] = [15.492978184765107, 15.535693640071894, 15.604335912418499]
    pos[3, 0, 0] = pos[2, 0, 0]
    yaw = np.zeros((4, 2))
    expected = _split_frame_by_frame(contacts, pos, yaw, 1)
    assert not expected[2, 0]
    np.testing.assert_array_equal(split_drifting_phases(contacts, pos, yaw, 1), expected)
