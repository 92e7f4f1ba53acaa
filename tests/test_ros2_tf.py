"""retarget.io.ros2_tf: ROS 2 bags (/tf TFMessage in CDR, /tf_static) read into the same Motion.

The bags are written here with mcap-ros2-support's writer from a real clip (tests/data, MIT):
each frame one TFMessage on /tf with every moving joint, the End Sites once on /tf_static, the
stamps at the clip's frame rate. Reading them back must give the clip's own skeleton and world
positions (forward kinematics of the BVH) and its role table.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap_ros2.writer import Writer

from retarget.errors import McapReadError
from retarget.io import load_clip
from retarget.io.mcap_read import load_mcap
from retarget.io.ros2_tf import TF_MSGDEF, TF_SCHEMA
from retarget.jointmap import resolve_source_map
from retarget.kinematics import forward_kinematics

DATA = Path(__file__).resolve().parent / "data"
START_NS = 1_700_000_000_123_456_789


def _transform(stamp_ns: int, parent: str, child: str, t, q_wxyz) -> dict:
    return {
        "header": {
            "stamp": {"sec": stamp_ns // 1_000_000_000, "nanosec": stamp_ns % 1_000_000_000},
            "frame_id": parent,
        },
        "child_frame_id": child,
        "transform": {
            "translation": {"x": float(t[0]), "y": float(t[1]), "z": float(t[2])},
            "rotation": {"x": float(q_wxyz[1]), "y": float(q_wxyz[2]), "z": float(q_wxyz[3]), "w": float(q_wxyz[0])},
        },
    }


def write_bag(path: Path, motion, static_end_sites: bool = True, log_skew_ns: int = 0, stamps: bool = True) -> None:
    skel = motion.skeleton
    offsets = motion.offsets_per_frame()
    step = 1e9 / motion.fps
    with path.open("wb") as stream:
        writer = Writer(stream)
        schema = writer.register_msgdef(TF_SCHEMA, TF_MSGDEF)
        if static_end_sites:
            statics = [
                _transform(0, skel.names[skel.parents[j]], skel.names[j], skel.offsets[j], (1, 0, 0, 0))
                for j in range(skel.num_joints)
                if skel.end_site[j]
            ]
            writer.write_message("/tf_static", schema, {"transforms": statics}, log_time=START_NS - 5)
        for f in range(motion.num_frames):
            when = START_NS + int(round(f * step))
            items = []
            for j in range(skel.num_joints):
                if static_end_sites and skel.end_site[j]:
                    continue
                parent = "world" if j == 0 else skel.names[skel.parents[j]]
                t = motion.root_translation[f] if j == 0 else offsets[f, j]
                items.append(_transform(when if stamps else 0, parent, skel.names[j], t, motion.local_rotations[f, j]))
            writer.write_message("/tf", schema, {"transforms": items}, log_time=when + log_skew_ns * (f % 2))
        writer.finish()


@pytest.fixture(scope="module")
def mixamo():
    return load_clip(DATA / "mixamo_free_lf.bvh").motion


def _same_clip(read, motion) -> None:
    assert read.skeleton.names == motion.skeleton.names
    np.testing.assert_array_equal(read.skeleton.parents, motion.skeleton.parents)
    np.testing.assert_array_equal(read.skeleton.end_site, motion.skeleton.end_site)
    np.testing.assert_allclose(forward_kinematics(read)[0], forward_kinematics(motion)[0], atol=1e-9, rtol=0)
    assert read.fps == pytest.approx(motion.fps, rel=1e-6)


def test_tf_bag_reads_into_the_clips_motion(tmp_path, mixamo):
    path = tmp_path / "mixamo_tf.mcap"
    write_bag(path, mixamo)
    clip = load_mcap(path)
    assert (clip.topic, clip.schema_name, clip.encoding) == ("/tf", TF_SCHEMA, "cdr")
    _same_clip(clip.motion, mixamo)
    assert dict(resolve_source_map(clip.motion).roles) == dict(resolve_source_map(mixamo).roles)


def test_frames_come_from_the_stamps_not_the_log_times(tmp_path, mixamo):
    path = tmp_path / "skewed.mcap"
    write_bag(path, mixamo, log_skew_ns=int(0.4e9 / mixamo.fps))  # every other message logged 40 % late
    _same_clip(load_mcap(path).motion, mixamo)


def test_unset_stamps_fall_back_to_log_times(tmp_path, mixamo):
    path = tmp_path / "nostamp.mcap"
    write_bag(path, mixamo, stamps=False)
    _same_clip(load_mcap(path).motion, mixamo)


def test_without_tf_static_end_sites_come_on_tf(tmp_path, mixamo):
    path = tmp_path / "nostatic.mcap"
    write_bag(path, mixamo, static_end_sites=False)
    _same_clip(load_mcap(path, topic="/tf").motion, mixamo)


def test_static_transforms_hold_when_the_topic_is_given(tmp_path, mixamo):
    path = tmp_path / "given.mcap"
    write_bag(path, mixamo)
    _same_clip(load_mcap(path, topic="/tf").motion, mixamo)


def test_tf_messages_without_transforms_are_one_line(tmp_path):
    path = tmp_path / "bad.mcap"
    with path.open("wb") as stream:
        writer = Writer(stream)
        schema = writer.register_msgdef(TF_SCHEMA, TF_MSGDEF)
        writer.write_message("/tf", schema, {"transforms": []}, log_time=START_NS)
        writer.finish()
    with pytest.raises(McapReadError, match="holds messages but no transforms") as info:
        load_mcap(path)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("bag", ["rosbag2_talker.mcap", "rosbag2_wrong_rmw_test_0.mcap"])
def test_real_bags_without_transforms_keep_their_clean_refusal(shared_dir, bag):
    path = shared_dir / "mocap" / "mcap" / "negative" / bag
    with pytest.raises(McapReadError) as info:
        load_mcap(path)
    text = str(info.value)
    assert text.startswith(str(path)) and "\n" not in text
    assert "no foxglove.FrameTransforms" in text or "unknown message encoding 'wrong_format'" in text
