"""Write a `RetargetResult` as an MCAP file that Foxglove plays back directly.

Topics (times are integer nanoseconds; frame k is at ``start_time_ns + round(k / fps * 1e9)``,
used as log time, publish time and every transform's timestamp):

- ``/tf`` (`foxglove.FrameTransforms`, one per frame): ``world -> <root body>``, then
  ``<parent body> -> <body>`` for every body; frame ids are the body names.
- ``/skeleton`` (`foxglove.SceneUpdate`, one per frame, frame id ``world``): bones as lines,
  bodies as spheres, planted feet as larger spheres in another colour, effector targets as cubes.
- ``/retarget/metrics`` (JSON, schema `retarget.Metrics`): effector errors by name, contacts,
  support, the feet measured on the result's geometry (`validation.foot_geometry`: touching,
  clearance, skid, sole tilt per foot; when the target model can be read) and, when given,
  per-frame validation figures.
- ``/retarget/info`` (JSON, schema `retarget.Info`, once at the start time): source file,
  target model and its SHA-256, joint map, options, tool version.
- ``/source/tf`` (optional): the scaled source skeleton, frame ids prefixed ``source/``.

`encoding="protobuf"` (default) writes `/tf` and `/skeleton` as protobuf with
`foxglove-schemas-protobuf` descriptors; `encoding="json"` writes them as JSON with the official
Foxglove JSON schemas (vendored in ``retarget/io/schemas``). Files are chunked, zstd-compressed,
with summary, chunk indexes and message indexes, and written atomically.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from enum import StrEnum
from functools import cache
from importlib import resources
from pathlib import Path
from types import TracebackType
from typing import BinaryIO

import numpy as np
from google.protobuf.message import Message
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as RawMcapWriter
from mcap_protobuf.schema import register_schema

from .. import __version__
from ..errors import InvariantError, UsageError
from ..result import RetargetResult, Support
from . import foxglove as fg

TF_TOPIC = "/tf"
SKELETON_TOPIC = "/skeleton"
METRICS_TOPIC = "/retarget/metrics"
INFO_TOPIC = "/retarget/info"
SOURCE_TF_TOPIC = "/source/tf"
SOURCE_FRAME_PREFIX = "source/"
METRICS_SCHEMA = "retarget.Metrics"
INFO_SCHEMA = "retarget.Info"


class McapEncoding(StrEnum):
    """Message encoding of the Foxglove topics (`/tf`, `/skeleton`, `/source/tf`)."""

    PROTOBUF = "protobuf"
    JSON = "json"


#: Vendored official JSON schema file per Foxglove schema name.
_JSON_SCHEMA_FILES = {
    "foxglove.FrameTransforms": "FrameTransforms.json",
    "foxglove.SceneUpdate": "SceneUpdate.json",
    METRICS_SCHEMA: "retarget.Metrics.json",
    INFO_SCHEMA: "retarget.Info.json",
}


@cache
def json_schema_bytes(name: str) -> bytes:
    """The JSON schema (file bytes) written for schema `name`."""
    return resources.files("retarget.io").joinpath("schemas", _JSON_SCHEMA_FILES[name]).read_bytes()


def _encoding(value: McapEncoding | str) -> McapEncoding:
    try:
        return McapEncoding(value)
    except ValueError:
        valid = ", ".join(e.value for e in McapEncoding)
        raise InvariantError("MCAP encoding", f"one of {valid}", repr(value)) from None


class McapMotionWriter:
    """Context manager writing an MCAP file atomically.

    Messages go to a temporary file in the destination folder, renamed over `path` when the
    ``with`` block ends without an exception; on an exception the temporary file is deleted and
    `path` is left untouched. Foxglove protobuf messages are written in `encoding`; plain dicts
    (`write_json`) are always JSON with a JSON schema.
    """

    def __init__(
        self, path: str | Path, encoding: McapEncoding | str = McapEncoding.PROTOBUF, chunk_size: int = 1024 * 1024
    ):
        self.path = Path(path)
        self.encoding = _encoding(encoding)
        self._chunk_size = chunk_size
        self._writer: RawMcapWriter | None = None
        self._handle: BinaryIO | None = None
        self._tmp: Path | None = None
        self._channels: dict[str, tuple[int, str]] = {}

    def __enter__(self) -> McapMotionWriter:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent)
        self._tmp = Path(tmp)
        self._handle = handle = os.fdopen(fd, "wb")
        try:
            self._writer = RawMcapWriter(
                handle,
                chunk_size=self._chunk_size,
                compression=CompressionType.ZSTD,
                index_types=IndexType.ALL,
                use_chunking=True,
            )
            self._writer.start(profile="", library=f"retarget/{__version__}")
        except BaseException:
            self._discard()
            raise
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if exc_type is not None:
            self._discard()
            return
        try:
            self._live().finish()
            if self._handle is not None:
                self._handle.close()
            if self._tmp is not None:
                os.replace(self._tmp, self.path)
        except BaseException:
            self._discard()
            raise

    def _discard(self) -> None:
        if self._handle is not None:
            self._handle.close()
        if self._tmp is not None:
            self._tmp.unlink(missing_ok=True)

    def _channel(self, topic: str, schema_name: str, encoding: McapEncoding, message_type=None) -> int:
        known = self._channels.get(topic)
        if known is not None:
            if known[1] != schema_name:
                raise InvariantError(f"MCAP topic {topic}", f"messages of {known[1]}", schema_name)
            return known[0]
        writer = self._live()
        if encoding is McapEncoding.PROTOBUF:
            schema_id = register_schema(writer, message_type)
            message_encoding = MessageEncoding.Protobuf
        else:
            if schema_name not in _JSON_SCHEMA_FILES:
                raise InvariantError(
                    f"MCAP topic {topic} (JSON)",
                    f"a message with a bundled JSON schema ({', '.join(_JSON_SCHEMA_FILES)})",
                    schema_name,
                )
            schema_id = writer.register_schema(
                name=schema_name, encoding=SchemaEncoding.JSONSchema, data=json_schema_bytes(schema_name)
            )
            message_encoding = MessageEncoding.JSON
        channel_id = writer.register_channel(topic=topic, message_encoding=message_encoding, schema_id=schema_id)
        self._channels[topic] = (channel_id, schema_name)
        return channel_id

    def write(self, topic: str, message: Message, time_ns: int) -> None:
        """Write a Foxglove protobuf `message` on `topic` (log time = publish time = `time_ns`)."""
        schema_name = type(message).DESCRIPTOR.full_name
        channel_id = self._channel(topic, schema_name, self.encoding, type(message))
        if self.encoding is McapEncoding.PROTOBUF:
            data = message.SerializeToString()
        else:
            data = _json_bytes(fg.message_to_json(message))
        self._live().add_message(channel_id=channel_id, log_time=time_ns, publish_time=time_ns, data=data)

    def write_json(self, topic: str, schema_name: str, payload: dict, time_ns: int) -> None:
        """Write `payload` as JSON on `topic` with the bundled JSON schema `schema_name`."""
        channel_id = self._channel(topic, schema_name, McapEncoding.JSON)
        self._live().add_message(
            channel_id=channel_id, log_time=time_ns, publish_time=time_ns, data=_json_bytes(payload)
        )

    def _live(self) -> RawMcapWriter:
        """The open writer; raises `UsageError` outside the `with` block."""
        if self._writer is None:
            raise UsageError("McapMotionWriter used outside its `with` block")
        return self._writer


def _json_bytes(payload: dict) -> bytes:
    return json.dumps(payload, separators=(",", ":"), allow_nan=False).encode("utf-8")


def _number(value) -> float | bool | None:
    """A JSON-safe scalar: NaN and infinities become null (JSON has no NaN)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def frame_times_ns(num_frames: int, fps: float, start_time_ns: int = 0) -> list[int]:
    """Integer nanosecond time of every frame: ``start + round(k / fps * 1e9)``."""
    return [int(start_time_ns) + round(k / fps * 1e9) for k in range(num_frames)]


