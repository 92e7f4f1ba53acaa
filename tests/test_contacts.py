"""Contact detection: known answers on synthetic feet, and the real CMU and Bandai clips."""

from __future__ import annotations

import numpy as np
import pytest

from retarget.contacts import (
    ContactOptions,
    clean_phases,
    contact_phases,
    detect_contacts,
    detect_feet_contacts,
    estimate_ground_height,
    foot_skate,
    hysteresis,
)
from retarget.errors import InvariantError

GROUND = 0.37  # deliberately not zero: the ground must be estimated


def rest_lift_rest(fps: float = 120.0, lift: tuple[int, int] = (40, 80), frames: int = 120):
    """Heel and toe (F, 3): planted, a smooth 15 cm step of 0.5 m forward, planted again."""
    t = np.arange(frames)
    s = np.clip((t - lift[0]) / (lift[1] - lift[0]), 0.0, 1.0)
    bump = np.where((t > lift[0]) & (t < lift[1]), np.sin(np.pi * s) ** 2, 0.0)
    x = 0.5 * (s - np.sin(2 * np.pi * s) / (2 * np.pi))
    heel = np.stack([x, np.zeros(frames), GROUND + 0.08 + 0.15 * bump], axis=1)
    toe = heel + np.array([0.15, 0.0, -0.05])
    return heel, toe


def test_phases_of_a_mask():
    mask = np.array([0, 1, 1, 0, 0, 1, 0, 1, 1, 1], bool)
    assert contact_phases(mask) == [(1, 3), (5, 6), (7, 10)]
    assert contact_phases(np.zeros(4, bool)) == []


def test_rest_lift_rest_gives_the_two_phases_within_a_few_frames():
    heel, toe = rest_lift_rest()
    foot = detect_contacts(heel, toe, 120.0)
    # Without a sole, the ground estimate is the planted level of the lowest point (the toe).
    assert foot.ground_height == pytest.approx(GROUND + 0.03, abs=1e-9)
    assert foot.heel_clearance == pytest.approx(0.05, abs=1e-9) and foot.toe_clearance == 0.0
    (a0, a1), (b0, b1) = foot.phases
    assert a0 == 0 and b1 == 120
    assert abs(a1 - 40) <= 4 and abs(b0 - 80) <= 4, foot.phases
    assert not foot.contact[45:75].any()
    assert np.all(foot.contact[foot.heel | foot.toe])


def test_given_ground_and_clearances_are_used():
    heel, toe = rest_lift_rest()
    foot = detect_contacts(heel, toe, 120.0, ground_height=GROUND, heel_clearance=0.08, toe_clearance=0.03)
    assert (foot.heel_clearance, foot.toe_clearance) == (0.08, 0.03)
    assert len(foot.phases) == 2
    # A ground 10 cm too low leaves every point above the enter height: no contact at all.
    low = detect_contacts(heel, toe, 120.0, ground_height=GROUND - 0.2, heel_clearance=0.0, toe_clearance=0.0)
    assert not low.contact.any()


def test_hysteresis_prevents_chatter_on_a_noisy_height():
    rng = np.random.default_rng(7)
    frames, fps = 300, 30.0
    height = np.where(np.arange(frames) < 60, 0.0, 0.03) + rng.normal(0.0, 0.004, frames)
    heel = np.stack([np.zeros(frames), np.zeros(frames), height], axis=1)
    toe = heel.copy()
    kw = dict(ground_height=0.0, heel_clearance=0.0, toe_clearance=0.0)
    steady = detect_contacts(heel, toe, fps, **kw)
    assert len(steady.phases) == 1 and steady.contact.all()
    single = ContactOptions(height_enter_m=0.03, height_exit_m=0.03, min_contact_s=0.0, min_gap_s=0.0)
    chatter = detect_contacts(heel, toe, fps, options=single, **kw)
    assert len(chatter.phases) > 10


def test_hysteresis_state_machine():
    enter = np.array([0, 0, 1, 0, 0, 0, 0, 1, 0], bool)
    stay = np.array([1, 1, 1, 1, 0, 1, 1, 1, 1], bool)
    assert hysteresis(enter, stay).astype(int).tolist() == [0, 0, 1, 1, 0, 0, 0, 1, 1]


def test_min_duration_drops_a_two_frame_blip_and_fills_a_short_gap():
    mask = np.zeros(40, bool)
    mask[5:7] = True  # 2-frame blip
    mask[15:25] = True
    mask[27:35] = True  # 2-frame gap at 25..26
    out = clean_phases(mask, min_contact=6, min_gap=6)
    assert contact_phases(out) == [(15, 35)]
    assert contact_phases(clean_phases(mask, 0, 0)) == contact_phases(mask)


