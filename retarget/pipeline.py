"""`retarget run`: a clip onto a MuJoCo model, end to end.

Stages: joint maps -> limb-length scaling of the source -> rest-pose alignment and rotation
transfer (the initial guess of every frame) -> foot contacts on the scaled source, grown to
where the target's foot (or the source's, on its own floor) is on the floor and slow -> support
plan (which body is the fixed base of each frame, where planted feet stay) -> effector targets
(swing feet above the floor by at least SWING_CLEARANCE_M and the source's clearance, landings
and take-offs eased with no horizontal speed at the floor, take-offs rolling over the toe) ->
CCD solve of the whole clip -> `RetargetResult` and a summary, whose foot figures are measured
on the result's geometry (`validation.foot_geometry`) beside the source's.

Default priority (paper 9.1): support foot (the base) > swing foot > pelvis > head > hands.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import mujoco
import numpy as np

from . import __version__
from .balance import balance_summary, centre_of_mass, keep_balance, support_margins
from .contacts import ContactOptions, clean_phases, detect_feet_contacts, grow_phases, point_speed
from .errors import RetargetError, UnknownNameError
from .coherence import (ease_pelvis_conflicts, largest_joint_turns, leading_reference_frame, limit_joint_steps,
                        replace_frames, resolve_outliers, source_steps, without_first_frame)
from .effectors import (LIMBS, REACH_MARGIN, build_effectors, clamp_reach, effector_points_world, effector_targets,
                        foot_outlines, foot_soles, limb_reach, toe_point, reported_effectors, role_joint,
                        sole_body, sole_clearance, sole_heights)
from .ik import SolverOptions, solve
from .io import load_clip
from .jointmap import SourceMap, TargetMap, load_target_map, resolve_source_map
from .kinematics import forward_kinematics
from .mjcf import BALL, HINGE, KinematicTree, TargetPrep, forward_kinematics as tree_fk, prepare_tree
from .planting import (REPLANT_GAP_S, ease_flight_bases, place_bases, plan_support, reachable_plan,
                       seat_planted_feet, steady_toes)
from .resources import sample_path, skeleton_path
from .result import RetargetResult
from .scaling import scale_source, stance_height_offset
from .skeleton import Motion
from .summary import summarise
from .transfer import align_rest_poses, transfer_rotations
from .validation.foot_geometry import TOUCH_M, hinge_jumps, measure_feet, measure_source_feet

#: Off its plants a swing foot's lowest point stays at least this high [m]: above the 5 mm
#: within which the foot measure counts it touching, below the 1 cm a foot may hover while the
#: source's foot is on its floor (`validation.foot_geometry`).
SWING_CLEARANCE_M = 0.0075
PRIORITY_GROUPS = ("support_foot", "swing_foot", "pelvis", "head", "hands")
FOOT_ROLES = ("left_ankle", "right_ankle")
TOE_ROLES = ("left_toe", "right_toe")


@dataclass(frozen=True)
class RunOptions:
    """Options of a run; every default is what `retarget run` uses.

    target: MJCF or URDF path (None = the bundled humanoid). map_path: joint map TOML (None = detect).
    target_up: the target rest pose's up axis ("+Y", ...; None = detect, see `mjcf.prepare_target`).
    scale, up, topic: reader options (None = auto-detect / auto-select).
    priorities: most important first; "support_foot" is always the base (it is listed for
        clarity and must come first); the others are "swing_foot", "pelvis", "head", "hands".
    reroot: plant the support foot as the fixed base (False: the pelvis is always the base).
    reach_windows, comfort_regions: use the target sidecar's [solver.joints] hints.
    foot_orientation_weight, pelvis_orientation_weight, limb_orientation_weight: orientation
        vs position trade-off of the feet, the pelvis, and head and hands (see
        `Effector.orientation_weight`); head and hands follow their transferred orientation
        lightly, which picks the source's arm twist among the many arm poses that reach a point
        and so keeps shoulders from flipping between them from frame to frame.
    blend_s: swing feet ease into landings / out of take-offs over this long [s].
    upper_body: solve head and hands (False: the upper body keeps the transferred rotations;
        used by `cleanup`).
    balance: the balance goal (`retarget.balance`): in stance the centre of mass is kept over
        the support polygon by moving the pelvis; its margin is reported per run either way.
    drop_reference_frame: drop a leading frame that is a reference pose (a T-pose that many
        CMU conversions put at frame 0) rather than motion; see `leading_reference_frame`.
    flat_feet: planted feet rest sole-flat on the floor (the target's rest pose defines
        "flat"; an ankle that cannot both pitch and roll plants as flat as its leg reaches,
        `planting.reachable_plan`); False keeps each phase's mean foot pose (a skeleton cleaned
        on itself).
    solver: CCD options. Every frame starts from its rotation transfer rather than from the
        previous solution (no warm start): the source's style stays and nothing drifts; random
        restarts are off and joint updates are capped at 0.25 rad because both trade temporal
        coherence for a few millimetres.
    """

    target: str | None = None
    map_path: str | None = None
    target_up: str | None = None
    scale: float | None = None
    up: str | None = None
    topic: str | None = None
    priorities: tuple[str, ...] = PRIORITY_GROUPS
    reroot: bool = True
    reach_windows: bool = True
    comfort_regions: bool = True
    foot_orientation_weight: float = 0.1
    pelvis_orientation_weight: float = 0.3
    limb_orientation_weight: float = 0.0
    blend_s: float = 0.1
    upper_body: bool = True
    balance: bool = False
    flat_feet: bool = True
    drop_reference_frame: bool = True
    contact: ContactOptions = field(default_factory=ContactOptions)
    solver: SolverOptions = field(default_factory=lambda: SolverOptions(
        warm_start=False, restarts=0, max_sweeps=4, polish_iterations=6, max_step_rad=0.25))

    def __post_init__(self) -> None:
        priorities = tuple(self.priorities)
        unknown = [p for p in priorities if p not in PRIORITY_GROUPS]
        if unknown:
            raise UnknownNameError("priority group", unknown[0], PRIORITY_GROUPS)
        missing = [p for p in PRIORITY_GROUPS if p not in priorities]
        if missing or len(set(priorities)) != len(priorities) or priorities[0] != "support_foot":
            raise RetargetError(
                f"priorities must list each of {', '.join(PRIORITY_GROUPS)} once, support_foot first; "
                f"got {', '.join(priorities)}"
            )
        object.__setattr__(self, "priorities", priorities)

    def describe(self) -> dict:
        """JSON-ready view of the options (for the result's info and `/retarget/info`)."""
        out = asdict(self)
        out["solver"] = {k: (v.value if hasattr(v, "value") else v) for k, v in asdict(self.solver).items()}
        return out


@dataclass(frozen=True, eq=False)
class RunOutput:
    """What a run produced: the result, its summary, and the models it used."""

    result: RetargetResult
    summary: dict
    tree: KinematicTree
    source_motion: Motion


def _toe_joint(motion: Motion, source_map: SourceMap, foot_role: str, toe_role: str) -> int:
    if toe_role in source_map.roles:
        return role_joint(motion, source_map, toe_role)
    ankle = role_joint(motion, source_map, foot_role)
    children = motion.skeleton.children(ankle)
    return children[0] if children else ankle


def _raised(tree: KinematicTree, qpos: np.ndarray, dz: float) -> np.ndarray:
    free = tree.root_free_joint()
    if free is None or dz == 0.0:
        return qpos
    out = qpos.copy()
    out[:, tree.jnt_qposadr[free] + 2] += dz
    return out


#: |sin| of the angle two horizontal hinge directions must make to count as pitch and roll.
LEVEL_AXES_SIN = 0.5


def ankle_can_level(tree: KinematicTree, foot: int) -> bool:
    """Whether the ankle can tilt the sole about two different horizontal axes (pitch and roll)
    in the rest pose: the hinges of the foot body and of the links below it while they form a
    single chain (G1's ankle_pitch_link -> ankle_roll_link)."""
    _, rest_quat = tree_fk(tree, tree.qpos0[None])
    from .conventions import quat_to_matrix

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
    return any(abs(float(u[0] * v[1] - u[1] * v[0])) > LEVEL_AXES_SIN for i, u in enumerate(flat) for v in flat[i + 1:])


def solver_hints(tree: KinematicTree, target_map: TargetMap, options: RunOptions) -> SolverOptions:
    """Reach windows and comfort regions from the target sidecar's [solver.joints] table.

    `reach_deg` becomes a solver reach window (paper 10: the joint stops there and passes the
    motion on; knees never lock straight, elbows stay relaxed); `comfort_m` a comfort region
    (paper 11: the joint rests while its effectors are within that distance).
    """
    joints = dict(target_map.solver.get("joints", {})) if target_map.solver else {}
    windows = {name: tuple(float(v) for v in np.radians(spec["reach_deg"]))
               for name, spec in joints.items() if "reach_deg" in spec and options.reach_windows}
    comfort = {name: float(spec["comfort_m"])
               for name, spec in joints.items() if "comfort_m" in spec and options.comfort_regions}
    return replace(options.solver, reach_windows=windows, comfort_regions=comfort)


def retarget_motion(motion: Motion, source_map: SourceMap, tree: KinematicTree, target_map: TargetMap,
                    model: mujoco.MjModel, options: RunOptions = RunOptions(), source_path: str = "",
                    initial_qpos: Callable[[Motion], np.ndarray] | None = None) -> RunOutput:
    """Retarget an in-memory clip; see the module docstring for the stages.

    initial_qpos: maps the scaled clip to the (F, nq) initial guess instead of the rotation
    transfer (a skeleton cleaned on itself has an exact one, `selfmodel.motion_to_qpos`).
    """
    started = time.perf_counter()
    dropped = options.drop_reference_frame and leading_reference_frame(motion)
    if dropped:
        motion = without_first_frame(motion)
    scaled = scale_source(motion, source_map, tree, target_map)
    src = scaled.motion
    src_pos, _ = forward_kinematics(src)
    if initial_qpos is None:
        qpos_transfer = transfer_rotations(src, align_rest_poses(src.skeleton, source_map, tree, target_map), tree)
    else:
        qpos_transfer = initial_qpos(src)
    body_pos, body_quat = tree_fk(tree, qpos_transfer)

    ankles = [role_joint(src, source_map, r) for r in FOOT_ROLES]
    toes = [_toe_joint(src, source_map, f, t) for f, t in zip(FOOT_ROLES, TOE_ROLES)]
    feet = detect_feet_contacts(src_pos[:, ankles], src_pos[:, toes], src.fps, ground_height=0.0,
                                options=options.contact)
    frames = src.num_frames
    contacts = feet.contacts if options.reroot else np.zeros((frames, 2), bool)

    foot_bodies = [sole_body(tree, target_map, r) for r in FOOT_ROLES]
    _, rest_quat = tree_fk(tree, tree.qpos0[None])
    outlines = foot_outlines(model, tree, foot_bodies)
    soles = foot_soles(model, tree, foot_bodies)  # the exact lowest points, for heights
    rest_heights = sole_heights(soles, rest_quat[0, foot_bodies])
    # A sole rests flat where the ankle can both pitch and roll; elsewhere it is planted as flat
    # as the leg reaches (`planting.reachable_plan`): the support foot is the solve's base, and a
    # flat pose the leg cannot make would swing the whole body about it.
    level = all(ankle_can_level(tree, tree.body(target_map.roles[r])) for r in FOOT_ROLES)
    flat_feet = options.flat_feet
    if flat_feet:
        dz = stance_height_offset(contacts, src_pos[:, ankles, 2], rest_heights)
        src_pos, body_pos = src_pos + [0.0, 0.0, dz], body_pos + [0.0, 0.0, dz]
        qpos_transfer = _raised(tree, qpos_transfer, dz)
    source_feet = measure_source_feet(src_pos[:, ankles], src_pos[:, toes], src.fps)
    if options.flat_feet and options.reroot:
        # Onset and release where the feet are: planted from the frame the target's foot (or
        # the source's, on its own floor) reaches the floor slowly enough to stay in contact
        # (the detector's exit speed).
        slow = np.stack([point_speed(src_pos[:, ankles[k]], src.fps, options.contact.smoothing_s)
                         < options.contact.speed_exit_mps for k in range(2)], axis=1)
        target_low = np.stack([sole_clearance(src_pos[:, ankles[k]], body_quat[:, foot_bodies[k]], soles[k])
                               for k in range(2)], axis=1) <= TOUCH_M
        on_floor = (target_low | source_feet.touching) & slow
        contacts = contacts | np.stack([clean_phases(on_floor[:, k], int(round(options.contact.min_contact_s * src.fps)),
                                                     int(round(options.contact.min_gap_s * src.fps)))
                                        for k in range(2)], axis=1)
        contacts = grow_phases(contacts, on_floor)
    gap = int(round(REPLANT_GAP_S * src.fps))
    if flat_feet:
        plan = plan_support(contacts, src_pos[:, ankles], body_quat[:, foot_bodies], rest_heights,
                            rest_quat[0, foot_bodies], replant_gap_frames=gap)
    else:
        plan = plan_support(contacts, body_pos[:, foot_bodies], body_quat[:, foot_bodies], replant_gap_frames=gap)
    pelvis_body = tree.body(target_map.roles["pelvis"])
    hips = [tree.body(target_map.roles[r]) for r in ("left_hip", "right_hip")]
    if flat_feet and not level:
        plan = reachable_plan(tree, qpos_transfer, pelvis_body, foot_bodies, hips, plan, soles,
                              solver_hints(tree, target_map, options))
    contacts = plan.contacts

    # A swing foot keeps at least the source's clearance above its floor, and never brushes it.
    swing_clearance = np.maximum(source_feet.clearance_m, SWING_CLEARANCE_M) if options.flat_feet else None
    effectors = build_effectors(tree, target_map, options)
    target_pos, target_quat, active = effector_targets(effectors, src, src_pos, body_pos, body_quat, plan,
                                                       source_map, tree, target_map, ankles, foot_bodies,
                                                       max(1, int(round(options.blend_s * src.fps))), soles,
                                                       swing_clearance,
                                                       [toe_point(soles[k], rest_quat[0, foot_bodies[k]])
                                                        for k in range(2)] if options.flat_feet else None)
    base_body = np.full(frames, pelvis_body)
    base_pos, base_quat = body_pos[:, pelvis_body].copy(), body_quat[:, pelvis_body].copy()
    for k in range(2):
        on = plan.base_foot == k
        base_body[on] = foot_bodies[k]
        base_pos[on], base_quat[on] = plan.planted_pos[on, k], plan.planted_quat[on, k]
    if flat_feet and not level:  # the legs bent toward their reachable plants (`planting.seat_planted_feet`)
        qpos_seated = seat_planted_feet(tree, qpos_transfer, pelvis_body, foot_bodies, hips, plan,
                                        solver_hints(tree, target_map, options))
    else:
        qpos_seated = qpos_transfer
    qpos_seated = steady_toes(tree, qpos_seated, foot_bodies, plan) if flat_feet else qpos_seated
    qpos_init = place_bases(tree, qpos_seated, base_body, base_pos, base_quat, np.arange(frames))

    hints = solver_hints(tree, target_map, options)
    names = [e.name for e in effectors]
    windows = dict(hints.reach_windows)
    for name, roles in LIMBS:
        if name in names and all(r in target_map.roles for r in roles):
            # A goal beyond what the limb reaches without straightening past its window would
            # leave CCD wandering between arm poses from frame to frame; pull it within reach.
            k = names.index(name)
            anchor = body_pos[:, tree.body(target_map.roles[roles[0]])]
            reach = limb_reach(tree, target_map, roles, windows)
            if effectors[k].body == target_map.roles[roles[2]]:  # a point beyond the end body (a palm site)
                reach += float(np.linalg.norm(effectors[k].point))
            target_pos[:, k] = clamp_reach(target_pos[:, k], anchor, REACH_MARGIN * reach)
    solved = solve(tree, effectors, target_pos, target_quat, active, base_body, qpos_init, hints)
    if options.flat_feet:  # no jump of the base at take-offs and landings (`planting.ease_flight_bases`)
        base_pos, base_quat, eased = ease_flight_bases(tree, pelvis_body, base_body, base_pos, base_quat,
                                                       body_pos[:, pelvis_body], solved.qpos, max(1, int(round(options.blend_s * src.fps))))
        if eased.size:
            qpos_init = place_bases(tree, qpos_init, base_body, base_pos, base_quat, eased)
            solved = replace_frames(solved, eased, solve(tree, effectors, target_pos[eased], target_quat[eased],
                                                         active[eased], base_body[eased], qpos_init[eased], hints))
    solved, _ = ease_pelvis_conflicts(tree, effectors, target_pos, target_quat, active, base_body, qpos_init,
                                      hints, solved, src.fps)
    solved = resolve_outliers(tree, effectors, target_pos, target_quat, active, base_body, base_pos, base_quat,
                              hints, solved)
    goals = target_pos
    if options.balance:  # its shifted pelvis goals are kept by the step limit below
        solved, goals = keep_balance(tree, effectors, target_pos, target_quat, active, base_body, qpos_init, hints,
                                     solved, plan, outlines, src.fps)
    steps = source_steps(tree, qpos_transfer, src)
    solved = limit_joint_steps(tree, effectors, goals, target_quat, active, base_body, qpos_init, hints, solved,
                               steps, src.fps, foot_bodies)
    qpos = solved.qpos
    xpos, xquat = tree_fk(tree, qpos)
    # Errors of the final pose at every effector's point.
    error_m = np.linalg.norm(effector_points_world(tree, effectors, xpos, xquat) - target_pos, axis=-1) * active
    names, errors, targets = reported_effectors(effectors, error_m, target_pos, active)
    elapsed = time.perf_counter() - started

    result = RetargetResult(
        fps=src.fps, qpos=qpos, joint_names=tree.joint_names, body_names=tree.body_names,
        body_parents=tree.body_parent, body_pos=xpos, body_quat=xquat, contacts=contacts,
        support=plan.support, effector_names=tuple(names), effector_error=errors,
        effector_targets=targets, target_model=tree.model_path, target_sha256=tree.model_sha256,
        source_path=source_path, joint_map=source_map.name, source_names=src.skeleton.names,
        source_parents=src.skeleton.parents, source_pos=src_pos,
        info={"tool": f"retarget {__version__}", "source": source_path, "target_model": tree.model_path,
              "joint_map": source_map.name, "target_map": target_map.name, "options": options.describe(),
              "leg_ratio": scaled.leg_ratio, "foot_bodies": [tree.body_names[b] for b in foot_bodies],
              "source_foot_joints": {side: [src.skeleton.names[ankles[k]], src.skeleton.names[toes[k]]]
                                     for k, side in enumerate(("left", "right"))}},
    )
    summary = summarise(result, tree, plan, src_pos[:, ankles], solved, qpos_transfer, elapsed,
                        foot_bodies, rest_heights if flat_feet and level else None, steps)
    summary.update(geometry_figures(model, result, src_pos[:, ankles], src_pos[:, toes],
                                    mapped_joint_turns(src, source_map)))
    com = centre_of_mass(tree, xpos, xquat)
    margin = support_margins(plan, outlines, com[:, :2])
    summary["dropped_reference_frame"] = dropped
    summary["flat_feet"] = flat_feet and level
    summary["planted_soles"] = ("flat" if level else "as flat as the leg reaches") if flat_feet else "phase mean"
    summary["balance"] = balance_summary(margin, options.balance)
    result = replace(result, com_margin=margin, info={**result.info, "summary": summary})
    return RunOutput(result=result, summary=summary, tree=tree, source_motion=src)


def mapped_joint_turns(motion: Motion, source_map: SourceMap) -> np.ndarray:
    """(F-1,) largest local rotation change of the mapped source joints between frames [rad]."""
    mapped = sorted({motion.skeleton.index(n) for n in source_map.roles.values() if n in motion.skeleton.names})
    if motion.num_frames < 2 or not mapped:
        return np.zeros(max(motion.num_frames - 1, 0))
    return largest_joint_turns(motion, mapped)


def geometry_figures(model: mujoco.MjModel, result: RetargetResult, source_heels: np.ndarray,
                     source_toes: np.ndarray, source_turns: np.ndarray) -> dict:
    """Summary entries measured on the result's geometry (`validation.foot_geometry`): the feet
    of the result and of the scaled source (heels, toes (F, 2, 3) world [m]), and hinge jumps
    with the source's step (source_turns (F-1,) [rad])."""
    from .summary import foot_geometry_summary

    names = [result.info["foot_bodies"][0], result.info["foot_bodies"][1]]
    feet = tuple(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in names)
    target = measure_feet(model, result.qpos, result.fps, feet=feet)
    source = measure_source_feet(source_heels, source_toes, result.fps)
    return {"foot_geometry": foot_geometry_summary(target, source),
            "hinge_jumps": hinge_jumps(model, result.qpos, source_turns)}


@dataclass(frozen=True, eq=False)
class LoadedTarget:
    """A target model as a run uses it: compiled and prepared once (`load_target`).

    model: the prepared `MjModel` (free joint added, turned upright); prep: what loading did;
    tree: its `KinematicTree`; target_map: roles, effectors and solver hints (map file applied).
    """

    model: mujoco.MjModel
    prep: TargetPrep
    tree: KinematicTree
    target_map: TargetMap


def load_target(target: str | Path, up: str | None = None, map_path: str | Path | None = None) -> LoadedTarget:
    """Compile and prepare `target` (MJCF or URDF) and read its target map (`--map` amending it)."""
    tree, prep = prepare_tree(target, up)
    return LoadedTarget(model=tree.model, prep=prep, tree=tree, target_map=load_target_map(tree, map_path, tree.model))


def retarget_clip(path: str | Path | None = None, options: RunOptions = RunOptions(),
                  before_solve: Callable[[], None] | None = None,
                  target: LoadedTarget | None = None) -> RunOutput:
    """Read a clip (default: the bundled sample) and retarget it onto `options.target`.

    before_solve: called once every input is read and checked, before the timed work (the CLI
    compiles the solver there, so a bad input fails at once and compile time is not counted).
    target: `options.target` already loaded (`load_target`; a batch worker keeps one per model).
    """
    path = Path(path) if path is not None else sample_path()
    reader = {k: v for k, v in (("scale", options.scale), ("up", options.up)) if v is not None}
    if options.topic is not None and path.suffix.lower() == ".mcap":
        reader["topic"] = options.topic
    clip = load_clip(path, **reader)
    if target is None:
        target = load_target(options.target or skeleton_path(), options.target_up, options.map_path)
    source_map = resolve_source_map(clip.motion, options.map_path)
    if before_solve is not None:
        before_solve()
    out = retarget_motion(clip.motion, source_map, target.tree, target.target_map, target.model, options, str(path))
    # What loading did to the model (free joint added, turned upright) travels with the result:
    # `validate` loads the model the same way.
    summary = {**out.summary, "target": target.prep.describe()}
    info = {**out.result.info, "target_prep": target.prep.describe(), "summary": summary}
    return replace(out, result=replace(out.result, info=info), summary=summary)
