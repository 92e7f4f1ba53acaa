"""MCAP writer: topics, timing, schema conformance (protobuf and JSON), indexes, atomicity."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.reader import make_reader
from scipy.spatial.transform import Rotation

from retarget import __version__
from retarget.errors import InvariantError, RetargetError, UsageError
from retarget.io import mcap as rmcap
from retarget.io.foxglove import local_from_world
from retarget.io.mcap_write import McapMotionWriter, json_schema_bytes
from retarget.result import RetargetResult

BODY_NAMES = ("world", "pelvis", "torso", "head", "left_thigh", "left_foot", "right_thigh", "right_foot")
BODY_PARENTS = (0, 0, 1, 2, 1, 4, 1, 6)
EFFECTORS = ("head", "left_foot", "right_foot")


def make_result(frames: int = 12, fps: float = 30.0, seed: int = 0, with_source: bool = False) -> RetargetResult:
    """A small random result: arbitrary world poses of a 7-body tree (seeded)."""
    rng = np.random.default_rng(seed)
    b = len(BODY_NAMES)
    pos = rng.normal(scale=0.5, size=(frames, b, 3))
    pos[:, 0] = 0.0
    quat = Rotation.random(frames * b, random_state=seed).as_quat(scalar_first=True).reshape(frames, b, 4)
    quat[:, 0] = [1.0, 0.0, 0.0, 0.0]
    contacts = rng.random((frames, 2)) < 0.5
    support = contacts[:, 0] * 1 + contacts[:, 1] * 2
    error = rng.random((frames, len(EFFECTORS))) * 0.01
    error[1, 0] = np.nan  # undefined error: written as null
    source = {}
    if with_source:
        source = dict(
            source_names=("Hips", "Spine", "Head", "LeftFoot"),
            source_parents=np.array([-1, 0, 1, 0]),
            source_pos=rng.normal(size=(frames, 4, 3)),
        )
    return RetargetResult(
        fps=fps,
        qpos=rng.normal(size=(frames, 9)),
        joint_names=tuple(f"j{k}" for k in range(3)),
        body_names=BODY_NAMES,
        body_parents=np.array(BODY_PARENTS),
        body_pos=pos,
        body_quat=quat,
        contacts=contacts,
        support=support,
        effector_names=EFFECTORS,
        effector_error=error,
        effector_targets=pos[:, [3, 5, 7]] + 0.01,
        target_model="skeletons/humanoid.xml",
        target_sha256="ab" * 32,
        source_path="clips/walk.bvh",
        joint_map="maps/cmu.toml",
        info={"options": {"iterations": 20, "tolerance_m": 1e-4}, "summary": {"max_error_m": float("nan")}},
        **source,
    )


def read_all(path: Path):
    with open(path, "rb") as handle:
        reader = make_reader(handle)
        summary = reader.get_summary()
        messages = [(schema, channel, message) for schema, channel, message in reader.iter_messages()]
    return summary, messages


def by_topic(messages, topic):
    return [(s, c, m) for s, c, m in messages if c.topic == topic]


@pytest.fixture(scope="module")
def result() -> RetargetResult:
    return make_result(with_source=True)


@pytest.fixture(scope="module")
def protobuf_file(tmp_path_factory, result) -> Path:
    path = tmp_path_factory.mktemp("pb") / "out.mcap"
    rmcap.write_result_mcap(
        path,
        result,
        include_source=True,
        start_time_ns=5_000_000_000,
        validation={"foot_skate_m": np.linspace(0, 1, result.num_frames)},
    )
    return path


@pytest.fixture(scope="module")
def json_file(tmp_path_factory, result) -> Path:
    path = tmp_path_factory.mktemp("json") / "out.mcap"
    rmcap.write_result_mcap(path, result, encoding="json", include_source=True)
    return path


def test_topics_schemas_and_encodings(protobuf_file, json_file):
    expected = {
        "/tf": "foxglove.FrameTransforms",
        "/skeleton": "foxglove.SceneUpdate",
        "/source/tf": "foxglove.FrameTransforms",
        "/retarget/metrics": "retarget.Metrics",
        "/retarget/info": "retarget.Info",
    }
    for path, encoding in ((protobuf_file, "protobuf"), (json_file, "json")):
        summary, _ = read_all(path)
        found = {c.topic: (summary.schemas[c.schema_id], c.message_encoding) for c in summary.channels.values()}
        assert {t: s.name for t, (s, _) in found.items()} == expected
        for topic in ("/tf", "/skeleton", "/source/tf"):
            schema, message_encoding = found[topic]
            assert message_encoding == encoding
            assert schema.encoding == ("protobuf" if encoding == "protobuf" else "jsonschema")
        for topic in ("/retarget/metrics", "/retarget/info"):
            assert found[topic][0].encoding == "jsonschema" and found[topic][1] == "json"


def test_summary_has_chunk_and_message_indexes(protobuf_file, result):
    summary, _ = read_all(protobuf_file)
    assert summary is not None and summary.statistics is not None
    assert len(summary.chunk_indexes) >= 1
    assert all(ci.compression == "zstd" for ci in summary.chunk_indexes)
    assert all(len(ci.message_index_offsets) > 0 for ci in summary.chunk_indexes)
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    f = result.num_frames
    assert counts == {"/tf": f, "/skeleton": f, "/source/tf": f, "/retarget/metrics": f, "/retarget/info": 1}


def test_times_are_frame_times_from_start(protobuf_file, result):
    _, messages = read_all(protobuf_file)
    start = 5_000_000_000
    expected = [start + round(k / result.fps * 1e9) for k in range(result.num_frames)]
    for topic in ("/tf", "/skeleton", "/retarget/metrics", "/source/tf"):
        found = [m for _, _, m in by_topic(messages, topic)]
        assert [m.log_time for m in found] == expected
        assert [m.publish_time for m in found] == expected
    for (_, _, m), t in zip(by_topic(messages, "/tf"), expected):
        stamps = {(x.timestamp.seconds, x.timestamp.nanos) for x in FrameTransforms.FromString(m.data).transforms}
        assert stamps == {divmod(t, 1_000_000_000)}
    (info,) = by_topic(messages, "/retarget/info")
    assert info[2].log_time == start


def test_every_protobuf_message_decodes_with_foxglove_classes(protobuf_file, result):
    _, messages = read_all(protobuf_file)
    names = list(result.body_names[1:])
    for _, _, m in by_topic(messages, "/tf"):
        tf = FrameTransforms.FromString(m.data)
        assert [t.child_frame_id for t in tf.transforms] == names
        assert tf.transforms[0].parent_frame_id == "world"
        assert [t.parent_frame_id for t in tf.transforms] == ["world"] + [
            result.body_names[p] for p in BODY_PARENTS[2:]
        ]
    for _, _, m in by_topic(messages, "/source/tf"):
        tf = FrameTransforms.FromString(m.data)
        assert [t.child_frame_id for t in tf.transforms] == ["source/" + n for n in result.source_names]
        assert tf.transforms[0].parent_frame_id == "world"
    for _, _, m in by_topic(messages, "/skeleton"):
        scene = SceneUpdate.FromString(m.data)
        assert [e.id for e in scene.entities] == ["skeleton", "source"]
        assert all(e.frame_id == "world" for e in scene.entities)


def test_transforms_compose_to_the_world_poses(protobuf_file, result):
    """Translations/rotations in /tf, chained parent -> child, give body_pos and body_quat."""
    _, messages = read_all(protobuf_file)
    index = {n: k for k, n in enumerate(result.body_names)}
    for k, (_, _, m) in enumerate(by_topic(messages, "/tf")):
        world = {"world": (np.zeros(3), Rotation.identity())}
        for t in FrameTransforms.FromString(m.data).transforms:
            p_parent, r_parent = world[t.parent_frame_id]
            r_local = Rotation.from_quat([t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w])
            world[t.child_frame_id] = (
                p_parent + r_parent.apply([t.translation.x, t.translation.y, t.translation.z]),
                r_parent * r_local,
            )
        for name, (p, r) in world.items():
            if name == "world":
                continue
            b = index[name]
            np.testing.assert_allclose(p, result.body_pos[k, b], atol=1e-12)
            expected = Rotation.from_quat(result.body_quat[k, b], scalar_first=True)
            assert (r.inv() * expected).magnitude() < 1e-9


def test_planted_feet_and_targets_drawn(protobuf_file, result):
    _, messages = read_all(protobuf_file)
    names = list(result.body_names[1:])
    left, right = names.index("left_foot"), names.index("right_foot")
    for k, (_, _, m) in enumerate(by_topic(messages, "/skeleton")):
        entity = SceneUpdate.FromString(m.data).entities[0]
        assert len(entity.spheres) == len(names)
        assert len(entity.cubes) == len(EFFECTORS)
        assert len(entity.lines[0].points) == 2 * (len(names) - 1)  # one segment per non-root body
        colours = [(s.color.r, s.color.g, s.color.b) for s in entity.spheres]
        planted = colours[names.index("head")]
        assert (colours[left] != planted) == bool(result.contacts[k, 0])
        assert (colours[right] != planted) == bool(result.contacts[k, 1])
        centre = entity.spheres[left].pose.position
        np.testing.assert_allclose([centre.x, centre.y, centre.z], result.body_pos[k, 5], atol=1e-12)


def test_metrics_and_info_contents(protobuf_file, result):
    _, messages = read_all(protobuf_file)
    metrics_schema = json.loads(json_schema_bytes("retarget.Metrics"))
    info_schema = json.loads(json_schema_bytes("retarget.Info"))
    skate = np.linspace(0, 1, result.num_frames)
    for k, (schema, _, m) in enumerate(by_topic(messages, "/retarget/metrics")):
        assert json.loads(schema.data) == metrics_schema
        payload = json.loads(m.data)
        jsonschema.validate(payload, metrics_schema)
        assert payload["frame"] == k
        for e, name in enumerate(EFFECTORS):
            value = payload["effector_error_m"][name]
            if np.isnan(result.effector_error[k, e]):
                assert value is None
            else:
                assert value == pytest.approx(result.effector_error[k, e], abs=1e-15)
        assert payload["contacts"] == {"left": int(result.contacts[k, 0]), "right": int(result.contacts[k, 1])}
        assert payload["support"] == int(result.support[k])
        assert payload["validation"]["foot_skate_m"] == pytest.approx(skate[k], abs=1e-15)
    ((schema, _, m),) = by_topic(messages, "/retarget/info")
    info = json.loads(m.data)
    jsonschema.validate(info, info_schema)
    assert info["tool_version"] == __version__
    assert (info["source_path"], info["target_model"], info["target_sha256"], info["joint_map"]) == (
        result.source_path,
        result.target_model,
        result.target_sha256,
        result.joint_map,
    )
    assert info["options"]["options"] == {"iterations": 20, "tolerance_m": 1e-4}
    assert info["options"]["summary"]["max_error_m"] is None  # NaN is not JSON


def test_json_encoding_validates_against_official_schemas(json_file):
    _, messages = read_all(json_file)
    validators = {}
    checked = 0
    for schema, _channel, m in messages:
        if schema.name not in validators:
            validators[schema.name] = jsonschema.Draft202012Validator(json.loads(schema.data))
        validators[schema.name].validate(json.loads(m.data))
        checked += 1
    assert checked == len(messages) and {"foxglove.FrameTransforms", "foxglove.SceneUpdate"} <= set(validators)


def test_json_and_protobuf_carry_the_same_transforms(protobuf_file, json_file, result):
    _, pb = read_all(protobuf_file)
    _, js = read_all(json_file)
    for (_, _, a), (_, _, b) in zip(by_topic(pb, "/tf"), by_topic(js, "/tf")):
        pa = FrameTransforms.FromString(a.data).transforms
        pj = json.loads(b.data)["transforms"]
        for t, u in zip(pa, pj):
            assert (t.parent_frame_id, t.child_frame_id) == (u["parent_frame_id"], u["child_frame_id"])
            assert [t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w] == [u["rotation"][c] for c in "xyzw"]
            assert [t.translation.x, t.translation.y, t.translation.z] == [u["translation"][c] for c in "xyz"]


def test_vendored_schemas_equal_the_official_files(shared_dir):
    official = shared_dir / "mocap" / "mcap" / "foxglove_jsonschema"
    for name, file in (
        ("foxglove.FrameTransforms", "FrameTransforms.json"),
        ("foxglove.SceneUpdate", "SceneUpdate.json"),
    ):
        assert json_schema_bytes(name) == (official / file).read_bytes()


def test_writer_is_atomic_on_error(tmp_path):
    path = tmp_path / "out.mcap"
    path.write_bytes(b"previous")
    with pytest.raises(RuntimeError, match="interrupted"):
        with rmcap.McapMotionWriter(path) as writer:
            writer.write_json("/retarget/info", "retarget.Info", {"tool": "x"}, 0)
            raise RuntimeError("interrupted")
    assert path.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.mcap"]


def test_failed_write_leaves_no_file(tmp_path):
    path = tmp_path / "out.mcap"
    with pytest.raises(InvariantError, match="validation"):
        rmcap.write_result_mcap(path, make_result(), validation={"x": [1.0, 2.0]})
    assert list(tmp_path.iterdir()) == []


def test_clean_exit_leaves_only_the_file(tmp_path):
    path = tmp_path / "sub" / "out.mcap"
    rmcap.write_result_mcap(path, make_result(frames=2))
    assert [p.name for p in path.parent.iterdir()] == ["out.mcap"]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"encoding": "cbor"}, "protobuf, json"),
        ({"start_time_ns": -1}, "start_time_ns"),
        ({"include_source": True}, "source_pos"),
    ],
)
def test_bad_options_raise(tmp_path, kwargs, match):
    with pytest.raises(InvariantError, match=match):
        rmcap.write_result_mcap(tmp_path / "out.mcap", make_result(frames=2), **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_local_from_world_inverts_composition():
    rng = np.random.default_rng(3)
    parents = np.array([-1, 0, 1, 0])
    pos = rng.normal(size=(5, 4, 3))
    quat = Rotation.random(20, random_state=3).as_quat(scalar_first=True).reshape(5, 4, 4)
    t, q = local_from_world(parents, pos, quat)
    for j, p in enumerate(parents):
        rp = Rotation.from_quat(quat[:, p], scalar_first=True) if p >= 0 else Rotation.identity(5)
        pp = pos[:, p] if p >= 0 else np.zeros((5, 3))
        np.testing.assert_allclose(pp + rp.apply(t[:, j]), pos[:, j], atol=1e-12)
        composed = rp * Rotation.from_quat(q[:, j], scalar_first=True)
        assert np.all((composed.inv() * Rotation.from_quat(quat[:, j], scalar_first=True)).magnitude() < 1e-9)


def test_metrics_carry_the_feet_measured_on_the_target_geometry(tmp_path, repo_dir):
    """A standing result on the bundled humanoid: both feet on the floor, still, flat."""
    from validation_cases import load, planted, standing
    from validation_cases import make_result as model_result

    model = load("humanoid")
    qpos = standing(model, 10)
    qpos[5:, 2] += 0.02  # lifted 2 cm for the second half
    result = model_result(model, repo_dir / "skeletons" / "humanoid.xml", qpos, planted(10))
    path = tmp_path / "feet.mcap"
    rmcap.write_result_mcap(path, result, encoding="json")
    _, messages = read_all(path)
    schema = json.loads(json_schema_bytes("retarget.Metrics"))
    payloads = [json.loads(m.data) for _, _, m in by_topic(messages, "/retarget/metrics")]
    for k, payload in enumerate(payloads):
        jsonschema.validate(payload, schema)
        for side in ("left", "right"):
            foot = payload["feet"][side]
            assert foot["touching"] == (1 if k < 5 else 0)
            assert foot["clearance_mm"] == pytest.approx(0.0 if k < 5 else 20.0, abs=1e-6)
            assert foot["tilt_deg"] == pytest.approx(0.0, abs=1e-6)
            assert foot["skid_cm_s"] == pytest.approx(0.0, abs=1e-6)


def test_writer_outside_its_with_block_is_a_usage_error(tmp_path):
    writer = McapMotionWriter(tmp_path / "x.mcap")
    with pytest.raises(UsageError, match="with"):
        writer.write_json("/t", "foxglove.FrameTransforms", {"transforms": []}, 0)
    assert issubclass(UsageError, RetargetError)
    assert not (tmp_path / "x.mcap").exists()
