"""Skeletal motion out of an MCAP file's `foxglove.FrameTransforms` (or `FrameTransform`) topic,
or a ROS 2 bag's `/tf` (tf2_msgs/msg/TFMessage, CDR; frames from header stamps, `/tf_static`
in every frame: see `retarget.io.ros2_tf`).

What is read:
- Messages of one topic, protobuf (decoded with the file's own descriptors) or JSON. The topic is
  the one given, or else the `foxglove.FrameTransforms` / `foxglove.FrameTransform` topic with
  the most messages.
- All transforms sharing a message log time form one frame; a transform missing from a frame
  keeps its last value (the first one seen, before it first appears), as tf viewers do.
- The hierarchy comes from parent and child frame ids. The top frame (a parent that is never a
  child, e.g. ``world``) is not a joint: when it has a single child, that child is the root and
  its transform gives `Motion.root_translation` and the root rotation; when it has several, the
  top frame itself becomes an identity root. Joint order is depth first, children in order of
  first appearance, so a converted BVH keeps its order.
- Bone offsets are the transforms' translations (frame 0); translations that change over the
  clip (by more than `MOVING_TRANSLATION_M`) are kept per frame in `Motion.local_translations`.
  Leaves whose rotation is identity in every frame are flagged as End Sites.
- fps from the log times: every step must lie within `FRAME_STEP_TOLERANCE` (5 %) of the median
  step, else `McapReadError` (dropped or duplicated frames); the rate is the mean step over the
  clip. A single frame gets `SINGLE_FRAME_FPS`.
- Foxglove data are Z-up metres already: `scale` (metres per file unit) defaults to 1 and `up`
  to "Z"; ``up="Y"`` turns Y-up data into Z-up (offsets C v, rotations C R C^T).

Every problem is a `McapReadError` with one line: not MCAP, truncated or corrupted (chunk and
data-section CRCs are checked), no transform topic (the topics and schemas found are listed),
unknown message encoding, undecodable messages, or transforms that do not form one tree.
"""

from __future__ import annotations

import json
import struct
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from google.protobuf.message import DecodeError
from mcap.exceptions import EndOfFile, McapError
from mcap.records import Channel, Chunk, DataEnd, Message, Schema
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk
from mcap_protobuf.decoder import DecoderFactory

from ..errors import McapReadError, RetargetError
from ..skeleton import Motion, Skeleton
from ..units import basis_to_zup, conjugate_quats
from . import ros2_tf
from .limits import MAX_ABS_VALUE, fps_problem, regular_file_problem

FRAME_TRANSFORMS = "foxglove.FrameTransforms"
FRAME_TRANSFORM = "foxglove.FrameTransform"
# ROS 2 bags (`/tf`, tf2_msgs/msg/TFMessage in CDR) are read by retarget.io.ros2_tf.
TRANSFORM_SCHEMAS = (FRAME_TRANSFORMS, FRAME_TRANSFORM, ros2_tf.TF_SCHEMA)
READABLE_ENCODINGS = ("protobuf", "json", ros2_tf.TF_ENCODING)

#: Largest allowed deviation of a frame step from the median step, as a fraction of the median.
FRAME_STEP_TOLERANCE = 0.05
#: A joint translation varying by more than this [m] over the clip is kept per frame.
MOVING_TRANSLATION_M = 1e-9
#: Frame rate given to a clip of one frame (no step to measure) [1/s].
SINGLE_FRAME_FPS = 30.0
_MAGIC = b"\x89MCAP0\r\n"

try:  # mcap decompresses chunks with zstandard when it is installed
    from zstandard import ZstdError as _ZstdError
    from zstandard import frame_content_size
except ImportError:  # pragma: no cover - without zstandard, mcap refuses zstd chunks itself

    class _ZstdError(Exception):  # type: ignore[no-redef]
        pass

    def frame_content_size(data: bytes) -> int:  # type: ignore[misc]
        return -1


#: What the mcap library and its decompressors raise on damaged bytes (lz4 raises RuntimeError,
#: bad UTF-8 strings UnicodeDecodeError, a ValueError).
_DAMAGE_ERRORS = (
    McapError,
    _ZstdError,
    struct.error,
    ValueError,
    KeyError,
    IndexError,
    OverflowError,
    MemoryError,
    RuntimeError,
)
_MAX_CHUNK_BYTES = 4 * 2**30


