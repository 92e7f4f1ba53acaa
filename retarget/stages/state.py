"""What the stages of a run share: the run's fixed inputs (`RunContext`) and what the stages have
made so far (`RunState`).

Every stage is a function `(RunContext, RunState) -> RunState` that reads the fields earlier
stages filled and returns a new state (`dataclasses.replace`) with its own fields filled; the
order is `pipeline.STAGES`. A field is None until its stage has run.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, TypeVar

import mujoco
import numpy as np

from ..errors import InvariantError
from ..ik import IKProblem, IKResult
from ..jointmap import SourceMap, TargetMap
from ..mjcf import KinematicTree
from ..options import RunOptions
from ..planting import SupportPlan
from ..scaling import ScaledSource
from ..skeleton import Motion

if TYPE_CHECKING:
    from ..effectors import FootSole
    from ..validation.foot_geometry import FootMeasure


@dataclass(frozen=True, eq=False)
class RunContext:
    """The fixed inputs of a run.

    source_map: the clip's joint roles; tree, model: the target model (the same prepared model);
    target_map: the target's roles, points and solver hints; options: the run's options;
    source_path: the clip's file, for the result's info ("" in memory); initial_qpos: maps the
    scaled clip to its (F, nq) initial guess instead of the rotation transfer (None: transfer).
    """

    source_map: SourceMap
    tree: KinematicTree
    target_map: TargetMap
    model: mujoco.MjModel
    options: RunOptions = RunOptions()
    source_path: str = ""
    initial_qpos: Callable[[Motion], np.ndarray] | None = None


@dataclass(frozen=True, eq=False)
class SourcePose:
    """The scaled source and the target posed by rotation transfer (every frame's initial guess).

    positions: (F, J, 3) world joint positions of the scaled source [m].
    ankles, toes: (2,) joint indices of the source's left / right ankle and toe (the ankle's
        first child when the map names no toe).
    qpos: (F, nq) the transferred target pose.
    body_pos: (F, B, 3) world [m] and body_quat: (F, B, 4) world (w, x, y, z) of `qpos`.
    steps: (F-1, C) step of each hinge/slide column that the source's own motion accounts for
        (`coherence.source_steps`) [rad or m].
    """

    positions: np.ndarray
    ankles: tuple[int, ...]
    toes: tuple[int, ...]
    qpos: np.ndarray
    body_pos: np.ndarray
    body_quat: np.ndarray
    steps: np.ndarray


@dataclass(frozen=True, eq=False)
class TargetFeet:
    """The target's feet.

    bodies: (left, right) the bodies the feet stand on (`effectors.sole_body`: the last link of
    each ankle chain); rest_quat: (2, 4) their world (w, x, y, z) in the
    rest pose; outlines: per foot the corners (K, 3) of its geoms' bounding boxes in the body
    frame [m] (footprints of the support polygon); soles: per foot its `FootSole` (the exact
    lowest points); rest_heights: (2,) height of each foot body above its sole, flat [m];
    can_level: both ankles can tilt the sole about two horizontal axes (`ankle_can_level`);
    where they cannot, planted soles are as flat as the legs reach (`planting.reachable_plan`).
    """

    bodies: tuple[int, ...]
    rest_quat: np.ndarray
    outlines: tuple[np.ndarray, ...]
    soles: tuple[FootSole, ...]
    rest_heights: np.ndarray
    can_level: bool


@dataclass(frozen=True, eq=False)
class Contacts:
    """The feet's contacts with the floor.

    contacts: (F, 2) bool, left / right foot planted (before the support plan splits drifting
    phases); flat_feet: planted soles rest flat on the floor, or as flat as the legs reach
    (`options.flat_feet`; else each phase keeps its mean transferred foot pose);
    source_feet: the scaled source's feet measured on their joints (`measure_source_feet`).
    """

    contacts: np.ndarray
    flat_feet: bool
    source_feet: FootMeasure


@dataclass(frozen=True, eq=False)
class RunState:
    """What the stages have made so far (see the module docstring).

    motion: the clip as given (without its leading reference frame once that is dropped); None
        in a state made by hand for a solve pass alone.
    dropped_reference_frame: the leading frame was a reference pose and was dropped.
    scaled: the clip scaled to the target (`scale_source`).
    source: the scaled source's joints and the transferred target pose.
    feet: the target's feet; contacts: the feet's contacts; plan: the support plan.
    problem: the IK problem of the clip (goals, bases, initial poses).
    goals: (F, E, 3) world [m] position goals the later passes keep (`problem.target_pos`
        with the balance shifts); errors are reported against `problem.target_pos`.
    solved: the latest solution of the problem.
    rolling: (F, 2) bool, the held foot rolls over its toe or heel edge instead of lying flat on
        its plant (`stages.contacts.roll_planted_feet`, or `stages.pelvis`, which starts from flat
        plants); None while none does.
    """

    motion: Motion | None = None
    dropped_reference_frame: bool = False
    scaled: ScaledSource | None = None
    source: SourcePose | None = None
    feet: TargetFeet | None = None
    contacts: Contacts | None = None
    plan: SupportPlan | None = None
    problem: IKProblem | None = None
    goals: np.ndarray | None = None
    solved: IKResult | None = None
    rolling: np.ndarray | None = None

    @property
    def fps(self) -> float:
        """Frame rate of the clip [1/s]."""
        motion = self.scaled.motion if self.scaled is not None else self.motion
        return float(ready(motion, "motion").fps)

    def current_problem(self) -> IKProblem:
        """The problem with the goals the later passes keep (`goals`, when a pass shifted them)."""
        problem = ready(self.problem, "problem")
        return problem if self.goals is None else problem.with_goals(self.goals)


T = TypeVar("T")


def ready(value: T | None, field: str) -> T:
    """`value`, a field of the run state, once the stage that makes it has run; a stage run
    before it (out of `pipeline.STAGES` order, or alone on a state lacking it) is told which."""
    if value is None:
        raise InvariantError(f"run state {field!r}", "made by an earlier stage (see pipeline.STAGES)", "None")
    return value


Stage = Callable[[RunContext, RunState], RunState]
