"""The feet of a run: the target's feet, foot contacts on the scaled source, and the support
plan (which body is the fixed base of each frame, where planted feet stay).

Contacts are detected on the scaled source and grown to where the target's foot (or the
source's, on its own floor) is on the floor and slow.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .. import planting
from ..contacts import clean_phases, detect_feet_contacts, grow_phases, point_speed
from ..conventions import quat_to_matrix
from ..effectors import foot_outlines, foot_soles, sole_body, sole_clearance, sole_heights
from ..mjcf import BALL, HINGE, KinematicTree
from ..mjcf import forward_kinematics as tree_fk
from ..scaling import stance_height_offset
from ..validation.foot_geometry import TOUCH_M, measure_source_feet
from .goals import leg_tops, solver_hints
from .source import FOOT_ROLES
from .state import Contacts, RunContext, RunState, TargetFeet, ready

#: |sin| of the angle two horizontal hinge directions must make to count as pitch and roll.
LEVEL_AXES_SIN = 0.5


def ankle_can_level(tree: KinematicTree, foot: int) -> bool:
    """Whether the ankle can tilt the sole about two different horizontal axes (pitch and roll)
    in the rest pose: the hinges of the foot body and of the links below it while they form a
    single chain (G1's ankle_pitch_link -> ankle_roll_link)."""
    _, rest_quat = tree_fk(tree, tree.qpos0[None])
    bodies = [foot]
    while True:
        below = [b for b in range(bodies[-1] + 1, tree.num_bodies) if tree.body_parent[b] == bodies[-1]]
        if len(below) != 1:
            break
        bodies.append(below[0])
    axes = []
    for body in bodies:
        rot = quat_to_matrix(rest_quat[0, body])
        for j in range(tree.body_jntadr[body], tree.body_jntadr[body] + tree.body_jntnum[body]):
            if tree.jnt_type[j] == HINGE:
                axes.append(rot @ tree.jnt_axis[j])
            elif tree.jnt_type[j] == BALL:
                return True
    flat = [a[:2] / np.linalg.norm(a[:2]) for a in axes if np.linalg.norm(a[:2]) > LEVEL_AXES_SIN]
    return any(
        abs(float(u[0] * v[1] - u[1] * v[0])) > LEVEL_AXES_SIN for i, u in enumerate(flat) for v in flat[i + 1 :]
    )


def find_target_feet(run: RunContext, state: RunState) -> RunState:
    """The target's foot bodies, their rest orientation, outlines and soles (`TargetFeet`)."""
    tree = run.tree
    bodies = tuple(sole_body(tree, run.target_map, r) for r in FOOT_ROLES)
    _, rest_quat = tree_fk(tree, tree.qpos0[None])
    soles = tuple(foot_soles(run.model, tree, list(bodies)))  # the exact lowest points, for heights
    feet = TargetFeet(
        bodies=bodies,
        rest_quat=rest_quat[0, list(bodies)],
        outlines=tuple(foot_outlines(run.model, tree, list(bodies))),
        soles=soles,
        rest_heights=sole_heights(list(soles), rest_quat[0, list(bodies)]),
        can_level=all(ankle_can_level(tree, tree.body(run.target_map.roles[r])) for r in FOOT_ROLES),
    )
    return replace(state, feet=feet)


def _raised(tree: KinematicTree, qpos: np.ndarray, dz: float) -> np.ndarray:
    free = tree.root_free_joint()
    if free is None or dz == 0.0:
        return qpos
    out = qpos.copy()
    out[:, tree.jnt_qposadr[free] + 2] += dz
    return out


def detect_contacts(run: RunContext, state: RunState) -> RunState:
    """Foot contacts of the scaled source (none without `options.reroot`); with flat feet the
    source and the transfer are raised so that planted ankles stand at the target's rest height."""
    options, src = run.options, ready(state.scaled, "scaled").motion
    pose, feet = ready(state.source, "source"), ready(state.feet, "feet")
    ankles, toes, foot_bodies = list(pose.ankles), list(pose.toes), list(feet.bodies)
    src_pos, body_pos, body_quat, qpos = pose.positions, pose.body_pos, pose.body_quat, pose.qpos
    detected = detect_feet_contacts(
        src_pos[:, ankles], src_pos[:, toes], src.fps, ground_height=0.0, options=options.contact
    )
    contacts = detected.contacts if options.reroot else np.zeros((src.num_frames, 2), bool)
    flat_feet = options.flat_feet
    if flat_feet:
        dz = stance_height_offset(contacts, src_pos[:, ankles, 2], feet.rest_heights)
        src_pos, body_pos = src_pos + [0.0, 0.0, dz], body_pos + [0.0, 0.0, dz]
        qpos = _raised(run.tree, qpos, dz)
    source_feet = measure_source_feet(src_pos[:, ankles], src_pos[:, toes], src.fps)
    if options.flat_feet and options.reroot:
        # Onset and release where the feet are: planted from the frame the target's foot (or
        # the source's, on its own floor) reaches the floor slowly enough to stay in contact
        # (the detector's exit speed).
        slow = np.stack(
            [
                point_speed(src_pos[:, ankles[k]], src.fps, options.contact.smoothing_s)
                < options.contact.speed_exit_mps
                for k in range(2)
            ],
            axis=1,
        )
        target_low = (
            np.stack(
                [sole_clearance(src_pos[:, ankles[k]], body_quat[:, foot_bodies[k]], feet.soles[k]) for k in range(2)],
                axis=1,
            )
            <= TOUCH_M
        )
        on_floor = (target_low | source_feet.touching) & slow
        contacts = contacts | np.stack(
            [
                clean_phases(
                    on_floor[:, k],
                    int(round(options.contact.min_contact_s * src.fps)),
                    int(round(options.contact.min_gap_s * src.fps)),
                )
                for k in range(2)
            ],
            axis=1,
        )
        contacts = grow_phases(contacts, on_floor)
    source = replace(pose, positions=src_pos, body_pos=body_pos, qpos=qpos)
    return replace(
        state, source=source, contacts=Contacts(contacts=contacts, flat_feet=flat_feet, source_feet=source_feet)
    )


def plan_support(run: RunContext, state: RunState) -> RunState:
    """The support plan (`planting.plan_support`): planted feet flat at their rest height with
    flat feet, else at their transferred pose.

    A sole rests flat where the ankle can both pitch and roll; elsewhere it is planted as flat
    as the leg reaches (`planting.reachable_plan`): the support foot is the solve's base, and a
    flat pose the leg cannot make would swing the whole body about it.
    """
    pose, feet, found = ready(state.source, "source"), ready(state.feet, "feet"), ready(state.contacts, "contacts")
    tree, foot_bodies = run.tree, list(feet.bodies)
    gap = int(round(planting.REPLANT_GAP_S * state.fps))
    if found.flat_feet:
        plan = planting.plan_support(
            found.contacts,
            pose.positions[:, list(pose.ankles)],
            pose.body_quat[:, foot_bodies],
            feet.rest_heights,
            feet.rest_quat,
            replant_gap_frames=gap,
        )
    else:
        plan = planting.plan_support(
            found.contacts, pose.body_pos[:, foot_bodies], pose.body_quat[:, foot_bodies], replant_gap_frames=gap
        )
    if found.flat_feet and not feet.can_level:
        plan = planting.reachable_plan(
            tree,
            pose.qpos,
            tree.body(run.target_map.roles["pelvis"]),
            foot_bodies,
            leg_tops(tree, run.target_map),
            plan,
            list(feet.soles),
            solver_hints(tree, run.target_map, run.options),
        )
    return replace(state, plan=plan)