@dataclass(frozen=True)
class McapClip:
    """Skeletal motion read from an MCAP file, in the package's conventions.

    skeleton / motion: Z-up, metres, radians, (w, x, y, z); joint names are the frame ids.
    scale_m: metres per file unit applied (1 unless `scale` was given).
    units: "m" (Foxglove's convention) or "given".
    up_axis: the data's up axis: "Z" (Foxglove's convention) unless `up` said otherwise.
    path: the file read; topic / schema_name / encoding: where the transforms came from
        (encoding is the message encoding, "protobuf" or "json").
    frame_time_s: mean time between frames [s].
    """

    skeleton: Skeleton
    motion: Motion
    path: str
    topic: str
    schema_name: str
    encoding: str
    scale_m: float = 1.0
    units: str = "m"
    up_axis: str = "Z"
    frame_time_s: float = field(default=1.0 / SINGLE_FRAME_FPS)


@dataclass
class _Scan:
    """What a pass over the file found: schemas, channels, message counts, candidate messages."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    counts: Counter = field(default_factory=Counter)
    messages: dict[int, list[tuple[int, bytes]]] = field(default_factory=dict)


def _is_candidate(scan: _Scan, channel: Channel, topic: str | None) -> bool:
    schema = scan.schemas.get(channel.schema_id)
    if topic is not None:
        return channel.topic == topic or (ros2_tf.is_tf(schema) and channel.topic == ros2_tf.STATIC_TOPIC)
    return schema is not None and schema.name in TRANSFORM_SCHEMAS


class _ClampedReader:
    """A file whose `read(n)` never asks for more than what is left (a damaged record length
    would otherwise make the buffered reader allocate that many bytes)."""

    def __init__(self, handle: BinaryIO, size: int):
        self._handle = handle
        self._size = size

    def read(self, length: int = -1) -> bytes:
        left = max(self._size - self._handle.tell(), 0)
        return self._handle.read(left if length < 0 else min(length, left))

    def tell(self) -> int:
        return self._handle.tell()


def _check_chunk_size(path: str, chunk: Chunk) -> None:
    """Refuse implausible chunk sizes before decompressing (a damaged size would be allocated)."""
    declared = chunk.uncompressed_size
    if chunk.compression == "zstd":
        try:
            in_frame = frame_content_size(chunk.data)
        except _ZstdError as exc:
            raise McapReadError(path, f"corrupted MCAP: a zstd chunk has a bad frame header ({exc})") from None
        if in_frame >= 0 and in_frame != declared:
            raise McapReadError(
                path, f"corrupted MCAP: a chunk declares {declared} uncompressed bytes, its zstd frame {in_frame}"
            )
    if declared > _MAX_CHUNK_BYTES:
        raise McapReadError(path, f"corrupted MCAP: a chunk declares {declared} uncompressed bytes")


def _truncated(path: str, at: int, size: int, complete_end: bool) -> McapReadError:
    if not complete_end:
        return McapReadError(
            path,
            f"truncated MCAP: the file ends at byte {size} inside a record (read up to byte "
            f"{at}) and lacks the closing footer and magic: cut short by an "
            f"interrupted copy or recording?",
        )
    return McapReadError(path, f"corrupted MCAP: a record runs past its space (at byte {at} of {size})")


def _scan(path: str, stream: BinaryIO, size: int, topic: str | None, complete_end: bool) -> _Scan:
    """Read every record once, checking CRCs; raises McapReadError on any damage.

    complete_end: the file ends with the MCAP magic (else a damage is reported as a cut).
    """
    scan = _Scan()
    clamped = _ClampedReader(stream, size)
    # _ClampedReader is a file as far as StreamReader goes (read, tell).
    reader = StreamReader(
        clamped,  # type: ignore[arg-type]
        emit_chunks=True,
        validate_crcs=True,
        record_size_limit=size,
    )
    data_ended = False

    def take(record) -> None:
        if isinstance(record, Schema):
            scan.schemas[record.id] = record
        elif isinstance(record, Channel):
            scan.channels[record.id] = record
            if _is_candidate(scan, record, topic):
                scan.messages.setdefault(record.id, [])
        elif isinstance(record, Message):
            scan.counts[record.channel_id] += 1
            kept = scan.messages.get(record.channel_id)
            if kept is not None:
                kept.append((record.log_time, record.data))

    try:
        for record in reader.records:
            if isinstance(record, DataEnd):
                data_ended = True
            elif data_ended:
                continue  # summary records repeat the data section's; they are not CRC-checked
            elif isinstance(record, Chunk):
                if record.compression not in ("", "zstd", "lz4"):
                    raise McapReadError(
                        path, f"unsupported chunk compression {record.compression!r} (readable: none, zstd, lz4)"
                    )
                _check_chunk_size(path, record)
                for inner in breakup_chunk(record, validate_crc=True):
                    take(inner)
            else:
                take(record)
    except McapReadError:
        raise
    except (EndOfFile, struct.error):  # struct: a record's fields cut short by the end of the file
        raise _truncated(path, stream.tell(), size, complete_end) from None
    except CRCValidationError as exc:
        raise McapReadError(path, f"corrupted MCAP: {exc}") from None
    except _DAMAGE_ERRORS as exc:
        if not complete_end:  # a record's length pointing past the end of a cut file
            raise _truncated(path, stream.tell(), size, complete_end) from None
        raise McapReadError(path, f"corrupted MCAP: {type(exc).__name__}: {exc}") from None
    return scan


#: Message encodings of the MCAP format registry (others are flagged "unknown" in messages).
_KNOWN_ENCODINGS = ("ros1", "cdr", "protobuf", "flatbuffer", "capnproto", "cbor", "msgpack", "json")


def _describe_topics(scan: _Scan) -> str:
    parts = []
    for channel in sorted(scan.channels.values(), key=lambda c: c.topic):
        schema = scan.schemas.get(channel.schema_id)
        schema_text = f"{schema.name} ({schema.encoding or 'no'} schema)" if schema else "no schema"
        known = "" if channel.message_encoding in _KNOWN_ENCODINGS else "unknown "
        parts.append(
            f"{channel.topic} [{schema_text}, {known}message encoding {channel.message_encoding!r}, "
            f"{scan.counts[channel.id]} messages]"
        )
    return "; ".join(parts) if parts else "none"


def _select_channels(path: str, scan: _Scan, topic: str | None) -> list[Channel]:
    if topic is not None:
        chosen = [c for c in scan.channels.values() if c.topic == topic]
        if not chosen:
            raise McapReadError(path, f"no topic {topic!r}; topics found: {_describe_topics(scan)}")
    else:
        by_topic: dict[str, list[Channel]] = {}
        for channel in scan.channels.values():
            if _is_candidate(scan, channel, None):
                by_topic.setdefault(channel.topic, []).append(channel)
        if not by_topic:
            raise McapReadError(
                path,
                f"no {FRAME_TRANSFORMS}, {FRAME_TRANSFORM} or {ros2_tf.TF_SCHEMA} topic; "
                f"topics found: {_describe_topics(scan)}",
            )
        best = max(
            by_topic, key=lambda t: (t != ros2_tf.STATIC_TOPIC, sum(scan.counts[c.id] for c in by_topic[t]), t == "/tf")
        )
        chosen = by_topic[best]
    for channel in chosen:
        schema = scan.schemas.get(channel.schema_id)
        name = schema.name if schema else "no schema"
        if name not in TRANSFORM_SCHEMAS:
            raise McapReadError(
                path,
                f"topic {channel.topic!r} carries {name}, expected {FRAME_TRANSFORMS}, "
                f"{FRAME_TRANSFORM} or {ros2_tf.TF_SCHEMA}; topics found: {_describe_topics(scan)}",
            )
        if channel.message_encoding not in READABLE_ENCODINGS:
            known = "" if channel.message_encoding in _KNOWN_ENCODINGS else "unknown "
            raise McapReadError(
                path,
                f"topic {channel.topic!r}: {known}message encoding "
                f"{channel.message_encoding!r} cannot be read (readable: "
                f"{', '.join(READABLE_ENCODINGS)})",
            )
    if sum(scan.counts[c.id] for c in chosen) == 0:
        raise McapReadError(path, f"topic {chosen[0].topic!r} holds no messages")
    return chosen


# A transform as read: parent id, child id, translation (x, y, z), rotation (x, y, z, w).
_Transform = tuple[str, str, tuple[float, float, float], tuple[float, float, float, float]]


def _protobuf_transforms(message: Any) -> list[_Transform]:
    items = message.transforms if hasattr(message, "transforms") else [message]
    return [
        (
            t.parent_frame_id,
            t.child_frame_id,
            (t.translation.x, t.translation.y, t.translation.z),
            (t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w),
        )
        for t in items
    ]


def _xyz(obj: Any, keys: str, default: tuple) -> tuple:
    if obj is None:
        return default
    values = tuple(obj[k] for k in keys)
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        raise TypeError(f"non-numeric {keys} components {values}")
    out = []
    for value in values:
        try:
            out.append(float(value))
        except OverflowError:  # a JSON integer of hundreds of digits
            raise ValueError(
                f"{keys} component {str(value)[:20]}... ({len(str(value))} digits) is beyond +-{MAX_ABS_VALUE:g}"
            ) from None
    return tuple(out)


def _json_transforms(message: Any) -> list[_Transform]:
    items = message["transforms"] if "transforms" in message else [message]
    out = []
    for t in items:
        parent, child = t["parent_frame_id"], t["child_frame_id"]
        if not (isinstance(parent, str) and isinstance(child, str)):
            raise TypeError("frame ids must be strings")
        out.append(
            (
                parent,
                child,
                _xyz(t.get("translation"), "xyz", (0.0, 0.0, 0.0)),
                _xyz(t.get("rotation"), "xyzw", (0.0, 0.0, 0.0, 1.0)),
            )
        )
    return out


def _decoder(path: str, scan: _Scan, channel: Channel) -> Callable[[bytes], list[_Transform]]:
    schema = scan.schemas[channel.schema_id]
    if channel.message_encoding == "json":
        return lambda data: _json_transforms(json.loads(data))
    if schema.encoding != "protobuf":
        raise McapReadError(
            path,
            f"topic {channel.topic!r}: protobuf messages need a protobuf schema, "
            f"got schema encoding {schema.encoding!r}",
        )
    try:
        decode = DecoderFactory().decoder_for(channel.message_encoding, schema)
    except (McapError, DecodeError, TypeError, ValueError, KeyError) as exc:
        raise McapReadError(
            path, f"topic {channel.topic!r}: unreadable protobuf schema {schema.name} ({exc})"
        ) from None
    if decode is None:
        raise McapReadError(path, f"topic {channel.topic!r}: no protobuf decoder for schema {schema.name}")
    return lambda data: _protobuf_transforms(decode(data))


def _frames(path: str, scan: _Scan, channels: list[Channel]) -> tuple[np.ndarray, list[dict[str, tuple]]]:
    """Log times (F,) [ns] and, per frame, child id -> (parent id, translation, rotation)."""
    timed: list[tuple[int, int, list[_Transform]]] = []
    for channel in channels:
        decode = _decoder(path, scan, channel)
        for index, (log_time, data) in enumerate(scan.messages.get(channel.id, [])):
            try:
                transforms = decode(data)
            except (
                DecodeError,
                McapError,
                ValueError,
                TypeError,
                KeyError,
                AttributeError,
                RecursionError,
                UnicodeDecodeError,
            ) as exc:
                raise McapReadError(
                    path,
                    f"topic {channel.topic!r}: message {index} (log time {log_time} ns) "
                    f"cannot be decoded as {scan.schemas[channel.schema_id].name}: "
                    f"{type(exc).__name__}: {exc}",
                ) from None
            timed.append((log_time, index, transforms))
    timed.sort(key=lambda item: (item[0], item[1]))
    _check_distinct_times(path, channels[0].topic, timed)
    times: list[int] = []
    frames: list[dict[str, tuple]] = []
    for log_time, _, transforms in timed:
        if not times or times[-1] != log_time:
            times.append(log_time)
            frames.append({})
        for parent, child, t, q in transforms:
            frames[-1][child] = (parent, t, q)
    if not any(frames):
        raise McapReadError(path, f"topic {channels[0].topic!r} holds messages but no transforms")
    # Relative to the first frame: MCAP log times are unsigned 64-bit and may pass 2^63.
    return np.array([t - times[0] for t in times], dtype=np.int64), frames


def _check_distinct_times(path: str, topic: str, timed: list[tuple[int, int, list[_Transform]]]) -> None:
    """Refuse a clip whose messages all share one log time while giving a frame id several
    different transforms: frames without timestamps, which would collapse into one frame."""
    if len(timed) < 2 or timed[0][0] != timed[-1][0]:
        if timed and timed[-1][0] - timed[0][0] >= 2**63:
            raise McapReadError(
                path, f"topic {topic!r}: the log times span {timed[-1][0] - timed[0][0]} ns, beyond 2^63 ns (292 years)"
            )
        return
    seen: dict[str, tuple] = {}
    for _, _, transforms in timed:
        for parent, child, t, q in transforms:
            if seen.setdefault(child, (parent, t, q)) != (parent, t, q):
                raise McapReadError(
                    path,
                    f"topic {topic!r}: all {len(timed)} messages share one log time "
                    f"({timed[0][0]} ns) but give frame {child!r} different transforms: "
                    "several frames without timestamps cannot be told apart "
                    "(expected one log time per frame)",
                )


def _hierarchy(path: str, topic: str, frames: list[dict[str, tuple]]) -> tuple[str, list[str], dict[str, str]]:
    """(top frame, joints in depth-first order, child -> parent)."""
    parent_of: dict[str, str] = {}
    for frame in frames:
        for child, (parent, _, _) in frame.items():
            known = parent_of.setdefault(child, parent)
            if known != parent:
                raise McapReadError(path, f"topic {topic!r}: frame {child!r} has two parents, {known!r} and {parent!r}")
            if child == parent:
                raise McapReadError(path, f"topic {topic!r}: frame {child!r} is its own parent")
    children: dict[str, list[str]] = {}
    for child, parent in parent_of.items():  # insertion order = first appearance
        children.setdefault(parent, []).append(child)
    tops = [p for p in children if p not in parent_of]
    if len(tops) != 1:
        detail = f"separate trees under {', '.join(map(repr, tops))}" if tops else "a cycle"
        raise McapReadError(path, f"topic {topic!r}: the transforms form {detail}; expected one tree")
    order: list[str] = []
    stack = [tops[0]]
    while stack:
        name = stack.pop()
        order.append(name)
        stack.extend(reversed(children.get(name, [])))
    if len(order) - 1 != len(parent_of):
        raise McapReadError(path, f"topic {topic!r}: some frames form a cycle, unreachable from {tops[0]!r}")
    return tops[0], order[1:], parent_of


def _fill(values: np.ndarray, present: np.ndarray) -> np.ndarray:
    """Forward fill missing frames (then back fill the start) along axis 0, per joint."""
    f = values.shape[0]
    idx = np.where(present, np.arange(f)[:, None], 0)
    np.maximum.accumulate(idx, axis=0, out=idx)
    first = np.argmax(present, axis=0)
    idx = np.where(np.maximum.accumulate(present, axis=0), idx, first[None, :])
    return np.take_along_axis(values, idx[..., None], axis=0)


def _fps(path: str, topic: str, times: np.ndarray) -> float:
    if len(times) == 1:
        return SINGLE_FRAME_FPS
    steps = np.diff(times).astype(float)
    median = float(np.median(steps))
    deviation = np.abs(steps - median) / median
    worst = int(np.argmax(deviation))
    if deviation[worst] > FRAME_STEP_TOLERANCE:
        raise McapReadError(
            path,
            f"topic {topic!r}: irregular frame times: median step {median / 1e6:.3f} ms but step {worst} "
            f"(at +{times[worst] / 1e9:.6f} s) is {steps[worst] / 1e6:.3f} ms; every step must be within "
            f"{FRAME_STEP_TOLERANCE:.0%} of the median (dropped or duplicated frames?)",
        )
    fps = (len(times) - 1) * 1e9 / float(times[-1] - times[0])
    problem = fps_problem(fps)
    if problem is not None:
        raise McapReadError(
            path, f"topic {topic!r}: the log times give a frame rate of {problem} (median step {median:.6g} ns)"
        )
    return fps


def _motion(path: str, topic: str, times: np.ndarray, frames: list[dict[str, tuple]], scale: float) -> Motion:
    top, joints, parent_of = _hierarchy(path, topic, frames)
    f = len(frames)
    top_children = [j for j in joints if parent_of[j] == top]
    names = joints if len(top_children) == 1 else [top] + joints
    index = {name: k for k, name in enumerate(names)}
    parents = np.array([-1] + [index[parent_of[n]] for n in names[1:]], dtype=np.int64)
    trans = np.zeros((f, len(names), 3))
    quat_xyzw = np.zeros((f, len(names), 4))
    quat_xyzw[..., 3] = 1.0
    present = np.zeros((f, len(names)), bool)
    present[:, 0] = len(top_children) != 1  # an identity top root is always "present"
    for k, frame in enumerate(frames):
        for child, (_, t, q) in frame.items():
            j = index[child]
            trans[k, j] = t
            quat_xyzw[k, j] = q
            present[k, j] = True
    _check_values(path, topic, names, times, trans, quat_xyzw, present)
    trans = _fill(trans, present) * scale
    quat_xyzw = _fill(quat_xyzw, present)
    quat = quat_xyzw[..., [3, 0, 1, 2]]
    norms = np.linalg.norm(quat, axis=-1, keepdims=True)
    # An all-zero quaternion is an unset protobuf field: identity, as Foxglove shows it.
    quat = np.where(norms > 1e-12, quat / np.where(norms > 1e-12, norms, 1.0), [1.0, 0.0, 0.0, 0.0])
    moving = np.any(np.abs(trans[:, 1:] - trans[:1, 1:]) > MOVING_TRANSLATION_M)
    is_leaf = np.ones(len(names), bool)
    is_leaf[parents[1:]] = False
    identity = np.all(np.abs(np.abs(quat[..., 0]) - 1.0) < 1e-12, axis=0)
    end_site = is_leaf & identity
    end_site[0] = False
    skeleton = Skeleton(tuple(names), parents, trans[0], end_site)
    return Motion(skeleton, _fps(path, topic, times), trans[:, 0], quat, trans if moving else None)


#: Quaternion norms accepted (then normalised): ROS tf2 already refuses a norm off 1 by more
#: than 1 %; a factor of 2 is no rounding of a unit quaternion but another number entirely.
QUAT_NORM_RANGE = (0.5, 2.0)


def _check_values(
    path: str,
    topic: str,
    names: list[str],
    times: np.ndarray,
    trans: np.ndarray,
    quat_xyzw: np.ndarray,
    present: np.ndarray,
) -> None:
    """Refuse non-finite or absurd numbers as read: translations (F, J, 3) [file units] beyond
    `MAX_ABS_VALUE`, rotations (F, J, 4) whose norm is outside `QUAT_NORM_RANGE` (all-zero
    rotations are unset fields, read as identity)."""

    def where(k: int, j: int) -> str:
        return f"topic {topic!r}: frame {names[j]!r} at log time +{times[k] / 1e9:.6f} s"

    bad = ~(np.abs(trans) <= MAX_ABS_VALUE) & present[..., None]  # NaN compares False
    if bad.any():
        k, j, c = np.argwhere(bad)[0]
        raise McapReadError(
            path,
            f"{where(k, j)}: translation {'xyz'[c]} = {float(trans[k, j, c])!r} is not a finite "
            f"number within +-{MAX_ABS_VALUE:g}",
        )
    biggest = np.max(np.abs(quat_xyzw), axis=-1)
    finite = np.all(np.isfinite(quat_xyzw), axis=-1)
    safe = np.where(finite & (biggest > 0), biggest, 1.0)
    norms = np.where(finite, np.linalg.norm(quat_xyzw / safe[..., None], axis=-1) * safe, np.nan)
    lo, hi = QUAT_NORM_RANGE
    bad = present & (biggest > 0) & ~((norms >= lo) & (norms <= hi))
    if bad.any():
        k, j = np.argwhere(bad)[0]
        raise McapReadError(
            path,
            f"{where(k, j)}: rotation (x, y, z, w) = {tuple(quat_xyzw[k, j].tolist())} has "
            f"norm {norms[k, j]:.6g}; expected a unit quaternion (norm {lo:g} to {hi:g})",
        )


def _to_zup(motion: Motion, basis: np.ndarray) -> Motion:
    """`motion` expressed in Z-up axes: v' = C v, R' = C R C^T (see retarget.units)."""
    skel = motion.skeleton
    local = motion.local_translations
    return Motion(
        Skeleton(skel.names, skel.parents, skel.offsets @ basis.T, skel.end_site),
        motion.fps,
        motion.root_translation @ basis.T,
        conjugate_quats(motion.local_rotations, basis),
        None if local is None else local @ basis.T,
    )


def load_mcap(
    path: str | Path, topic: str | None = None, scale: float | None = None, up: str | None = None
) -> McapClip:
    """Read skeletal motion from the `foxglove.FrameTransforms` topic of an MCAP file.

    topic: the topic to read; None picks the transform topic with the most messages.
    scale: metres per file length unit (None: 1, Foxglove data are in metres).
    up: the data's up axis, "Z" (None: Foxglove's convention) or "Y" (turned into Z-up).
    Raises `McapReadError` (one line naming the file) on any unreadable input.
    """
    path_text = str(path)
    if scale is not None and not (np.isfinite(scale) and scale > 0):
        raise McapReadError(path_text, f"scale must be a positive number of metres per unit, got {scale!r}")
    up_axis = "Z" if up is None else str(up).upper()
    basis = basis_to_zup(up_axis)  # UnknownNameError listing the valid axes
    problem = regular_file_problem(path)
    if problem is not None:
        raise McapReadError(path_text, problem)
    try:
        handle = open(path, "rb")
    except OSError as exc:
        raise McapReadError(path_text, f"cannot read: {exc.strerror or exc}") from None
    with handle:
        head = handle.read(len(_MAGIC))
        handle.seek(0, 2)
        size = handle.tell()
        handle.seek(max(size - len(_MAGIC), 0))
        complete_end = size >= 2 * len(_MAGIC) and handle.read(len(_MAGIC)) == _MAGIC
        handle.seek(0)
        if size == 0:
            raise McapReadError(path_text, "empty file, not an MCAP file")
        if head != _MAGIC:
            raise McapReadError(
                path_text, f"not an MCAP file (starts with {head!r}, expected the MCAP magic {_MAGIC!r})"
            )
        scan = _scan(path_text, handle, size, topic, complete_end)
    channels = _select_channels(path_text, scan, topic)
    schema_name = scan.schemas[channels[0].schema_id].name
    if ros2_tf.is_tf(scan.schemas[channels[0].schema_id]):
        static = [
            c
            for c in scan.channels.values()
            if c.topic == ros2_tf.STATIC_TOPIC and c not in channels and ros2_tf.is_tf(scan.schemas.get(c.schema_id))
        ]
        try:
            times, frames = ros2_tf.tf_frames(path_text, scan.schemas, channels, static, scan.messages)
        except OverflowError:  # frame times past 2^63 ns do not fit its int64 array
            raise McapReadError(
                path_text,
                f"topic {channels[0].topic!r}: frame times at or past 2^63 ns "
                "(year 2262) cannot be read from a ROS 2 bag",
            ) from None
        times = times - times[0]  # relative, as for Foxglove transforms
    else:
        times, frames = _frames(path_text, scan, channels)
    try:
        motion = _motion(path_text, channels[0].topic, times, frames, 1.0 if scale is None else float(scale))
        if up_axis != "Z":
            motion = _to_zup(motion, basis)
    except McapReadError:
        raise
    except RetargetError as exc:  # a Skeleton / Motion invariant the data break
        raise McapReadError(path_text, f"topic {channels[0].topic!r}: {exc}") from None
    return McapClip(
        skeleton=motion.skeleton,
        motion=motion,
        path=path_text,
        topic=channels[0].topic,
        schema_name=schema_name,
        encoding=channels[0].message_encoding,
        scale_m=1.0 if scale is None else float(scale),
        units="m" if scale is None else "given",
        up_axis=up_axis,
        frame_time_s=1.0 / motion.fps,
    )
