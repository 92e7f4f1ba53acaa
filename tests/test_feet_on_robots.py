"""Planted feet on models other than the bundled humanoids (issue 13's tolerances, issue 14's
models): the CMU sample's standing part (its first 240 frames: the actor stands, then jumps; the test
looks at the longest double support)
onto every robot family of the `robots` extra, bare (no map), measured on the result's geometry
(`validation.foot_geometry`). Skips when the extra is not installed."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
from robot_models import require

from retarget.contacts import contact_phases
from retarget.io import load_clip
from retarget.jointmap import load_target_map, resolve_source_map
from retarget.mjcf import KinematicTree, prepare_target
from retarget.pipeline import RunOptions, retarget_motion
from retarget.resources import sample_path
from retarget.validation.foot_geometry import measure_feet

FRAMES = 240
#: Issue 13: skid mean <= 1 cm/s, penetration <= 5 mm; flat-footed targets keep the sole tilt
#: under 5 degrees in stance.
SKID_MEAN_CM_S = 1.0
PENETRATION_MM = 5.0
TILT_DEG = 5.0

#: One model per family: pitch-only ankle (H1), yaw-and-pitch ankle (dm_control's CMU humanoid,
#: and its Y-up walker without free joint), ankle chains whose roll link carries the sole (G1,
#: Apollo, Berkeley Humanoid), a 0.5 m robot (OP3).
MODELS = ("h1", "humanoid_CMU", "humanoid_CMU_V2020", "g1", "apollo", "berkeley_humanoid", "op3")


@pytest.fixture(scope="module", params=MODELS)
def walk_on_robot(request):
    path = require(request.param)
    clip = load_clip(sample_path())
    source_map = resolve_source_map(clip.motion)
    model, _ = prepare_target(path)
    tree = KinematicTree.from_model(model, str(path), hashlib.sha256(path.read_bytes()).hexdigest())
    target_map = load_target_map(tree, None, model)
    out = retarget_motion(
        clip.motion.frames(slice(0, FRAMES)), source_map, tree, target_map, model, RunOptions(), str(sample_path())
    )
    return request.param, model, tree, out


def standing_frames(out) -> np.ndarray:
    """The longest run of frames where the result plants both feet (its double support)."""
    both = out.result.contacts.all(axis=1)
    start, end = max(contact_phases(both), key=lambda p: p[1] - p[0])
    return np.arange(start, end)


def test_planted_feet_rest_flat_on_the_floor_in_double_support(walk_on_robot):
    name, model, tree, out = walk_on_robot
    frames = standing_frames(out)
    assert frames.size >= 100, (name, frames.size)  # the actor stands for 1.8 s before the jump
    feet = tuple(tree.body(b) for b in out.result.info["foot_bodies"])
    figures = measure_feet(model, out.result.qpos[frames], out.result.fps, feet=feet).figures
    assert figures["touching_share"] >= 0.95, (name, figures)  # both feet on the floor, not floating
    assert figures["penetration_max_mm"] <= PENETRATION_MM, (name, figures)
    assert figures["skid_mean_cm_s"] <= SKID_MEAN_CM_S, (name, figures)
    assert figures["tilt_p95_deg"] < TILT_DEG, (name, figures)
    assert np.all(np.isfinite(out.result.qpos))
