"""BVH reader and writer on real files (../shared and tests/data) and tiny inline clips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget.conventions import R_ZUP_FROM_YUP, quat_angle
from retarget.errors import InvariantError, UnknownNameError
from retarget.io import load_clip
from retarget.io.bvh import BvhClip, load_bvh, save_bvh, save_bvh_clip
from retarget.kinematics import forward_kinematics

DATA = Path(__file__).resolve().parent / "data"
SHARED_BVH = Path(__file__).resolve().parents[2] / "shared" / "mocap" / "bvh"
SHARED_FILES = sorted(p.name for p in SHARED_BVH.glob("*.bvh")) or ["(../shared absent)"]

# From ../shared/mocap/SOURCES.md: frames, fps, joints without End Sites, End Sites; and the
# units / up axis the detection must report (rule in retarget/units.py).
EXPECTED = {
    "cmu_01_01_walk.bvh": (2752, 120, 31, 7, "cmu (0.056444 m)", "Y"),
    "cmu_pfnn_metres_crlf.bvh": (60, 30, 31, 7, "m", "Y"),
    "cmu_rest_1frame.bvh": (1, 24, 31, 7, "cmu (0.056444 m)", "Y"),
    "mixamo_free_lf.bvh": (69, 30, 55, 15, "cm", "Y"),
    "mixamo_free_crlf.bvh": (69, 30, 55, 15, "cm", "Y"),
    "tiny_2joint_crlf.bvh": (2, 30, 2, 1, None, None),  # a toy: no height to judge units by
    "biovision_2frames.bvh": (2, 30, 18, 5, "in", "Y"),
    "chain_no_endsite.bvh": (120, 60, 4, 0, "cm (assumed)", "Y"),
    "bandai_walk_6ch.bvh": (195, 30, 22, 5, "cm", "Y"),
    "asf_lower_noendsite_cartwheel_zup.bvh": (726, 119.875, 21, 0, "in", "Z"),
    "cmu_asf_names_units_jumpingjacks.bvh": (125, 30.003, 31, 7, "cmu (0.056444 m)", "Y"),
    "cmu_like_video_zup_mm_cxk.bvh": (900, 30, 22, 5, "mm", "Z"),
    "hik_character1_kick_mass.bvh": (231, 120, 37, 21, "cm", "Y"),
    "hik_character1_squat_mass.bvh": (416, 120, 37, 21, "cm", "Y"),
    "lafan_names_metres_momask_template.bvh": (720, 59.999, 22, 5, "m", "Y"),
    "mixamo_noprefix_flyingkick.bvh": (46, 30, 55, 15, "cm", "Y"),
    "perception_neuron_axis_first1400f.bvh": (1400, 125, 59, 13, "cm", "Y"),
    "rokoko_video_dance_jesse.bvh": (1007, 100, 60, 13, "cm", "Y"),
    "root_above_pelvis_walkcircle_sst.bvh": (1313, 120.005, 20, 5, "cm", "Y"),
    "smpl_smpl2bvh_names_momask.bvh": (720, 59.999, 24, 5, "cm", "Y"),
    "trinity_tcd_vicon_talking.bvh": (100, 120, 56, 13, "cm", "Y"),
    "vicon_handend_child_jump_zup.bvh": (654, 119.875, 27, 7, "in", "Z"),
    "xsens_100style_deg0to360_camdm.bvh": (2540, 30, 23, 5, "cm", "Y"),
}
POS_TOL_M = 1e-6
ANGLE_TOL_RAD = 1e-6


def write(tmp_path: Path, text: str, name: str = "clip.bvh") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def assert_same_motion(a: BvhClip, b: BvhClip) -> None:
    assert a.skeleton.names == b.skeleton.names
    np.testing.assert_array_equal(a.skeleton.parents, b.skeleton.parents)
    np.testing.assert_array_equal(a.skeleton.end_site, b.skeleton.end_site)
    np.testing.assert_allclose(a.skeleton.offsets, b.skeleton.offsets, atol=POS_TOL_M, rtol=0)
    np.testing.assert_allclose(a.motion.root_translation, b.motion.root_translation, atol=POS_TOL_M, rtol=0)
    np.testing.assert_allclose(a.motion.offsets_per_frame(), b.motion.offsets_per_frame(), atol=POS_TOL_M, rtol=0)
    assert np.max(quat_angle(a.motion.local_rotations, b.motion.local_rotations)) < ANGLE_TOL_RAD
    assert b.motion.fps == pytest.approx(a.motion.fps, rel=1e-9)
    np.testing.assert_allclose(forward_kinematics(a.motion)[0], forward_kinematics(b.motion)[0], atol=POS_TOL_M, rtol=0)


@pytest.fixture(params=SHARED_FILES)
def shared_clip_path(request, shared_dir) -> Path:
    return shared_dir / "mocap" / "bvh" / request.param


def test_every_shared_file_loads_with_the_documented_shape_and_detection(shared_clip_path):
    clip = load_bvh(shared_clip_path)
    frames, fps, joints, end_sites, units, up = EXPECTED[shared_clip_path.name]
    assert clip.motion.num_frames == frames
    assert clip.motion.fps == pytest.approx(fps, rel=1e-3)  # Frame Time is rounded in the files
    assert clip.skeleton.num_joints - clip.num_end_sites == joints
    assert clip.num_end_sites == end_sites
    if units is not None:
        assert (clip.units, clip.up_axis) == (units, up)
    width = sum(len(c) for c in clip.channels)
    assert width == sum(len(c) for c, e in zip(clip.channels, clip.skeleton.end_site) if not e)
    assert all(not c for c, e in zip(clip.channels, clip.skeleton.end_site) if e)


@pytest.mark.parametrize("layout", ["source", "default"])
def test_every_shared_file_round_trips_within_1e6(shared_clip_path, tmp_path, layout):
    clip = load_bvh(shared_clip_path)
    out = tmp_path / "out.bvh"
    if layout == "source":
        save_bvh_clip(out, clip)
        again = load_bvh(out, scale=clip.scale_m, up=clip.up_axis)
        assert again.channels == clip.channels
    else:
        save_bvh(out, clip.skeleton, clip.motion)  # Blender conventions: Y-up, cm
        again = load_bvh(out, scale=0.01, up="Y")
    assert_same_motion(clip, again)


def test_ground_truth_walk01_loads(shared_dir):
    clip = load_bvh(shared_dir / "mocap" / "ground_truth" / "walk01_fk" / "walk01.bvh")
    assert (clip.motion.num_frames, clip.units, clip.up_axis, clip.num_end_sites) == (101, "cm", "Y", 5)
    assert clip.channels[1] == ("Zrotation", "Xrotation", "Yrotation")


def test_bandai_six_channels_everywhere_move_the_joints(shared_dir):
    clip = load_bvh(shared_dir / "mocap" / "bvh" / "bandai_walk_6ch.bvh")
    assert all(len(c) == 6 for c, e in zip(clip.channels, clip.skeleton.end_site) if not e)
    assert clip.motion.local_translations is not None
    # Replace semantics: the Spine's Xposition channel holds its bone length (15.7357 cm), equal
    # to its OFFSET, so the body keeps its size instead of doubling.
    spine = clip.skeleton.index("Spine")
    np.testing.assert_allclose(np.linalg.norm(clip.motion.local_translations[:, spine], axis=-1), 0.157357, atol=1e-4)


def test_mixamo_lf_and_crlf_parse_to_identical_values():
    lf = load_bvh(DATA / "mixamo_free_lf.bvh")
    crlf = load_bvh(DATA / "mixamo_free_crlf.bvh")
    assert b"\r\n" in (DATA / "mixamo_free_crlf.bvh").read_bytes()
    assert b"\r\n" not in (DATA / "mixamo_free_lf.bvh").read_bytes()
    assert lf.skeleton.names == crlf.skeleton.names and lf.channels == crlf.channels
    assert lf.skeleton.names[0] == "mixamorig:Hips"
    np.testing.assert_array_equal(lf.skeleton.offsets, crlf.skeleton.offsets)
    np.testing.assert_array_equal(lf.motion.local_rotations, crlf.motion.local_rotations)
    np.testing.assert_array_equal(lf.motion.root_translation, crlf.motion.root_translation)


@pytest.mark.parametrize("name", sorted(p.name for p in DATA.glob("*.bvh")))
def test_bundled_test_files_round_trip(name, tmp_path):
    clip = load_bvh(DATA / name)
    save_bvh_clip(tmp_path / name, clip)
    assert_same_motion(clip, load_bvh(tmp_path / name, scale=clip.scale_m, up=clip.up_axis))


def test_tiny_crlf_values_in_internal_convention():
    clip = load_bvh(DATA / "tiny_2joint_crlf.bvh", scale=0.01, up="Y")
    assert clip.skeleton.names == ("Base", "End", "End_end")
    assert clip.units == "given" and clip.scale_m == 0.01
    # Frame 1: positions 1 cm on every axis, every angle 1 degree, ZXY order.
    np.testing.assert_allclose(clip.motion.root_translation[1], R_ZUP_FROM_YUP @ [0.01, 0.01, 0.01], atol=1e-15)
    np.testing.assert_allclose(clip.skeleton.offsets[1], R_ZUP_FROM_YUP @ [0, 0, 0.15], atol=1e-15)
    r_file = Rotation.from_euler("ZXY", [1, 1, 1], degrees=True).as_matrix()
    expected = Rotation.from_matrix(R_ZUP_FROM_YUP @ r_file @ R_ZUP_FROM_YUP.T).as_quat(scalar_first=True)
    for joint in (0, 1):
        assert quat_angle(clip.motion.local_rotations[1, joint], expected) < 1e-12
    assert quat_angle(clip.motion.local_rotations[0, 1], [1, 0, 0, 0]) < 1e-12


def test_leaf_joint_without_end_site_and_one_frame_file():
    chain = load_bvh(DATA / "chain_no_endsite.bvh")
    assert chain.skeleton.names == ("base", "child1", "child2", "child3")
    assert not chain.skeleton.end_site.any() and chain.channels[3] == ("Xrotation", "Yrotation", "Zrotation")
    rest = load_bvh(DATA / "cmu_rest_1frame.bvh")
    assert rest.motion.num_frames == 1 and rest.motion.local_rotations.shape == (1, 38, 4)


def test_blank_lines_and_tabs_in_biovision_file():
    clip = load_bvh(DATA / "biovision_2frames.bvh")
    assert clip.skeleton.names[:3] == ("Hips", "Chest", "Neck")
    assert clip.motion.num_frames == 2


INLINE_MIXED = """HIERARCHY
ROOT ns:Root {
  OFFSET 0 0 0
  CHANNELS 6 Zrotation Xposition Yrotation Yposition Xrotation Zposition
  JOINT ns:A
  {
\tOFFSET 0 10 0
\tCHANNELS 2 Yrotation Xrotation
\tJOINT ns:B
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 2 Yposition Zrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 5 0
\t\t}
\t}
  }
  JOINT ns:A_end
  {
    OFFSET 0 -10 0
    CHANNELS 1 Xrotation
    End Site
    {
      OFFSET 0 -5 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
10 1 20 2 30 3   40 50   7 60   70
0 0 0 0 0 0   0 0   10 0   0
"""


def test_any_subset_and_order_of_channels(tmp_path):
    clip = load_bvh(write(tmp_path, INLINE_MIXED), scale=0.01, up="Y")
    names = clip.skeleton.names
    # End Site of ns:A would be "ns:A_end", but a joint has that name: a suffix keeps them unique.
    assert names == ("ns:Root", "ns:A", "ns:B", "ns:B_end", "ns:A_end", "ns:A_end_end")
    assert clip.motion.fps == 2.0
    np.testing.assert_allclose(clip.motion.root_translation[0], R_ZUP_FROM_YUP @ [0.01, 0.02, 0.03], atol=1e-15)

    def expected(order: str, angles) -> np.ndarray:
        r = Rotation.from_euler(order, angles, degrees=True).as_matrix()
        return Rotation.from_matrix(R_ZUP_FROM_YUP @ r @ R_ZUP_FROM_YUP.T).as_quat(scalar_first=True)

    rot = clip.motion.local_rotations[0]
    assert quat_angle(rot[0], expected("ZYX", [10, 20, 30])) < 1e-12
    assert quat_angle(rot[1], expected("YX", [40, 50])) < 1e-12
    assert quat_angle(rot[2], expected("Z", [60])) < 1e-12
    assert quat_angle(rot[4], expected("X", [70])) < 1e-12
    # ns:B's Yposition replaces its OFFSET's y (10 -> 7 cm) and keeps x and z.
    np.testing.assert_allclose(clip.motion.local_translations[0, 2], R_ZUP_FROM_YUP @ [0, 0.07, 0], atol=1e-15)
    np.testing.assert_allclose(clip.motion.local_translations[1, 2], clip.skeleton.offsets[2], atol=1e-15)
    np.testing.assert_allclose(clip.motion.local_translations[:, 1], np.tile(clip.skeleton.offsets[1], (2, 1)))


def test_inline_mixed_layout_round_trips_through_source_and_default_layouts(tmp_path):
    clip = load_bvh(write(tmp_path, INLINE_MIXED), scale=0.01, up="Y")
    save_bvh_clip(tmp_path / "same.bvh", clip)
    assert_same_motion(clip, same := load_bvh(tmp_path / "same.bvh", scale=0.01, up="Y"))
    assert same.channels == clip.channels
    save_bvh(tmp_path / "default.bvh", clip.skeleton, clip.motion)
    default = load_bvh(tmp_path / "default.bvh", scale=0.01, up="Y")
    assert_same_motion(clip, default)
    # ns:B moves its offset, so the default layout gives it position channels too.
    assert default.channels[2][:3] == ("Xposition", "Yposition", "Zposition")
    assert default.channels[1] == ("Zrotation", "Xrotation", "Yrotation")


def test_explicit_z_up_is_taken_as_is_and_scale_applies(tmp_path):
    text = INLINE_MIXED
    clip = load_bvh(write(tmp_path, text), scale=2.0, up="z")
    assert clip.up_axis == "Z" and clip.scale_m == 2.0
    np.testing.assert_allclose(clip.skeleton.offsets[1], [0, 20, 0])
    r = Rotation.from_euler("YX", [40, 50], degrees=True).as_quat(scalar_first=True)
    assert quat_angle(clip.motion.local_rotations[0, 1], r) < 1e-12


def test_z_up_skeleton_is_detected(tmp_path):
    text = """HIERARCHY
ROOT hips
{
 OFFSET 0 0 95
 CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
 JOINT head { OFFSET 0 0 70 CHANNELS 3 Zrotation Xrotation Yrotation End Site { OFFSET 0 0 10 } }
 JOINT lfoot { OFFSET 10 0 -90 CHANNELS 3 Zrotation Xrotation Yrotation End Site { OFFSET 0 10 -5 } }
}
MOTION
Frames: 1
Frame Time: 0.01
0 0 95 0 0 0 0 0 0 0 0 0
"""
    clip = load_bvh(write(tmp_path, text))
    assert (clip.up_axis, clip.units) == ("Z", "cm")
    np.testing.assert_allclose(clip.motion.root_translation[0], [0, 0, 0.95], atol=1e-12)


def test_writer_uses_blender_conventions_y_up_cm(tmp_path):
    clip = load_bvh(write(tmp_path, INLINE_MIXED), scale=0.01, up="Y")
    out = tmp_path / "blender.bvh"
    save_bvh(out, clip.skeleton, clip.motion, rotation_order={"ns:A": "XYZ"})
    lines = out.read_text().splitlines()
    assert lines[:4] == ["HIERARCHY", "ROOT ns:Root", "{", "\tOFFSET 0.000000 0.000000 0.000000"]
    assert "\t\tCHANNELS 3 Xrotation Yrotation Zrotation" in lines  # the per-joint order for ns:A
    assert "\tJOINT ns:A_end" in lines and sum(line.strip() == "End Site" for line in lines) == 2
    first_row = [float(v) for v in lines[lines.index("MOTION") + 3].split()]
    assert first_row[:3] == pytest.approx([1.0, 2.0, 3.0], abs=1e-9)  # cm, Y-up as in the source


def test_writer_other_units_and_up_axis(tmp_path):
    clip = load_bvh(write(tmp_path, INLINE_MIXED), scale=0.01, up="Y")
    save_bvh(tmp_path / "m_zup.bvh", clip.skeleton, clip.motion, scale_m=1.0, up="Z")
    again = load_bvh(tmp_path / "m_zup.bvh", scale=1.0, up="Z")
    assert_same_motion(clip, again)
    row = (tmp_path / "m_zup.bvh").read_text().splitlines()[-2].split()
    assert [float(v) for v in row[:3]] == pytest.approx([0.01, -0.03, 0.02], abs=1e-12)  # (x, -z, y) m


def test_writer_is_atomic_and_rejects_unwritable_skeletons(tmp_path):
    clip = load_bvh(DATA / "tiny_2joint_crlf.bvh")
    out = tmp_path / "keep.bvh"
    out.write_text("previous content")
    with pytest.raises(InvariantError, match="channels"):
        save_bvh(out, clip.skeleton, clip.motion, channels=[("Xposition",), ("Qrotation",), ()])
    with pytest.raises(InvariantError, match="rotation order"):
        save_bvh(out, clip.skeleton, clip.motion, rotation_order="ZZY")
    assert out.read_text() == "previous content"
    assert [p.name for p in tmp_path.iterdir()] == ["keep.bvh"]  # no temporary file left behind
    save_bvh(out, clip.skeleton, clip.motion)
    assert out.read_text().startswith("HIERARCHY\nROOT Base\n")


def test_load_clip_dispatches_by_extension(tmp_path):
    clip = load_clip(DATA / "tiny_2joint_crlf.bvh", scale=0.01, up="Y")
    assert isinstance(clip, BvhClip) and clip.scale_m == 0.01
    with pytest.raises(UnknownNameError, match=r"\.bvh, \.mcap"):
        load_clip(write(tmp_path, "x", "clip.fbx"))


def test_bad_options_are_rejected_before_reading():
    with pytest.raises(UnknownNameError, match="up axis"):
        load_bvh(DATA / "tiny_2joint_crlf.bvh", up="X")
    with pytest.raises(InvariantError, match="scale"):
        load_bvh(DATA / "tiny_2joint_crlf.bvh", scale=0.0)


def test_writer_rejects_end_sites_that_bvh_cannot_express(tmp_path):
    from retarget.skeleton import Motion, Skeleton

    skeleton = Skeleton(("tip", "child"), np.array([-1, 0]), np.zeros((2, 3)), np.array([True, False]))
    motion = Motion(skeleton, 30, np.zeros((1, 3)), np.tile([1.0, 0, 0, 0], (1, 2, 1)))
    with pytest.raises(InvariantError, match="End Site 'tip': expected a leaf below the root"):
        save_bvh(tmp_path / "x.bvh", skeleton, motion)
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------------------- six-number OFFSETs (SOMA)
# tests/data/soma_style_apose.bvh is written by tests/data/make_soma_style.py from a table of world
# A-pose positions [cm, Y-up]; a few of them, converted here to metres and Z-up (x, -z, y) by hand:
SOMA_REST_M = {
    "Hips": (0.0, 0.0, 0.95),
    "LeftShin": (0.10, -0.01, 0.50),  # the knee: SOMA's LeftLeg is the thigh
    "LeftForeArm": (0.375, 0.01, 1.225),  # A-pose: the elbow hangs 45 degrees below the shoulder
    "LeftHand": (0.552, 0.0, 1.048),
    "RightHand": (-0.552, 0.0, 1.048),
    "Head": (0.0, -0.01, 1.60),
    "LeftEye": (0.03, -0.09, 1.67),
}


def test_six_number_offsets_are_translation_then_rest_rotation():
    clip = load_bvh(DATA / "soma_style_apose.bvh", scale=0.01, up="Y")
    positions, _ = forward_kinematics(clip.motion)
    for name, expected in SOMA_REST_M.items():
        np.testing.assert_allclose(positions[0, clip.skeleton.index(name)], expected, atol=1e-5, err_msg=name)
    # frame 2: the root walked 2 x 2 cm forward (+Z in the file, -Y here after Y-up -> Z-up)
    np.testing.assert_allclose(positions[2, 0], (0.0, -0.04, 0.0), atol=1e-9)


def test_six_number_offset_with_three_numbers_elsewhere_still_reads(tmp_path):
    text = (DATA / "tiny_2joint_crlf.bvh").read_text()
    lines = text.splitlines()
    at = next(i for i, line in enumerate(lines) if "OFFSET" in line)
    lines[at] = lines[at].rstrip() + " 0 0 90"
    path = tmp_path / "rest.bvh"
    path.write_text("\n".join(lines) + "\n")
    plain, turned = load_bvh(DATA / "tiny_2joint_crlf.bvh", scale=0.01, up="Y"), load_bvh(path, scale=0.01, up="Y")
    extra = Rotation.from_quat(plain.motion.local_rotations[:, 0], scalar_first=True).inv() * Rotation.from_quat(
        turned.motion.local_rotations[:, 0], scalar_first=True
    )
    np.testing.assert_allclose(extra.magnitude(), np.radians(90), atol=1e-9)


@pytest.mark.parametrize("order", ["ZXY", "XYZ", "YZX", "ZYX", "ZX", "Y", "ZYZ"])
def test_euler_channels_give_scipys_quaternions_to_the_last_bit(order):
    # BVH channels are intrinsic rotations in degrees; the whole-array product must give what
    # scipy's from_euler gives, signs of zeros included (whole turns and quarter turns among them).
    from retarget.io.bvh import intrinsic_euler_quats

    rng = np.random.default_rng(7)
    degrees = rng.uniform(-720.0, 720.0, (5000, len(order)))
    degrees[:400] = rng.choice([0.0, -0.0, 90.0, -90.0, 180.0, -180.0, 360.0], (400, len(order)))
    expected = Rotation.from_euler(order, degrees, degrees=True).as_quat()
    got = intrinsic_euler_quats(order, degrees)
    np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(np.signbit(got), np.signbit(expected))