def _check_validation(validation: dict | None, num_frames: int) -> dict[str, list]:
    if not validation:
        return {}
    out = {}
    for name, values in validation.items():
        values = list(np.asarray(values).tolist()) if isinstance(values, np.ndarray) else list(values)
        if len(values) != num_frames:
            raise InvariantError(f"validation[{name!r}]", f"{num_frames} per-frame values", f"{len(values)}")
        out[str(name)] = values
    return out


def _body_tree(result: RetargetResult) -> tuple[list[int], list[str], list[str], np.ndarray]:
    """Bodies written to /tf (all but body 0, the world), their frame ids and parent indices.

    Returns (bodies, parent_ids, child_ids, parents_in_list) where parents_in_list[k] is the
    position of body k's parent within `bodies`, -1 for the world.
    """
    bodies = list(range(1, len(result.body_names)))
    position = {b: k for k, b in enumerate(bodies)}
    parents_in_list = np.array([position.get(int(result.body_parents[b]), -1) for b in bodies], dtype=np.int64)
    child_ids = [result.body_names[b] for b in bodies]
    parent_ids = [fg.WORLD_FRAME if p < 0 else child_ids[p] for p in parents_in_list]
    return bodies, parent_ids, child_ids, parents_in_list


def _planted_bodies(result: RetargetResult, bodies: list[int]) -> list[int | None]:
    """Position within `bodies` of the left and right foot, from info["foot_bodies"] or names
    (`validation.feet.foot_by_name`)."""
    from ..mjcf import body_depths
    from ..validation.feet import foot_by_name

    names = [result.body_names[b] for b in bodies]
    given = result.info.get("foot_bodies") if isinstance(result.info, dict) else None
    if isinstance(given, (list, tuple)) and len(given) == 2:
        return [names.index(n) if n in names else None for n in given]
    depths = body_depths(np.asarray(result.body_parents))[bodies]
    return [foot_by_name(names, "left", depths), foot_by_name(names, "right", depths)]


