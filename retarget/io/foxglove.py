"""Foxglove messages (protobuf classes of `foxglove-schemas-protobuf`) built from pose arrays.

Everything here takes the package's conventions (Z-up, metres, quaternions (w, x, y, z)) and
converts only when filling a message: Foxglove quaternions are {x, y, z, w}. Times are integer
nanoseconds. `message_to_json` turns any of these messages into the dict form that the official
Foxglove JSON schemas describe (timestamps as {sec, nsec}, enums as integers), so one builder
serves both MCAP encodings.
"""

from __future__ import annotations

import base64
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.descriptor import FieldDescriptor
from google.protobuf.message import Message
from google.protobuf.timestamp_pb2 import Timestamp
from scipy.spatial.transform import Rotation

#: Frame id of the fixed world frame in every message this package writes.
WORLD_FRAME = "world"
_NS_PER_S = 1_000_000_000


def timestamp(time_ns: int) -> Timestamp:
    """Protobuf Timestamp of `time_ns` integer nanoseconds (>= 0)."""
    seconds, nanos = divmod(int(time_ns), _NS_PER_S)
    return Timestamp(seconds=seconds, nanos=nanos)


def local_from_world(
    parents: np.ndarray, world_pos: np.ndarray, world_quat: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Parent-relative poses of every frame from world poses.

    parents: (N,) parent index per frame, -1 when the parent is the world.
    world_pos: (F, N, 3) world positions [m]; world_quat: (F, N, 4) world (w,x,y,z).
    Returns translations (F, N, 3) in the parent frame [m] and rotations (F, N, 4) (w,x,y,z),
    so that ``T_world_child = T_world_parent * T_parent_child``.
    """
    parents = np.asarray(parents, dtype=np.int64)
    f, n = world_pos.shape[:2]
    rot_world = Rotation.from_quat(np.asarray(world_quat, float).reshape(-1, 4), scalar_first=True)
    has_parent = parents >= 0
    parent_idx = np.where(has_parent, parents, 0)
    parent_pos = np.where(has_parent[None, :, None], world_pos[:, parent_idx], 0.0)
    parent_quat = np.where(has_parent[None, :, None], world_quat[:, parent_idx], [1.0, 0.0, 0.0, 0.0])
    rot_parent_inv = Rotation.from_quat(parent_quat.reshape(-1, 4), scalar_first=True).inv()
    translation = rot_parent_inv.apply((world_pos - parent_pos).reshape(-1, 3)).reshape(f, n, 3)
    rotation = (rot_parent_inv * rot_world).as_quat(canonical=True, scalar_first=True).reshape(f, n, 4)
    return translation, rotation


def frame_transforms(
    time_ns: int,
    parent_ids: Sequence[str],
    child_ids: Sequence[str],
    translations: np.ndarray,
    rotations: np.ndarray,
) -> FrameTransforms:
    """One `foxglove.FrameTransforms`: transform k places `child_ids[k]` in `parent_ids[k]`.

    translations: (N, 3) [m] in the parent frame; rotations: (N, 4) (w,x,y,z).
    """
    stamp = timestamp(time_ns)
    out = FrameTransforms()
    for parent, child, t, q in zip(parent_ids, child_ids, translations.tolist(), rotations.tolist()):
        out.transforms.append(
            FrameTransform(
                timestamp=stamp,
                parent_frame_id=parent,
                child_frame_id=child,
                translation=Vector3(x=t[0], y=t[1], z=t[2]),
                rotation=Quaternion(x=q[1], y=q[2], z=q[3], w=q[0]),
            )
        )
    return out


def _color(rgba: tuple[float, float, float, float]) -> Color:
    return Color(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def _pose_at(p: Sequence[float]) -> Pose:
    return Pose(position=Vector3(x=p[0], y=p[1], z=p[2]), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))


@dataclass(frozen=True)
class SceneStyle:
    """Colours (r, g, b, a in [0, 1]) and sizes [m] of the `/skeleton` scene."""

    bone_rgba: tuple[float, float, float, float] = (0.85, 0.85, 0.9, 1.0)
    joint_rgba: tuple[float, float, float, float] = (0.2, 0.5, 1.0, 1.0)
    planted_rgba: tuple[float, float, float, float] = (1.0, 0.35, 0.1, 1.0)
    target_rgba: tuple[float, float, float, float] = (0.1, 0.9, 0.3, 0.9)
    source_rgba: tuple[float, float, float, float] = (1.0, 0.8, 0.1, 0.8)
    bone_thickness_px: float = 3.0
    joint_diameter_m: float = 0.035
    planted_diameter_m: float = 0.07
    target_size_m: float = 0.03


def _bone_lines(pos: np.ndarray, parents: np.ndarray, rgba, thickness_px: float) -> LinePrimitive:
    """LINE_LIST with one segment per joint that has a parent."""
    points = []
    for child, parent in enumerate(parents.tolist()):
        if parent >= 0:
            a, b = pos[parent].tolist(), pos[child].tolist()
            points.append(Point3(x=a[0], y=a[1], z=a[2]))
            points.append(Point3(x=b[0], y=b[1], z=b[2]))
    return LinePrimitive(
        type=LinePrimitive.Type.LINE_LIST,
        pose=_pose_at((0.0, 0.0, 0.0)),
        thickness=thickness_px,
        scale_invariant=True,
        points=points,
        color=_color(rgba),
    )


def skeleton_scene(
    time_ns: int,
    body_pos: np.ndarray,
    body_parents: np.ndarray,
    planted: np.ndarray,
    target_pos: np.ndarray,
    source_pos: np.ndarray | None = None,
    source_parents: np.ndarray | None = None,
    style: SceneStyle = SceneStyle(),
) -> SceneUpdate:
    """One frame of the `/skeleton` scene, in the world frame.

    body_pos: (B, 3) world [m] of the drawn bodies; body_parents: (B,) index, -1 = no bone.
    planted: (B,) bool, bodies drawn as large spheres in the planted colour (feet in contact).
    target_pos: (E, 3) world [m] effector targets, drawn as small cubes (non-finite ones skipped).
    source_pos / source_parents: optional (Js, 3) / (Js,) source skeleton drawn as lines.
    """
    stamp = timestamp(time_ns)
    spheres = []
    for p, is_planted in zip(body_pos.tolist(), planted.tolist()):
        size = style.planted_diameter_m if is_planted else style.joint_diameter_m
        spheres.append(
            SpherePrimitive(
                pose=_pose_at(p),
                size=Vector3(x=size, y=size, z=size),
                color=_color(style.planted_rgba if is_planted else style.joint_rgba),
            )
        )
    cubes = [
        CubePrimitive(
            pose=_pose_at(p),
            size=Vector3(x=style.target_size_m, y=style.target_size_m, z=style.target_size_m),
            color=_color(style.target_rgba),
        )
        for p in target_pos[np.all(np.isfinite(target_pos), axis=-1)].tolist()
    ]
    entities = [
        SceneEntity(
            timestamp=stamp,
            frame_id=WORLD_FRAME,
            id="skeleton",
            frame_locked=False,
            lines=[_bone_lines(body_pos, body_parents, style.bone_rgba, style.bone_thickness_px)],
            spheres=spheres,
            cubes=cubes,
        )
    ]
    if source_pos is not None and source_parents is not None:
        entities.append(
            SceneEntity(
                timestamp=stamp,
                frame_id=WORLD_FRAME,
                id="source",
                frame_locked=False,
                lines=[_bone_lines(source_pos, source_parents, style.source_rgba, style.bone_thickness_px)],
            )
        )
    return SceneUpdate(entities=entities)


_TIME_TYPES = ("google.protobuf.Timestamp", "google.protobuf.Duration")


def _json_value(field: FieldDescriptor, value):
    if field.type == FieldDescriptor.TYPE_MESSAGE:
        if field.message_type.full_name in _TIME_TYPES:
            return {"sec": int(value.seconds), "nsec": int(value.nanos)}
        return message_to_json(value)
    if field.type == FieldDescriptor.TYPE_BYTES:
        return base64.b64encode(value).decode("ascii")
    if field.type == FieldDescriptor.TYPE_ENUM:
        return int(value)
    return value


def message_to_json(message: Message) -> dict:
    """A Foxglove protobuf message as the dict its official JSON schema describes (all fields)."""
    out = {}
    for field in message.DESCRIPTOR.fields:
        value = getattr(message, field.name)
        if field.is_repeated:
            out[field.name] = [_json_value(field, v) for v in value]
        else:
            out[field.name] = _json_value(field, value)
    return out
