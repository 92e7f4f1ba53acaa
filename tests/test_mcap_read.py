"""MCAP reader: real FrameTransforms vs BVH, round trips of our own output, bad and damaged files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from mcap.writer import CompressionType
from mcap.writer import Writer as RawWriter
from mcap_protobuf.schema import register_schema
from scipy.spatial.transform import Rotation
from test_mcap_write import make_result

from retarget.errors import McapReadError
from retarget.io import load_clip
from retarget.io.foxglove import frame_transforms
from retarget.io.mcap import McapClip, load_mcap, write_result_mcap
from retarget.kinematics import forward_kinematics

BANDAI_MCAP = ("mocap", "mcap", "frametransforms", "bandai_walk_frametransforms.mcap")
BANDAI_BVH = ("mocap", "bvh", "bandai_walk_6ch.bvh")


def _shared(shared_dir: Path, parts) -> Path:
    return shared_dir.joinpath(*parts)


def test_bandai_frametransforms_match_the_bvh(shared_dir):
    from retarget.io.bvh import load_bvh

    clip = load_mcap(_shared(shared_dir, BANDAI_MCAP))
    bvh = load_bvh(_shared(shared_dir, BANDAI_BVH))
    assert (bvh.units, bvh.up_axis) == ("cm", "Y")
    assert (clip.topic, clip.encoding, clip.schema_name) == ("/tf", "protobuf", "foxglove.FrameTransforms")
    assert clip.motion.num_frames == bvh.motion.num_frames == 195
    assert clip.motion.fps == pytest.approx(bvh.motion.fps, rel=1e-9)
    # The MCAP names End Sites "<parent>_End", the BVH reader "<parent>_end".
    bvh_index = {n.lower(): k for k, n in enumerate(bvh.skeleton.names)}
    order = [bvh_index[n.lower()] for n in clip.skeleton.names]
    assert sorted(order) == list(range(bvh.skeleton.num_joints))
    np.testing.assert_array_equal(clip.skeleton.end_site, bvh.skeleton.end_site[order])
    pos_mcap, _ = forward_kinematics(clip.motion)
    pos_bvh, _ = forward_kinematics(bvh.motion)
    assert np.abs(pos_mcap - pos_bvh[:, order]).max() < 1e-6  # [m]; measured 2.6e-10


@pytest.mark.parametrize(
    "mcap_name, bvh_name, encoding",
    [
        ("mixamo_free_frametransforms.mcap", "mixamo_free_lf.bvh", "protobuf"),
        ("tiny_2joint_frametransforms_json.mcap", "tiny_2joint_crlf.bvh", "json"),
    ],
)
def test_bundled_fixtures_match_their_bvh(repo_dir, mcap_name, bvh_name, encoding):
    """Files written by other MCAP writers (see tests/data/make_mcap_fixtures.py), on fresh clones."""
    from retarget.io.bvh import load_bvh

    data = repo_dir / "tests" / "data"
    clip, bvh = load_mcap(data / mcap_name), load_bvh(data / bvh_name)
    assert clip.encoding == encoding
    assert clip.skeleton.names == bvh.skeleton.names
    np.testing.assert_array_equal(clip.skeleton.end_site, bvh.skeleton.end_site)
    assert clip.motion.fps == pytest.approx(bvh.motion.fps, rel=1e-6)
    assert np.abs(forward_kinematics(clip.motion)[0] - forward_kinematics(bvh.motion)[0]).max() < 1e-9  # [m]


@pytest.mark.parametrize("encoding", ["protobuf", "json"])
def test_own_output_reads_back(tmp_path, encoding):
    result = make_result(frames=20, fps=24.0, seed=5)
    path = tmp_path / "out.mcap"
    write_result_mcap(path, result, encoding=encoding, start_time_ns=123)
    clip = load_mcap(path)
    assert isinstance(clip, McapClip)
    assert (clip.topic, clip.encoding, clip.up_axis, clip.units, clip.scale_m) == ("/tf", encoding, "Z", "m", 1.0)
    assert clip.skeleton.names == result.body_names[1:]
    assert clip.motion.fps == pytest.approx(24.0, rel=1e-9)
    pos, quat = forward_kinematics(clip.motion)
    assert np.abs(pos - result.body_pos[:, 1:]).max() < 1e-9  # [m]
    angle = (
        Rotation.from_quat(quat.reshape(-1, 4), scalar_first=True).inv()
        * Rotation.from_quat(result.body_quat[:, 1:].reshape(-1, 4), scalar_first=True)
    ).magnitude()
    assert angle.max() < 1e-9  # [rad]


def test_source_topic_reads_back(tmp_path):
    result = make_result(frames=6, with_source=True)
    path = tmp_path / "out.mcap"
    write_result_mcap(path, result, include_source=True)
    assert load_mcap(path).topic == "/tf"  # same message count: /tf wins the tie
    clip = load_mcap(path, topic="/source/tf")
    assert clip.skeleton.names == tuple("source/" + n for n in result.source_names)
    pos, _ = forward_kinematics(clip.motion)
    assert np.abs(pos - result.source_pos).max() < 1e-12


def test_load_clip_dispatches_mcap(tmp_path):
    path = tmp_path / "out.mcap"
    write_result_mcap(path, make_result(frames=3))
    assert isinstance(load_clip(path), McapClip)


def test_scale_multiplies_lengths(tmp_path):
    path = tmp_path / "out.mcap"
    result = make_result(frames=3)
    write_result_mcap(path, result)
    clip = load_mcap(path, scale=0.01)
    assert (clip.units, clip.scale_m) == ("given", 0.01)
    pos, _ = forward_kinematics(clip.motion)
    np.testing.assert_allclose(pos, 0.01 * result.body_pos[:, 1:], atol=1e-12)
    with pytest.raises(McapReadError, match="scale"):
        load_mcap(path, scale=0.0)


def test_up_y_turns_data_into_z_up(tmp_path):
    from retarget.conventions import R_ZUP_FROM_YUP
    from retarget.errors import UnknownNameError

    path = tmp_path / "out.mcap"
    result = make_result(frames=3)
    write_result_mcap(path, result)
    clip = load_mcap(path, up="y")
    assert clip.up_axis == "Y"
    pos, _ = forward_kinematics(clip.motion)
    np.testing.assert_allclose(pos, result.body_pos[:, 1:] @ R_ZUP_FROM_YUP.T, atol=1e-12)
    with pytest.raises(UnknownNameError, match="up axis"):
        load_mcap(path, up="W")


# --- hand-written files ------------------------------------------------------------------------


def _quat(angle_rad: float, axis: str) -> np.ndarray:
    return Rotation.from_euler(axis, angle_rad).as_quat(scalar_first=True)


def _write_protobuf(
    path: Path,
    frames: list[tuple[int, list[tuple[str, str, list, np.ndarray]]]],
    singular: bool = False,
    topic: str = "/tf",
    encoding: str = "protobuf",
) -> None:
    """frames: (log time ns, [(parent, child, translation, quat wxyz)]) per message."""
    with open(path, "wb") as handle:
        writer = RawWriter(handle, compression=CompressionType.ZSTD)
        writer.start()
        cls = FrameTransform if singular else FrameTransforms
        schema = register_schema(writer, cls)
        channel = writer.register_channel(topic=topic, message_encoding=encoding, schema_id=schema)
        for time_ns, transforms in frames:
            parents, children, t, q = zip(*transforms)
            message = frame_transforms(time_ns, parents, children, np.array(t, float), np.array(q, float))
            items = list(message.transforms) if singular else [message]
            for item in items:
                writer.add_message(channel, log_time=time_ns, publish_time=time_ns, data=item.SerializeToString())
        writer.finish()


def _write_json(path: Path, messages: list[tuple[int, dict]], topic: str = "/tf") -> None:
    with open(path, "wb") as handle:
        writer = RawWriter(handle)
        writer.start()
        schema = writer.register_schema("foxglove.FrameTransforms", "jsonschema", b"{}")
        channel = writer.register_channel(topic=topic, message_encoding="json", schema_id=schema)
        for time_ns, payload in messages:
            writer.add_message(channel, log_time=time_ns, publish_time=time_ns, data=json.dumps(payload).encode())
        writer.finish()


def _chain_frames(n: int, step_ns: int = 10_000_000):
    """A 3-joint chain (world -> base -> arm -> hand) bending over n frames at 100 fps."""
    out = []
    for k in range(n):
        out.append(
            (
                k * step_ns,
                [
                    ("world", "base", [0.1 * k, 0.0, 1.0], _quat(0.1 * k, "z")),
                    ("base", "arm", [0.0, 0.0, 0.5], _quat(0.2 * k, "x")),
                    ("arm", "hand", [0.0, 0.3, 0.0], np.array([1.0, 0.0, 0.0, 0.0])),
                ],
            )
        )
    return out


def test_singular_frametransform_messages_grouped_by_time(tmp_path):
    plural, singular = tmp_path / "plural.mcap", tmp_path / "singular.mcap"
    _write_protobuf(plural, _chain_frames(5))
    _write_protobuf(singular, _chain_frames(5), singular=True)
    a, b = load_mcap(plural), load_mcap(singular)
    assert b.schema_name == "foxglove.FrameTransform"
    assert a.skeleton.names == b.skeleton.names == ("base", "arm", "hand")
    assert b.motion.num_frames == 5 and b.motion.fps == pytest.approx(100.0)
    np.testing.assert_allclose(forward_kinematics(a.motion)[0], forward_kinematics(b.motion)[0], atol=1e-15)
    assert b.motion.local_translations is None  # only the root moves
    np.testing.assert_allclose(b.motion.root_translation[:, 0], 0.1 * np.arange(5), atol=1e-15)
    np.testing.assert_array_equal(b.skeleton.end_site, [False, False, True])


def test_json_input_with_missing_transforms_keeps_last_values(tmp_path):
    path = tmp_path / "sparse.mcap"

    def tf(parent, child, x, w=1.0):
        return {
            "parent_frame_id": parent,
            "child_frame_id": child,
            "timestamp": {"sec": 0, "nsec": 0},
            "translation": {"x": x, "y": 0.0, "z": 0.0},
            "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": w},
        }

    messages = [
        (0, {"transforms": [tf("world", "root", 0.0)]}),
        (10_000_000, {"transforms": [tf("world", "root", 1.0), tf("root", "tip", 0.5)]}),
        (20_000_000, {"transforms": [tf("world", "root", 2.0)]}),
    ]
    _write_json(path, messages)
    clip = load_mcap(path)
    assert clip.encoding == "json"
    pos, _ = forward_kinematics(clip.motion)
    np.testing.assert_allclose(pos[:, 1, 0], [0.5, 1.5, 2.5], atol=1e-15)  # tip back- and forward-filled


def test_top_frame_with_several_children_becomes_the_root(tmp_path):
    path = tmp_path / "two.mcap"
    identity = np.array([1.0, 0.0, 0.0, 0.0])
    frames = [
        (k * 10_000_000, [("map", "a", [k, 0, 0], identity), ("map", "b", [0, k, 0], identity)]) for k in range(3)
    ]
    _write_protobuf(path, frames)
    clip = load_mcap(path)
    assert clip.skeleton.names == ("map", "a", "b")
    pos, _ = forward_kinematics(clip.motion)
    np.testing.assert_allclose(pos[:, 2, 1], [0, 1, 2], atol=1e-15)
    assert clip.motion.local_translations is not None


def test_topic_chosen_by_message_count_and_by_name(tmp_path):
    path = tmp_path / "two_topics.mcap"
    with open(path, "wb") as handle:
        writer = RawWriter(handle)
        writer.start()
        schema = register_schema(writer, FrameTransforms)
        few = writer.register_channel(topic="/few", message_encoding="protobuf", schema_id=schema)
        many = writer.register_channel(topic="/many", message_encoding="protobuf", schema_id=schema)
        for k, (time_ns, transforms) in enumerate(_chain_frames(6)):
            parents, children, t, q = zip(*transforms)
            data = frame_transforms(
                time_ns, parents, children, np.array(t, float), np.array(q, float)
            ).SerializeToString()
            writer.add_message(many, log_time=time_ns, publish_time=time_ns, data=data)
            if k < 3:
                writer.add_message(few, log_time=time_ns, publish_time=time_ns, data=data)
        writer.finish()
    assert load_mcap(path).topic == "/many"
    assert load_mcap(path, topic="/few").motion.num_frames == 3
    with pytest.raises(McapReadError, match=r"no topic '/nope'.*/few \[foxglove.FrameTransforms"):
        load_mcap(path, topic="/nope")


def test_irregular_frame_times_are_rejected(tmp_path):
    frames = _chain_frames(10)
    jittered = [(t + (150_000 if k % 2 else 0), tfs) for k, (t, tfs) in enumerate(frames)]  # steps +-3 %
    path = tmp_path / "jitter.mcap"
    _write_protobuf(path, jittered)
    assert load_mcap(path).motion.num_frames == 10
    dropped = frames[:4] + frames[5:]
    _write_protobuf(path, dropped)
    with pytest.raises(McapReadError, match=r"irregular frame times: median step 10.000 ms but step 3 .* 20.000 ms"):
        load_mcap(path)


def test_single_frame_gets_the_default_rate(tmp_path):
    path = tmp_path / "one.mcap"
    _write_protobuf(path, _chain_frames(1))
    clip = load_mcap(path)
    assert clip.motion.num_frames == 1 and clip.motion.fps == 30.0


# --- bad input ---------------------------------------------------------------------------------


def test_rosbag_without_transforms_lists_topics(shared_dir):
    path = shared_dir / "mocap" / "mcap" / "negative" / "rosbag2_talker.mcap"
    with pytest.raises(McapReadError) as info:
        load_mcap(path)
    text = str(info.value)
    assert "\n" not in text and text.startswith(str(path))
    assert "no foxglove.FrameTransforms" in text
    for expected in ("/rosout [rcl_interfaces/msg/Log", "/topic [std_msgs/msg/String", "/parameter_events"):
        assert expected in text


def test_unknown_message_encoding(shared_dir, tmp_path):
    path = shared_dir / "mocap" / "mcap" / "negative" / "rosbag2_wrong_rmw_test_0.mcap"
    with pytest.raises(McapReadError, match="unknown message encoding 'wrong_format'"):
        load_mcap(path)
    own = tmp_path / "tf_wrong.mcap"
    _write_protobuf(own, _chain_frames(2), encoding="wrong_format")
    with pytest.raises(McapReadError, match=r"topic '/tf': unknown message encoding 'wrong_format' cannot be read"):
        load_mcap(own)


def test_non_transform_topic_is_refused(tmp_path):
    path = tmp_path / "out.mcap"
    write_result_mcap(path, make_result(frames=2))
    with pytest.raises(McapReadError, match=r"'/skeleton' carries foxglove.SceneUpdate, expected"):
        load_mcap(path, topic="/skeleton")


@pytest.mark.parametrize(
    "content, match",
    [
        (b"", "empty file"),
        (b"HIERARCHY\nROOT Hips\n{\n", "not an MCAP file"),
        (bytes(range(256)) * 4, "not an MCAP file"),
    ],
)
def test_not_mcap(tmp_path, content, match):
    path = tmp_path / "clip.mcap"
    path.write_bytes(content)
    with pytest.raises(McapReadError, match=match):
        load_mcap(path)


def test_missing_file(tmp_path):
    with pytest.raises(McapReadError, match="cannot read"):
        load_mcap(tmp_path / "absent.mcap")


def test_bad_trees_are_refused(tmp_path):
    identity = np.array([1.0, 0.0, 0.0, 0.0])
    path = tmp_path / "bad.mcap"
    _write_protobuf(path, [(0, [("w", "a", [0, 0, 0], identity), ("v", "b", [0, 0, 0], identity)])])
    with pytest.raises(McapReadError, match="separate trees under 'w', 'v'"):
        load_mcap(path)
    _write_protobuf(path, [(0, [("w", "a", [0, 0, 0], identity)]), (1, [("v", "a", [0, 0, 0], identity)])])
    with pytest.raises(McapReadError, match="'a' has two parents"):
        load_mcap(path)
    _write_json(path, [(0, {"transforms": [{"parent_frame_id": "w", "child_frame_id": 3}]})])
    with pytest.raises(McapReadError, match="message 0 .* cannot be decoded"):
        load_mcap(path)
    _write_json(
        path,
        [
            (
                0,
                {
                    "transforms": [
                        {"parent_frame_id": "w", "child_frame_id": "a", "translation": {"x": "1", "y": 0, "z": 0}}
                    ]
                },
            )
        ],
    )
    with pytest.raises(McapReadError, match="non-numeric"):
        load_mcap(path)


@pytest.fixture(scope="module")
def small_mcap(tmp_path_factory) -> tuple[bytes, np.ndarray]:
    """A small file of our own and the world positions it holds."""
    path = tmp_path_factory.mktemp("small") / "small.mcap"
    write_result_mcap(path, make_result(frames=4))
    return path.read_bytes(), forward_kinematics(load_mcap(path).motion)[0]


def test_truncated_files_fail_cleanly(tmp_path, small_mcap):
    data, _ = small_mcap
    path = tmp_path / "cut.mcap"
    size = len(data)
    cuts = sorted(set(range(0, size, max(1, size // 150))) | set(range(max(0, size - 64), size)))
    for cut in cuts:
        path.write_bytes(data[:cut])
        with pytest.raises(McapReadError) as info:
            load_mcap(path)
        assert "\n" not in str(info.value)


def test_flipped_bits_are_refused_or_harmless(tmp_path, small_mcap):
    """Every damaged copy either raises McapReadError or reads to exactly the original motion
    (the flip hit bytes the reader does not use: indexes, summary, padding); CRCs catch the rest."""
    data, positions_m = small_mcap
    rng = np.random.default_rng(11)
    path = tmp_path / "flip.mcap"
    size = len(data)
    offsets = np.concatenate([rng.integers(0, size, 300), np.arange(size - 40, size), np.arange(0, 40)])
    refused = 0
    for offset in offsets:
        damaged = bytearray(data)
        damaged[offset] ^= 1 << int(rng.integers(0, 8))
        path.write_bytes(bytes(damaged))
        try:
            clip = load_mcap(path)
        except McapReadError as exc:
            assert "\n" not in str(exc)
            refused += 1
            continue
        np.testing.assert_array_equal(forward_kinematics(clip.motion)[0], positions_m)
    assert refused > len(offsets) // 4  # most bytes matter: the test exercised the error paths


# --- the fuzz's findings (see also tests/test_fuzz_inputs.py) ----------------------------------


def _json_chain(n: int, step_ns: int = 10_000_000, start_ns: int = 0) -> list[tuple[int, dict]]:
    def tf(parent, child, t, q):
        return {
            "parent_frame_id": parent,
            "child_frame_id": child,
            "translation": dict(zip("xyz", map(float, t))),
            "rotation": dict(zip("xyzw", map(float, [q[1], q[2], q[3], q[0]]))),
        }

    return [
        (start_ns + t - _chain_frames(n, step_ns)[0][0], {"transforms": [tf(*x) for x in transforms]})
        for t, transforms in _chain_frames(n, step_ns)
    ]


def test_a_400_digit_json_integer_is_one_line_naming_the_message(tmp_path):
    path = tmp_path / "big.mcap"
    messages = _json_chain(3)
    messages[1][1]["transforms"][0]["translation"]["x"] = int("7" * 400)
    _write_json(path, messages)
    with pytest.raises(McapReadError) as info:
        load_mcap(path)
    assert str(info.value).startswith(f"{path}: topic '/tf': message 1 (log time 10000000 ns) cannot be decoded")
    assert "(400 digits) is beyond +-1e+09" in str(info.value)


def test_log_times_past_2_63_give_the_same_clip(tmp_path):
    early, late = tmp_path / "early.mcap", tmp_path / "late.mcap"
    _write_json(early, _json_chain(4))
    _write_json(late, _json_chain(4, start_ns=2**63 + 12345))
    a, b = load_mcap(early), load_mcap(late)
    assert a.motion.fps == b.motion.fps == pytest.approx(100.0, rel=1e-12)
    np.testing.assert_array_equal(a.motion.local_rotations, b.motion.local_rotations)
    np.testing.assert_array_equal(a.motion.root_translation, b.motion.root_translation)


def test_log_times_spanning_more_than_2_63_ns_are_refused(tmp_path):
    path = tmp_path / "span.mcap"
    messages = _json_chain(2)
    messages[1] = (2**63 + 1, messages[1][1])
    _write_json(path, messages)
    with pytest.raises(McapReadError, match=r"the log times span 9223372036854775809 ns, beyond 2\^63 ns"):
        load_mcap(path)


@pytest.mark.parametrize("factor, norm", [(1e300, "1e+300"), (1e-300, "1e-300"), (3.0, "3")])
def test_a_quaternion_far_from_unit_is_refused_with_its_true_norm(tmp_path, factor, norm):
    path = tmp_path / "quat.mcap"
    messages = _json_chain(3)
    rotation = messages[2][1]["transforms"][1]["rotation"]  # frame 'arm' at +0.02 s
    for key in "xyzw":
        rotation[key] *= factor
    _write_json(path, messages)
    with np.errstate(all="raise"), pytest.raises(McapReadError) as info:  # no overflow on the way
        load_mcap(path)
    message = str(info.value)
    assert message.startswith(f"{path}: topic '/tf': frame 'arm' at log time +0.020000 s: rotation (x, y, z, w)")
    assert message.endswith(f"has norm {norm}; expected a unit quaternion (norm 0.5 to 2)")


def test_a_quaternion_off_unit_by_rounding_is_normalised(tmp_path):
    path = tmp_path / "round.mcap"
    messages = _json_chain(3)
    rotation = messages[2][1]["transforms"][1]["rotation"]
    for key in "xyzw":
        rotation[key] *= 1.0 + 1e-4
    _write_json(path, messages)
    reference = tmp_path / "exact.mcap"
    _write_json(reference, _json_chain(3))
    np.testing.assert_allclose(
        load_mcap(path).motion.local_rotations, load_mcap(reference).motion.local_rotations, atol=1e-15
    )


@pytest.mark.parametrize("value", [1e300, -2e9, float("inf"), float("nan")])
def test_an_absurd_root_translation_is_refused_by_the_reader(tmp_path, value):
    path = tmp_path / "far.mcap"
    messages = _json_chain(3)
    messages[1][1]["transforms"][0]["translation"]["y"] = value
    _write_json(path, messages)
    with pytest.raises(McapReadError) as info:
        load_mcap(path)
    assert str(info.value) == (
        f"{path}: topic '/tf': frame 'base' at log time +0.010000 s: translation y = "
        f"{value!r} is not a finite number within +-1e+09"
    )


def test_frames_without_timestamps_are_refused(tmp_path):
    path = tmp_path / "stamp.mcap"
    _write_json(path, [(5, message) for _, message in _json_chain(4)])
    with pytest.raises(McapReadError) as info:
        load_mcap(path)
    assert str(info.value) == (
        f"{path}: topic '/tf': all 4 messages share one log time (5 ns) but give frame "
        "'base' different transforms: several frames without timestamps cannot be told "
        "apart (expected one log time per frame)"
    )


def test_one_frame_split_over_messages_of_one_time_is_a_one_frame_clip(tmp_path):
    path = tmp_path / "split.mcap"
    transforms = _json_chain(1)[0][1]["transforms"]
    _write_json(path, [(5, {"transforms": [t]}) for t in transforms])
    clip = load_mcap(path)
    assert clip.motion.num_frames == 1 and clip.skeleton.names == ("base", "arm", "hand")


def test_a_nanosecond_frame_step_is_refused(tmp_path):
    path = tmp_path / "fast.mcap"
    _write_json(path, _json_chain(3, step_ns=1))
    with pytest.raises(McapReadError, match=r"frame rate of 1e\+09 fps, outside 0.0167 to 100000 fps"):
        load_mcap(path)


def test_a_file_cut_near_its_footer_says_so(tmp_path):
    full = tmp_path / "full.mcap"
    _write_protobuf(full, _chain_frames(5))
    data = full.read_bytes()
    for missing in (1, 8, 9, 20, 40):
        path = tmp_path / f"cut{missing}.mcap"
        path.write_bytes(data[:-missing])
        with pytest.raises(McapReadError) as info:
            load_mcap(path)
        assert str(info.value).startswith(
            f"{path}: truncated MCAP: the file ends at byte {len(data) - missing} inside a record"
        )
        assert "cut short by an interrupted copy or recording?" in str(info.value)


def test_a_fifo_is_refused_without_opening_it(tmp_path):
    import os

    fifo = tmp_path / "pipe.mcap"
    os.mkfifo(fifo)
    with pytest.raises(McapReadError, match="a FIFO \\(named pipe\\), expected a regular file"):
        load_mcap(fifo)
