"""Feet on the floor after `retarget run`, measured on the result's geometry (issue 13).

Every clip of ../shared/mocap/bvh onto both bundled targets, with the issue's tolerances:
skid mean <= 1 cm/s, drag share <= 0.5% of touching foot-frames, skid per contact p95 <= 2 cm,
penetration <= 5 mm, and no foot more than 1 cm above the floor while the source's foot is on
its floor. Clips that are not humanoids (a chain of joints, two joints) are refused with
`JointMapError` (test_non_humanoid_clips_are_refused). Known failures are marked with the
frames that fail and why (strict: a fix shows up as XPASS).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from retarget.errors import JointMapError
from retarget.io import load_clip
from retarget.jointmap import load_target_map, resolve_source_map
from retarget.kinematics import forward_kinematics
from retarget.mjcf import compile_mjcf, load_model
from retarget.pipeline import RunOptions, retarget_clip, retarget_motion
from retarget.resources import skeleton_path
from retarget.skeleton import Motion

REPO = Path(__file__).resolve().parents[1]
CLIPS_DIR = REPO.parent / "shared" / "mocap" / "bvh"
#: Shared clips that are not humanoids: no joint has two legs and a trunk below it.
NOT_HUMANOIDS = ("chain_no_endsite.bvh", "tiny_2joint_crlf.bvh")
CLIPS = (
    sorted(p.name for p in CLIPS_DIR.glob("*.bvh") if p.name not in NOT_HUMANOIDS)
    if CLIPS_DIR.is_dir()
    else ["(no shared clips)"]
)
TARGETS = ("humanoid.xml", "mujoco_humanoid.xml")

SKID_MEAN_CM_S = 1.0
DRAG_SHARE = 0.005
CONTACT_SKID_P95_CM = 2.0
PENETRATION_MM = 5.0
HOVER_LIMIT_MM = 10.0  # the summary's hover figure counts feet above 1 cm

#: (clip, target) -> why it misses a tolerance today (see the issue note for the frames).
BANDAI = (
    "30 fps walk: on the humanoid its take-offs (frames 59, 91, 108, 140, 172) still slide 24-47 cm/s in "
    "the frame the foot leaves (drag 3.1% of touching frames; skid mean 1.02 cm/s) and one foot-frame "
    "hovers 10.02 mm (frame 92); on mujoco_humanoid swing feet pass 4.6-4.9 mm over the floor at 2.9-3.4 m/s "
    "(frames 5, 119, 168: the leg does not reach the swing clearance) and the take-off at frame 75 slides "
    "1.5 m/s: skid mean 6.2 cm/s, contact skid p95 10.9 cm"
)
LAFAN = (
    "60 fps run and jumps: take-offs (frames 287, 346, 373, 524) where the leg cannot reach the plant from "
    "the pelvis the source dictates, and a flight frame (288) whose foot misses its target by 98 mm "
    "(5.3 mm into the floor and 20 mm of hover there on the humanoid)"
)
ROKOKO = (
    "video capture: the source's feet sink up to 8 cm below its floor and its pelvis sits 10-14 cm from "
    "where the target's legs can hold it, so the body jumps at every switch between stance and flight "
    "(frames 9, 16, 158, 441); a source foot below its floor and never still is not planted (hover)"
)
VICON = (
    "jump landings (frames 285-290): the target's foot reaches the floor before the source's contact while "
    "the leg cannot reach down from the flight pelvis: skid at touch-down and up to 9 cm of hover"
)
#: Several below share one cause: where a plant ends and the pelvis becomes the base (flight), it
#: is placed at its goal, away from where the held legs kept it, so the foot leaves in one frame.
CARTWHEEL = (
    "cartwheel onto the hands (not a support the tool plans): at frame 309 the last foot leaves, the pelvis "
    "becomes the base at its goal 52-60 mm from the stance pose and the foot jumps 6 cm up in one frame "
    "while the source's heel is still at its planted level (hover 58-62 mm, frames 310-311); landing "
    "on the toes (frames 380-383) the target's foot, pitched as the source's, keeps its lowest point "
    "26-31 mm up while the source's toe joint reaches its floor"
)
KICK = (
    "kick on one leg: the stance foot pivots on its toe in the source (toe sliding 25-80 cm/s, heel turning "
    "11 cm over frames 128-141, likewise 51-61); the plan holds it, then releases it when the source's heel "
    "passes the detector's exit speed (frames 51, 135) while the kicking foot is up, so the pelvis becomes "
    "the base at its goal 90 mm away and the foot jumps 10 cm (skid up to 19.6 m/s) or is dragged along the "
    "floor out of reach (IK errors 16-175 mm, frames 52-61, 136-140), hovering up to 84 mm while the "
    "source's toe is down"
)
VIDEO = (
    "video-estimated (VideoPose3D), 30 fps, no toe joints (the End Site is 0.1 mm below the ankle, so a foot "
    "is one point): the source's ankles never sit still (its skid mean 27 cm/s, 53% of its touching "
    "frames drag), contacts are found on 21-25% of frames, and in the flight frames between them swing "
    "feet cross the floor out of reach from the pelvis base; on the humanoid one of them (frame 427) "
    "hovers 18 mm while the source's ankle is on its floor and 0.57% of touching frames drag (frame 453 "
    "at 1 m/s); on mujoco_humanoid it passes"
)
GENERATED = (
    "generated walk (MoMask), 60 fps: the source's feet slide (skid mean 25 cm/s, 46% of its touching "
    "frames drag); plants end with a one-frame jump where the base changes (frames 58, 106-108, 255, "
    "287-288, 346, 373, 433, 524, 648; up to 8 m/s), and at 288 (humanoid) the released left foot lands 22 mm "
    "into the floor out of reach (IK error 98 mm)"
)
XSENS = (
    "100STYLE locomotion at 1.9 m/s and 30 fps, 2540 frames: the source's feet never stand still (its skid "
    "mean 102 cm/s, 80% of its touching frames drag), contacts are found on 10% of frames (two or three "
    "frames a step), so most steps are flight with the pelvis as base and the swing feet pass through the "
    "floor out of reach (IK errors 20-110 mm; frames 29-31, 55, 91, 549, 2281, 2314 and on; "
    "28 mm deep at frame 31 on mujoco_humanoid)"
)
KNOWN_FAILURES: dict[tuple[str, str], str] = {
    ("bandai_walk_6ch.bvh", "humanoid.xml"): BANDAI,
    ("bandai_walk_6ch.bvh", "mujoco_humanoid.xml"): BANDAI,
    ("cmu_01_01_walk.bvh", "humanoid.xml"): (
        "frame 2016: the right foot lands in double support at full stride "
        "and the held foot misses its plant by 14 mm (18 mm up, one foot-frame)"
    ),
    ("lafan_names_metres_momask_template.bvh", "humanoid.xml"): LAFAN,
    ("lafan_names_metres_momask_template.bvh", "mujoco_humanoid.xml"): LAFAN,
    ("rokoko_video_dance_jesse.bvh", "humanoid.xml"): ROKOKO,
    ("rokoko_video_dance_jesse.bvh", "mujoco_humanoid.xml"): ROKOKO,
    ("vicon_handend_child_jump_zup.bvh", "humanoid.xml"): VICON,
    ("vicon_handend_child_jump_zup.bvh", "mujoco_humanoid.xml"): VICON,
    ("asf_lower_noendsite_cartwheel_zup.bvh", "humanoid.xml"): CARTWHEEL,
    ("asf_lower_noendsite_cartwheel_zup.bvh", "mujoco_humanoid.xml"): CARTWHEEL,
    ("cmu_like_video_zup_mm_cxk.bvh", "humanoid.xml"): VIDEO,
    ("hik_character1_kick_mass.bvh", "humanoid.xml"): KICK,
    ("hik_character1_kick_mass.bvh", "mujoco_humanoid.xml"): KICK,
    ("smpl_smpl2bvh_names_momask.bvh", "humanoid.xml"): GENERATED,
    ("smpl_smpl2bvh_names_momask.bvh", "mujoco_humanoid.xml"): GENERATED,
    ("xsens_100style_deg0to360_camdm.bvh", "humanoid.xml"): XSENS,
    ("xsens_100style_deg0to360_camdm.bvh", "mujoco_humanoid.xml"): XSENS,
}


def _params():
    for clip in CLIPS:
        for target in TARGETS:
            marks = []
            if (clip, target) in KNOWN_FAILURES:
                marks.append(pytest.mark.xfail(strict=True, reason=KNOWN_FAILURES[(clip, target)]))
            yield pytest.param(clip, target, id=f"{Path(clip).stem}-{Path(target).stem}", marks=marks)


def misses(geometry) -> list[str]:
    """The tolerances a run summary's "foot_geometry" misses, with the worst frames."""
    r, hover = geometry.result, geometry.hover_over_1cm
    out = []
    for key, limit in (
        ("skid_mean_cm_s", SKID_MEAN_CM_S),
        ("drag_share", DRAG_SHARE),
        ("contact_skid_p95_cm", CONTACT_SKID_P95_CM),
        ("penetration_max_mm", PENETRATION_MM),
    ):
        if not r[key] <= limit:
            out.append(f"{key} {r[key]} > {limit}")
    if hover["frames"]:
        out.append(
            f"{hover['frames']} foot-frames above {HOVER_LIMIT_MM} mm while the source's foot is on its floor "
            f"(highest {hover['max_mm']} mm, from frame {hover['first_frames'][0]})"
        )
    if out:
        out.append(f"worst skid frames {r['worst_frames']}")
    return out