def _measured_feet(result: RetargetResult):
    """The result's `FootMeasure` on its target model, or None when the model file cannot be
    read or is not the result's (other nq)."""
    import mujoco

    from ..validation.foot_geometry import measure_feet

    path = Path(result.target_model) if result.target_model else None
    if path is None or not path.is_file():
        return None
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError:
        return None
    if model.nq != result.qpos.shape[1]:
        return None
    names = result.info.get("foot_bodies") if isinstance(result.info, dict) else None
    feet = None
    if isinstance(names, (list, tuple)) and len(names) == 2:
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, str(n)) for n in names]
        feet = tuple(ids) if min(ids) > 0 else None
    return measure_feet(model, result.qpos, result.fps, feet=feet)


def _feet_payload(feet, frame: int) -> dict:
    return {
        side: {
            "touching": int(feet.touching[frame, k]),
            "clearance_mm": _number(feet.clearance_m[frame, k] * 1e3),
            "skid_cm_s": _number(feet.skid_cm_s[frame, k]),
            "tilt_deg": _number(feet.tilt_deg[frame, k]),
            "planted_flat": int(feet.flat[frame, k]),
        }
        for k, side in enumerate(("left", "right"))
    }


def _metrics(result: RetargetResult, frame: int, time_s: float, validation: dict[str, list], feet=None) -> dict:
    errors = {name: _number(result.effector_error[frame, e]) for e, name in enumerate(result.effector_names)}
    finite = [v for v in errors.values() if v is not None]
    support = int(result.support[frame])
    payload = {
        "frame": frame,
        "time_s": time_s,
        "effector_error_m": errors,
        "effector_error_max_m": max(finite) if finite else None,
        "contacts": {"left": int(result.contacts[frame, 0]), "right": int(result.contacts[frame, 1])},
        "support": support,
        "support_name": _support_name(support),
    }
    if feet is not None:
        payload["feet"] = _feet_payload(feet, frame)
    if validation:
        payload["validation"] = {name: _number(values[frame]) for name, values in validation.items()}
    return payload


def _support_name(code: int) -> str:
    try:
        return Support(code).name
    except ValueError:
        raise InvariantError("RetargetResult.support", "codes 0..3 (retarget.result.Support)", str(code)) from None


