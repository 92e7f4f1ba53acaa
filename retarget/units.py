"""Guessing a clip's length unit and up axis from the skeleton's standing height.

Rule (used when the caller gives no `scale` / `up`):

1. Points measured: every joint and End Site except reference nodes above the body (a root
   with a single child above the first branching joint, e.g. Bandai's joint_Root left at the
   origin while the body walks 4 m away). A chain without branches keeps all its joints.
2. Poses looked at: the rest pose (OFFSETs only, all rotations identity) and the first frame.
   Some rigs (e.g. Bandai's) keep their bones along local X in the rest pose and only stand up
   once the first frame's rotations apply, so both are measured and the larger extent counts.
3. Up axis: BVH is Y-up by convention, so Y wins unless the skeleton is clearly taller along Z
   (extent along Z more than `Z_UP_RATIO` times the extent along Y).
4. Height in file units = extent (highest minus lowest joint or End Site) along the up axis.
5. Unit: the first row of `LENGTH_UNITS` whose height range (an adult or child of about
   0.5-3 m) contains that height. A height outside every range (a toy chain, a robot arm)
   falls back to centimetres, BVH's most common unit, labelled "cm (assumed)".

CMU's unit is 1/0.45 inch = 0.056444 m, so a CMU subject stands about 25-35 file units tall;
classic Biovision files are in inches (about 70); Mixamo, Bandai and most exporters use cm.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .conventions import R_ZUP_FROM_YUP
from .errors import UnknownNameError
from .kinematics import forward_kinematics_matrices
from .skeleton import Motion, Skeleton

UP_AXES = ("Y", "Z")
Z_UP_RATIO = 1.5
CMU_UNIT_M = 0.0254 / 0.45


@dataclass(frozen=True)
class LengthUnit:
    """A file length unit and the standing heights [file units] that identify it."""

    label: str
    scale_m: float
    min_height: float
    max_height: float


LENGTH_UNITS = (
    LengthUnit("m", 1.0, 0.5, 3.0),
    LengthUnit(f"cmu ({CMU_UNIT_M:.6f} m)", CMU_UNIT_M, 10.0, 45.0),
    LengthUnit("in", 0.0254, 45.0, 85.0),
    LengthUnit("cm", 0.01, 85.0, 300.0),
    LengthUnit("mm", 0.001, 850.0, 3000.0),
)
ASSUMED_UNIT = LengthUnit("cm (assumed)", 0.01, 0.0, np.inf)


def basis_to_zup(up: str) -> np.ndarray:
    """(3, 3) matrix C taking file coordinates with up axis `up` to Z-up ones (v' = C v)."""
    if up not in UP_AXES:
        raise UnknownNameError("up axis", up, UP_AXES)
    return R_ZUP_FROM_YUP if up == "Y" else np.eye(3)


def conjugate_quats(quats: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """(..., 4) (w,x,y,z) quaternions of R -> those of C R C^T for a proper rotation C.

    Conjugating by C turns the rotation axis by C and keeps the angle, so only the vector part
    changes; much cheaper than composing scipy Rotations for whole clips."""
    out = np.array(quats, dtype=float, copy=True)
    out[..., 1:] = out[..., 1:] @ np.asarray(basis).T
    return out


def _extent(points: np.ndarray, axis: int) -> float:
    return float(points[:, axis].max() - points[:, axis].min())


def detect_up_axis(poses: Sequence[np.ndarray]) -> str:
    """ "Y" or "Z" from world joint positions (J, 3) [file units] of one or more poses."""
    tall_y = max(_extent(p, 1) for p in poses)
    tall_z = max(_extent(p, 2) for p in poses)
    return "Z" if tall_z > Z_UP_RATIO * tall_y else "Y"


def height_along(poses: Sequence[np.ndarray], up: str) -> float:
    """Largest extent along `up` over the poses [same unit as the positions]."""
    return max(_extent(p, UP_AXES.index(up) + 1) for p in poses)


def detect_unit(height: float) -> LengthUnit:
    """The length unit under which a skeleton `height` file units tall is a plausible person."""
    for unit in LENGTH_UNITS:
        if unit.min_height <= height < unit.max_height:
            return unit
    return ASSUMED_UNIT


def body_joints(skeleton: Skeleton) -> np.ndarray:
    """Indices of the joints that belong to the body: all but a single-child chain of
    reference nodes from the root down to the first joint with several children."""
    joint = 0
    while len(kids := skeleton.children(joint)) == 1:
        joint = kids[0]
    if not kids:  # an unbranched chain: no way to tell reference nodes, keep everything
        return np.arange(skeleton.num_joints)
    return np.array([j for j in range(skeleton.num_joints) if j >= joint])


def reference_poses(motion: Motion) -> list[np.ndarray]:
    """World positions (B, 3) of the body joints (`body_joints`) in the rest pose and in the
    first frame [motion's units]."""
    skel = motion.skeleton
    rest = np.zeros((skel.num_joints, 3))
    for j, parent in enumerate(skel.parents):
        rest[j] = skel.offsets[j] + (rest[parent] if parent >= 0 else 0.0)
    first = Motion(
        skel,
        motion.fps,
        motion.root_translation[:1],
        motion.local_rotations[:1],
        None if motion.local_translations is None else motion.local_translations[:1],
    )
    body = body_joints(skel)
    return [rest[body], forward_kinematics_matrices(first)[0][0][body]]


def standing_height_m(motion: Motion) -> float:
    """Standing height [m] of a Z-up motion in metres: highest minus lowest point along Z,
    the larger of the rest pose and the first frame."""
    return height_along(reference_poses(motion), "Z")