@pytest.mark.parametrize("clip, target", list(_params()))
def test_feet_do_not_skid_on_shared_clips(shared_dir, clip, target):
    path = shared_dir / "mocap" / "bvh" / clip
    if not path.is_file():
        pytest.skip(f"{path} not present")
    run = retarget_clip(path, RunOptions(target=str(skeleton_path(target))))
    geometry = run.summary.foot_geometry
    assert not misses(geometry), misses(geometry)


@pytest.mark.parametrize("target", TARGETS)
def test_rolling_plants_keep_the_walk_circles_feet(shared_dir, target):
    """With planted feet rolling over toe and heel as the source's do (`--roll-plants`), the walk
    in a circle, whose source pushes off from its toes, meets every tolerance on both targets."""
    path = shared_dir / "mocap" / "bvh" / "root_above_pelvis_walkcircle_sst.bvh"
    if not path.is_file():
        pytest.skip(f"{path} not present")
    run = retarget_clip(path, RunOptions(target=str(skeleton_path(target)), roll_planted_feet=True))
    geometry = run.summary.foot_geometry
    assert not misses(geometry), misses(geometry)


@pytest.mark.parametrize("clip", NOT_HUMANOIDS)
def test_non_humanoid_clips_are_refused(shared_dir, clip):
    path = shared_dir / "mocap" / "bvh" / clip
    if not path.is_file():
        pytest.skip(f"{path} not present")
    with pytest.raises(JointMapError, match="no joint has two legs and a trunk below it"):
        retarget_clip(path, RunOptions(target=str(skeleton_path("humanoid.xml"))))


