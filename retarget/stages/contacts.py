"""The feet of a run: the target's feet, foot contacts on the scaled source, and the support
plan (which body is the fixed base of each frame, where planted feet stay).

Contacts are detected on the scaled source and grown to where the target's foot (or the
source's, on its own floor) is on the floor and slow.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from .. import planting
from ..contacts import clean_phases, detect_feet_contacts, grow_phases, point_speed
from ..conventions import matrix_to_quat, quat_to_matrix
from ..effectors import foot_outlines, foot_soles, sole_body, sole_clearance, sole_heights
from ..mjcf import BALL, HINGE, KinematicTree
from ..mjcf import forward_kinematics as tree_fk
from ..pelvis_path import sole_edge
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


def roll_planted_feet(run: RunContext, state: RunState) -> RunState:
    """Planted feet roll over their toe or heel edge where the source's foot does
    (`options.roll_planted_feet`). The rolled frames are the state's `rolling` (the summary's
    labelled skate counts the frames a foot lies flat).

    A flat plant holds the sole flat from touch-down to release; the source's foot strikes with
    its heel (toe up) and pushes off from its toe (heel up). Held flat at full stride, the leading
    or trailing leg cannot reach the pelvis goal (the ankle runs out of bend), so the pelvis
    misses it by centimetres, by a different amount each frame (the CCD's compromise), and lurches
    when the plant ends. Here, over each plant, the source foot's pitch away from its median over
    the plant (the elevation of its toe-to-ankle line), less the pitch at which its lifted end
    rises by the contact detector's entry height, is given to the target's planted pose as a
    rotation about an edge of its sole (`pelvis_path.sole_edge`), which stays where it was on the
    floor (a round sole is raised back to its lowest point's height, rolling on it): heel up
    about the front edge on the frames whose source toe is still down, toe up about the back edge
    on those whose source ankle is still down ("down": within the contact detector's entry height
    of its median height over the plant). Only flat plants of ankles that can level the sole
    (`TargetFeet.can_level`) roll.
    """
    if not run.options.roll_planted_feet or run.options.smooth_pelvis:
        # The smooth pelvis (`stages.pelvis`) rolls a held foot over an edge where the leg cannot
        # hold it flat from its path: it starts from flat plants.
        return state
    pose, feet, plan = ready(state.source, "source"), ready(state.feet, "feet"), ready(state.plan, "plan")
    if not ready(state.contacts, "contacts").flat_feet or not feet.can_level:
        # Ankles that cannot both pitch and roll plant each phase as flat as the leg reaches
        # (`planting.reachable_plan`); a turn on top of that the leg may not make.
        return state
    planted_pos, planted_quat = plan.planted_pos.copy(), plan.planted_quat.copy()
    band = run.options.contact.height_enter_m
    rolling = np.zeros(plan.contacts.shape, bool)
    for s in range(2):
        ankle, toe = pose.ankles[s], pose.toes[s]
        if ankle == toe:
            continue
        edges = {
            1.0: sole_edge(feet.soles[s], feet.rest_quat[s], 1.0),
            -1.0: sole_edge(feet.soles[s], feet.rest_quat[s], -1.0),
        }
        for start, end in plan.phases[s]:
            frames = np.arange(start, end)
            frames = frames[np.isfinite(planted_pos[frames, s, 0])]
            if frames.size < 3:
                continue
            src = pose.positions[frames]
            line = src[:, ankle] - src[:, toe]
            elevation = np.arctan2(line[:, 2], np.linalg.norm(line[:, :2], axis=1))
            pitch = elevation - np.median(elevation)  # > 0: heel up
            toe_down = src[:, toe, 2] <= np.median(src[:, toe, 2]) + band
            heel_down = src[:, ankle, 2] <= np.median(src[:, ankle, 2]) + band
            # The roll starts where the detector would call the lifted end off the floor (raised
            # by its entry height over the foot's length), from zero: a sole that only begins to
            # turn stays flat.
            onset = np.arcsin(band / max(float(np.median(np.linalg.norm(line, axis=1))), band))
            pitch = np.sign(pitch) * np.clip(np.abs(pitch) - onset, 0.0, None)
            pitch = np.where(((pitch > 0.0) & toe_down) | ((pitch < 0.0) & heel_down), pitch, 0.0)
            # From a roll about one edge to a roll about the other the foot passes through flat:
            # two neighbouring frames turned about different edges would share no fixed point.
            while True:
                flips = np.flatnonzero(pitch[:-1] * pitch[1:] < 0.0)
                if flips.size == 0:
                    break
                smaller = np.where(np.abs(pitch[flips]) <= np.abs(pitch[flips + 1]), flips, flips + 1)
                pitch[smaller] = 0.0
            for edge_side, edge_local in edges.items():
                pick = pitch * edge_side > 0.0
                if not pick.any():
                    continue
                roll = frames[pick]
                rolling[roll, s] = True
                rot = quat_to_matrix(planted_quat[roll, s])  # (n, 3, 3) the flat plant
                pos = planted_pos[roll, s]
                centre = (pos[:, None] + np.einsum("nij,kj->nki", rot, edge_local)).mean(axis=1)
                forward = rot[:, :, 0].copy()
                forward[:, 2] = 0.0
                forward /= np.maximum(np.linalg.norm(forward, axis=1, keepdims=True), 1e-12)
                lateral = np.cross(np.array([0.0, 0.0, 1.0]), forward)  # a positive turn about it lifts the heel
                turn = Rotation.from_rotvec(lateral * pitch[pick, None]).as_matrix()
                new_pos = centre + np.einsum("nij,nj->ni", turn, pos - centre)
                new_quat = matrix_to_quat(np.einsum("nij,njk->nik", turn, rot))
                # A round sole (spheres, capsules) rolls on its surface rather than about a fixed
                # point: turned about its lowest point it would sink by r (1 - cos angle), so it
                # is raised back to where the flat plant had its lowest point.
                sink = sole_clearance(pos, planted_quat[roll, s], feet.soles[s]) - sole_clearance(
                    new_pos, new_quat, feet.soles[s]
                )
                new_pos[:, 2] += np.clip(sink, 0.0, None)
                planted_pos[roll, s], planted_quat[roll, s] = new_pos, new_quat
    if not rolling.any():
        return state
    return replace(state, plan=replace(plan, planted_pos=planted_pos, planted_quat=planted_quat), rolling=rolling)