def test_ground_estimate_is_robust_to_a_few_low_outliers():
    rng = np.random.default_rng(3)
    points = rng.uniform(0.0, 0.3, (500, 4, 3))
    points[:, 0, 2] = 1.25 + rng.normal(0, 0.002, 500)  # one foot point planted most of the time
    points[:, 1:, 2] += 1.25
    points[:10, 0, 2] = 0.5  # 2 % glitches 75 cm below
    assert estimate_ground_height(points) == pytest.approx(1.25, abs=0.01)


def test_foot_skate_is_mean_horizontal_speed_in_contact():
    frames, fps = 50, 100.0
    points = np.zeros((frames, 3))
    points[:, 0] = 0.01 * np.arange(frames)  # 1 m/s along x
    points[:, 2] = np.linspace(0.0, 1.0, frames)  # vertical motion does not count
    mask = np.zeros(frames, bool)
    mask[10:20] = True
    assert foot_skate(points, mask, fps) == pytest.approx(1.0, rel=1e-9)
    assert foot_skate(points, np.zeros(frames, bool), fps) == 0.0


def test_bad_input_raises_validation_errors():
    heel, toe = rest_lift_rest()
    with pytest.raises(InvariantError):
        detect_contacts(heel[:, :2], toe, 120.0)
    with pytest.raises(InvariantError):
        detect_contacts(heel, toe[:-1], 120.0)
    with pytest.raises(InvariantError):
        detect_contacts(heel, toe, 0.0)
    with pytest.raises(InvariantError):
        ContactOptions(height_enter_m=0.05, height_exit_m=0.01)
    nan = heel.copy()
    nan[3, 2] = np.nan
    with pytest.raises(InvariantError):
        detect_contacts(nan, toe, 120.0)


def _feet(path, names):
    from retarget.io.bvh import load_bvh
    from retarget.kinematics import forward_kinematics

    clip = load_bvh(path)
    pos, _ = forward_kinematics(clip.motion)
    idx = [clip.skeleton.index(n) for n in names]
    heel, toe = pos[:, [idx[0], idx[2]]], pos[:, [idx[1], idx[3]]]
    return clip, pos, heel, toe


def test_cmu_clip_gives_repeated_contact_phases(repo_dir):
    # cmu_01_01 is CMU subject 1 trial 1: forward jumps with turns (not a walk): both feet land
    # and take off together, with a few single-support steps while turning.
    clip, pos, heel, toe = _feet(
        repo_dir / "mocap_samples" / "cmu_01_01_walk.bvh", ["LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase"]
    )
    feet = detect_feet_contacts(heel, toe, clip.motion.fps)
    contacts = feet.contacts
    assert contacts.shape == (clip.motion.num_frames, 2) and contacts.dtype == bool
    assert len(feet.left.phases) >= 10 and len(feet.right.phases) >= 10
    assert contacts.all(axis=1).mean() > 0.5  # double support dominates a standing jump clip
    assert (contacts.sum(axis=1) == 1).mean() > 0.03  # single support while turning
    flight = ~contacts.any(axis=1)
    hips = pos[:, clip.skeleton.index("Hips"), 2]
    assert 0.1 < flight.mean() < 0.35
    assert np.median(hips[flight]) > np.median(hips[~flight]) + 0.1  # airborne frames are high
    skate = foot_skate(toe[:, 0], contacts[:, 0], clip.motion.fps)
    assert 0.0 < skate < 0.15  # m/s: the source itself slides a little at landings


def test_bandai_walk_alternates_feet(shared_dir):
    clip, _, heel, toe = _feet(
        shared_dir / "mocap" / "bvh" / "bandai_walk_6ch.bvh", ["Foot_L", "Toes_L", "Foot_R", "Toes_R"]
    )
    feet = detect_feet_contacts(heel, toe, clip.motion.fps)
    left, right = feet.left.phases, feet.right.phases
    assert len(left) >= 5 and len(right) >= 5
    # Between two consecutive left contacts the right foot lands once.
    for (_, end), (start, _) in zip(left[:-1], left[1:]):
        assert sum(end - 2 <= s <= start + 2 for s, _ in right) == 1
    assert (~feet.contacts.any(axis=1)).mean() < 0.05  # flight frames rare in a walk