def _standing_frame(motion: Motion, feet: list[int]) -> int:
    """The frame whose higher foot is lowest: both feet down."""
    pos, _ = forward_kinematics(motion)
    return int(np.argmin(pos[:, feet, 2].max(axis=1)))


def hop_with_sliding_landing(fps: float = 60.0, speed: float = 2.0) -> tuple[Motion, object]:
    """A standing pose of a real clip that hops forward at `speed` m/s and lands still moving at
    that speed, skidding to a stop over 0.1 s (the source's feet slide 10 cm on the floor)."""
    clip = load_clip(REPO / "tests" / "data" / "mixamo_free_lf.bvh")
    source_map = resolve_source_map(clip.skeleton.names, None)
    feet = [clip.skeleton.index(source_map.roles[r]) for r in ("left_ankle", "right_ankle")]
    motion = clip.motion
    frame = _standing_frame(motion, feet)
    stand, flight, slide, after = int(0.5 * fps), int(0.25 * fps), int(0.1 * fps), int(1.0 * fps)
    frames = stand + flight + slide + after
    velocity = np.zeros(frames)
    velocity[stand : stand + flight] = speed
    velocity[stand + flight : stand + flight + slide] = speed * (1.0 - np.arange(1, slide + 1) / slide)
    x = np.concatenate([[0.0], np.cumsum(velocity[:-1]) / fps])
    t = (np.arange(frames) - stand) / flight
    z = np.where((t > 0) & (t < 1), 0.08 * 4 * t * (1 - t), 0.0)  # an 8 cm hop [m]
    root = np.tile(motion.root_translation[frame], (frames, 1))
    root[:, 0] += x
    root[:, 2] += z
    rotations = np.tile(motion.local_rotations[frame], (frames, 1, 1))
    hop = Motion(skeleton=motion.skeleton, fps=fps, root_translation=root, local_rotations=rotations)
    return hop, source_map


def test_landings_at_2_m_s_do_not_skid():
    motion, source_map = hop_with_sliding_landing()
    target = skeleton_path()
    tree = compile_mjcf(target)
    run = retarget_motion(
        motion,
        source_map,
        tree,
        load_target_map(tree, None),
        load_model(target),
        RunOptions(drop_reference_frame=False),
    )
    geometry = run.summary.foot_geometry
    source = geometry.source
    assert source["contact_skid_p95_cm"] > 5.0  # the source's feet do skid on landing
    assert not misses(geometry), misses(geometry)
