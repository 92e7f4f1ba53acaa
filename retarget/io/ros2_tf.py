"""ROS 2 bags: skeletal motion from `/tf` (`tf2_msgs/msg/TFMessage`, CDR) and `/tf_static`.

Motion-capture drivers in ROS 2 publish each tracked segment as a transform. Read here (through
`mcap-ros2-support`) into the same frames as Foxglove FrameTransforms (`retarget.io.mcap_read`
builds the Motion from them):
- each `geometry_msgs/TransformStamped` gives parent (`header.frame_id`), child, translation and
  rotation; the frame tree follows from the frame ids;
- transforms sharing a header stamp form one frame, so the frame rate comes from the stamps
  (log times only when every stamp is the same, as in bags recorded with unset stamps);
- `/tf_static` transforms hold in every frame (a dynamic transform of the same child wins).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from mcap.records import Channel, Schema
from mcap_ros2.decoder import DecoderFactory

from ..errors import McapReadError

TF_SCHEMA = "tf2_msgs/msg/TFMessage"
TF_ENCODING = "cdr"
STATIC_TOPIC = "/tf_static"

#: The message definition as ROS 2 (and `ros2 bag record`) writes it into MCAP schemas.
TF_MSGDEF = """geometry_msgs/TransformStamped[] transforms
================================================================================
MSG: geometry_msgs/TransformStamped
std_msgs/Header header
string child_frame_id
Transform transform
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: geometry_msgs/Transform
Vector3 translation
Quaternion rotation
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
================================================================================
MSG: geometry_msgs/Quaternion
float64 x 0
float64 y 0
float64 z 0
float64 w 1
"""

# stamp [ns], parent id, child id, translation (x, y, z), rotation (x, y, z, w)
_Stamped = tuple[int, str, str, tuple[float, float, float], tuple[float, float, float, float]]


def is_tf(schema: Schema | None) -> bool:
    return schema is not None and schema.name == TF_SCHEMA


def _transforms(message: Any) -> list[_Stamped]:
    out = []
    for t in message.transforms:
        stamp = int(t.header.stamp.sec) * 1_000_000_000 + int(t.header.stamp.nanosec)
        tr, q = t.transform.translation, t.transform.rotation
        out.append((stamp, t.header.frame_id, t.child_frame_id, (tr.x, tr.y, tr.z), (q.x, q.y, q.z, q.w)))
    return out


def _decoded(
    path: str, schema: Schema, channel: Channel, messages: Sequence[tuple[int, bytes]]
) -> list[tuple[int, list[_Stamped]]]:
    if channel.message_encoding != TF_ENCODING:
        raise McapReadError(
            path,
            f"topic {channel.topic!r}: {TF_SCHEMA} in message encoding "
            f"{channel.message_encoding!r} cannot be read (readable: {TF_ENCODING})",
        )
    try:
        decode = DecoderFactory().decoder_for(channel.message_encoding, schema)
    except Exception as exc:  # the package raises its own and plain errors on a bad definition
        raise McapReadError(
            path, f"topic {channel.topic!r}: unreadable {TF_SCHEMA} definition ({type(exc).__name__}: {exc})"
        ) from None
    if decode is None:
        raise McapReadError(path, f"topic {channel.topic!r}: schema encoding {schema.encoding!r} is not ros2msg")
    out = []
    for index, (log_time, data) in enumerate(messages):
        try:
            out.append((log_time, _transforms(decode(data))))
        except Exception as exc:  # CDR decoding raises struct, index and value errors
            raise McapReadError(
                path,
                f"topic {channel.topic!r}: message {index} (log time {log_time} ns) "
                f"cannot be decoded as {TF_SCHEMA}: {type(exc).__name__}: {exc}",
            ) from None
    return out


def tf_frames(
    path: str,
    schemas: dict[int, Schema],
    channels: Sequence[Channel],
    static_channels: Sequence[Channel],
    messages: dict[int, list[tuple[int, bytes]]],
) -> tuple[np.ndarray, list[dict[str, tuple]]]:
    """Frame times (F,) [ns] and, per frame, child id -> (parent id, translation, rotation)."""
    dynamic: list[tuple[int, int, _Stamped]] = []
    for channel in channels:
        for log_time, transforms in _decoded(path, schemas[channel.schema_id], channel, messages.get(channel.id, [])):
            dynamic.extend((log_time, k, t) for k, t in enumerate(transforms))
    static: dict[str, tuple] = {}
    for channel in static_channels:
        for _, transforms in _decoded(path, schemas[channel.schema_id], channel, messages.get(channel.id, [])):
            for _, parent, child, t, q in transforms:
                static[child] = (parent, t, q)
    if not dynamic:
        raise McapReadError(path, f"topic {channels[0].topic!r} holds messages but no transforms")
    use_log_time = len({item[2][0] for item in dynamic}) == 1 and len({item[0] for item in dynamic}) > 1
    dynamic.sort(key=lambda item: (item[0] if use_log_time else item[2][0], item[0], item[1]))
    times: list[int] = []
    frames: list[dict[str, tuple]] = []
    for log_time, _, (stamp, parent, child, t, q) in dynamic:
        when = log_time if use_log_time else stamp
        if not times or times[-1] != when:
            times.append(when)
            frames.append(dict(static))
        frames[-1][child] = (parent, t, q)
    return np.array(times, dtype=np.int64), frames