def _jsonable(value):
    """`value` with numpy types as Python ones and NaN/inf as null, for strict JSON."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _number(value)
    if value is None or isinstance(value, str):
        return value
    return str(value)


def _info(result: RetargetResult) -> dict:
    return {
        "tool": "retarget",
        "tool_version": __version__,
        "source_path": result.source_path,
        "target_model": result.target_model,
        "target_sha256": result.target_sha256,
        "joint_map": result.joint_map,
        "fps": float(result.fps),
        "num_frames": int(result.num_frames),
        "body_names": list(result.body_names),
        "effector_names": list(result.effector_names),
        "options": _jsonable(result.info),
    }


def _source_tree(result: RetargetResult, pos: np.ndarray):
    """Frame ids and world-axis translations of the source skeleton (identity rotations);
    pos: (F, Js, 3) the result's source joint positions, world [m]."""
    names = [SOURCE_FRAME_PREFIX + n for n in result.source_names]
    parents = np.asarray(result.source_parents, dtype=np.int64)
    parent_ids = [fg.WORLD_FRAME if p < 0 else names[p] for p in parents]
    parent_pos = np.where((parents >= 0)[None, :, None], pos[:, np.maximum(parents, 0)], 0.0)
    return parent_ids, names, pos - parent_pos, parents


def write_result_mcap(
    path: str | Path,
    result: RetargetResult,
    encoding: McapEncoding | str = McapEncoding.PROTOBUF,
    start_time_ns: int = 0,
    include_source: bool = False,
    validation: dict | None = None,
    feet=None,
) -> None:
    """Write `result` to `path` as MCAP (see the module docstring for the topics).

    start_time_ns: log time of frame 0 [ns], >= 0.
    include_source: also write `/source/tf` and the source skeleton in `/skeleton` (needs
        `result.source_pos`).
    validation: optional dict name -> F per-frame numbers, published in `/retarget/metrics`
        under ``validation.<name>``.
    feet: the result's `validation.foot_geometry.FootMeasure` for ``feet.<side>`` of the
        metrics (None: measured here on `result.target_model` when that file is readable).
    """
    if int(start_time_ns) < 0:
        raise InvariantError("start_time_ns", "a time >= 0 [ns]", str(start_time_ns))
    source_pos = result.source_pos if include_source else None
    if include_source and source_pos is None:
        raise InvariantError("include_source", "a result with source_pos", "a result without source data")
    if source_pos is not None and not np.all(np.isfinite(source_pos)):
        raise InvariantError("RetargetResult.source_pos", "finite values", "NaN or infinite entries")
    encoding = _encoding(encoding)
    frames = result.num_frames
    checked_validation = _check_validation(validation, frames)
    foot_measure = feet if feet is not None else _measured_feet(result)
    times = frame_times_ns(frames, result.fps, start_time_ns)
    bodies, parent_ids, child_ids, parents_in_list = _body_tree(result)
    world_pos = result.body_pos[:, bodies]
    translations, rotations = fg.local_from_world(parents_in_list, world_pos, result.body_quat[:, bodies])
    feet = _planted_bodies(result, bodies)
    source = _source_tree(result, source_pos) if source_pos is not None else None
    identity = np.tile([1.0, 0.0, 0.0, 0.0], (len(source[1]), 1)) if source is not None else np.zeros((0, 4))

    with McapMotionWriter(path, encoding) as writer:
        writer.write_json(INFO_TOPIC, INFO_SCHEMA, _info(result), times[0])
        for k, time_ns in enumerate(times):
            writer.write(
                TF_TOPIC, fg.frame_transforms(time_ns, parent_ids, child_ids, translations[k], rotations[k]), time_ns
            )
            planted = np.zeros(len(bodies), bool)
            for side, body in enumerate(feet):
                if body is not None and result.contacts[k, side]:
                    planted[body] = True
            scene = fg.skeleton_scene(
                time_ns,
                world_pos[k],
                parents_in_list,
                planted,
                result.effector_targets[k],
                source_pos=None if source_pos is None else source_pos[k],
                source_parents=None if source is None else source[3],
            )
            writer.write(SKELETON_TOPIC, scene, time_ns)
            writer.write_json(
                METRICS_TOPIC,
                METRICS_SCHEMA,
                _metrics(result, k, (time_ns - times[0]) / 1e9, checked_validation, foot_measure),
                time_ns,
            )
            if source is not None:
                writer.write(
                    SOURCE_TF_TOPIC, fg.frame_transforms(time_ns, source[0], source[1], source[2][k], identity), time_ns
                )
