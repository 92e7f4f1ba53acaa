"""`retarget run`: a clip onto a MuJoCo model, end to end.

Stages: joint maps -> limb-length scaling of the source -> rest-pose alignment and rotation
transfer (the initial guess of every frame) -> foot contacts on the scaled source -> support
plan (which body is the fixed base of each frame, where planted feet stay) -> effector targets
-> CCD solve of the whole clip -> `RetargetResult` and a summary.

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
from .contacts import ContactOptions, detect_feet_contacts
from .conventions import quat_to_matrix
from .errors import RetargetError, UnknownNameError
from .ik import Effector, SolverOptions, solve
from .io import load_clip
from .jointmap import SourceMap, TargetMap, load_target_map, resolve_source_map
from .kinematics import forward_kinematics
from .mjcf import HINGE, SLIDE, KinematicTree, compile_mjcf, forward_kinematics as tree_fk, load_model
from .planting import REPLANT_GAP_S, SupportPlan, blend_toward_planted, plan_support
from .resources import sample_path, skeleton_path
from .result import RetargetResult, Support
from .rolepairs import rest_offsets, rest_positions, target_rest
from .scaling import scale_source
from .skeleton import Motion
from .summary import summarise
from .transfer import align_rest_poses, transfer_rotations

PRIORITY_GROUPS = ("support_foot", "swing_foot", "pelvis", "head", "hands")
FOOT_ROLES = ("left_ankle", "right_ankle")
TOE_ROLES = ("left_toe", "right_toe")
HAND_ROLES = ("left_wrist", "right_wrist")


@dataclass(frozen=True)
class RunOptions:
    """Options of a run; every default is what `retarget run` uses.

    target: MJCF path (None = the bundled humanoid). map_path: joint map TOML (None = detect).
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
    drop_reference_frame: drop a leading frame that is a reference pose (a T-pose that many
        CMU conversions put at frame 0) rather than motion; see `leading_reference_frame`.
    flat_feet: planted feet rest sole-flat on the floor (the target's rest pose defines
        "flat"); False keeps each phase's mean foot pose (a skeleton cleaned on itself).
    solver: CCD options. Every frame starts from its rotation transfer rather than from the
        previous solution (no warm start): the source's style stays and nothing drifts; random
        restarts are off and joint updates are capped at 0.25 rad because both trade temporal
        coherence for a few millimetres.
    """

    target: str | None = None
    map_path: str | None = None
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


def _role_joint(motion: Motion, source_map: SourceMap, role: str) -> int:
    return motion.skeleton.index(source_map.roles[role])


def _toe_joint(motion: Motion, source_map: SourceMap, foot_role: str, toe_role: str) -> int:
    if toe_role in source_map.roles:
        return _role_joint(motion, source_map, toe_role)
    ankle = _role_joint(motion, source_map, foot_role)
    children = motion.skeleton.children(ankle)
    return children[0] if children else ankle


def foot_outlines(model: mujoco.MjModel, tree: KinematicTree, bodies: list[int]) -> list[np.ndarray]:
    """Per body, the corners (K, 3) of its subtree's geom bounding boxes in the body frame [m]."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
    out = []
    for body in bodies:
        subtree = [b for b in range(model.nbody) if _is_in_subtree(tree, body, b)]
        corners = [np.zeros((1, 3))]
        for g in np.flatnonzero(np.isin(model.geom_bodyid, subtree)):
            local = model.geom_aabb[g, :3] + model.geom_aabb[g, 3:] * signs
            world = data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T
            corners.append((world - data.xpos[body]) @ data.xmat[body].reshape(3, 3))
        out.append(np.concatenate(corners))
    return out


def sole_heights(outlines: list[np.ndarray], rest_quat: np.ndarray) -> np.ndarray:
    """Height of each foot body above its lowest point in the rest orientation [m]."""
    return np.array([-float((outline @ quat_to_matrix(q).T)[:, 2].min()) for outline, q in zip(outlines, rest_quat)])


def lift_above_floor(pos: np.ndarray, quat: np.ndarray, outline: np.ndarray) -> np.ndarray:
    """Foot targets (F, 3) raised where the foot, posed at (pos, quat), would dip below z = 0."""
    lowest = pos[:, 2] + np.einsum("fij,kj->fki", quat_to_matrix(quat), outline)[:, :, 2].min(axis=1)
    lifted = pos.copy()
    lifted[:, 2] -= np.minimum(lowest, 0.0)
    return lifted


def _is_in_subtree(tree: KinematicTree, root: int, body: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = int(tree.body_parent[body])
    return root == 0


def place_bases(tree: KinematicTree, qpos: np.ndarray, base_body: np.ndarray, base_pos: np.ndarray,
                base_quat: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """qpos with the free joint moved so that `base_body[f]` sits at (base_pos, base_quat)[f]."""
    from scipy.spatial.transform import Rotation

    joint = tree.root_free_joint()
    if joint is None or frames.size == 0:
        return qpos
    adr = tree.jnt_qposadr[joint]
    qpos = qpos.copy()
    xpos, xquat = tree_fk(tree, qpos[frames])
    idx = np.arange(frames.size)
    r_base = Rotation.from_quat(xquat[idx, base_body[frames]], scalar_first=True)
    r_goal = Rotation.from_quat(base_quat[frames], scalar_first=True)
    r_root = Rotation.from_quat(qpos[frames, adr + 3:adr + 7], scalar_first=True)
    turn = r_goal * r_base.inv()
    root_pos = qpos[frames, adr:adr + 3]
    qpos[frames, adr:adr + 3] = base_pos[frames] + turn.apply(root_pos - xpos[idx, base_body[frames]])
    qpos[frames, adr + 3:adr + 7] = (turn * r_root).as_quat(canonical=True, scalar_first=True)
    return qpos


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


#: Effector, its role, and the roles it may hang from: the target's torso need not have the
#: source's shape (shoulders higher or wider), so hands and head keep the source's
#: shoulder->wrist and neck->head vectors (already scaled to the target's lengths) but hang them
#: from the target's own shoulder / neck in the transferred pose.
ANCHOR_LENGTH_TOLERANCE = 0.05
#: A planted foot keeps its sole flat: 1 rad of tilt weighs like 0.7 m of position error.
PLANTED_ORIENTATION_WEIGHT = 0.5
PLANTED_TOLERANCE_M = 5e-4
#: Limb goals are kept this far inside the limb's reach (see `clamp_reach`).
REACH_MARGIN = 0.995
REANCHORED = (("head", "head", ("neck", "chest")), ("left_hand", "left_wrist", ("left_shoulder",)),
              ("right_hand", "right_wrist", ("right_shoulder",)))


def reanchored_target(src_pos: np.ndarray, body_pos: np.ndarray, src: Motion, source_map: SourceMap,
                      tree: KinematicTree, target_map: TargetMap, role: str, anchors: tuple[str, ...]) -> np.ndarray:
    """(F, 3) world target of `role`: source vector from the first shared anchor, hung on the target."""
    joint = _role_joint(src, source_map, role)
    source_rest = rest_positions(src.skeleton, rest_offsets(src))
    target_rest_pos, _ = target_rest(tree)
    body = tree.body(target_map.roles[role])
    for anchor in anchors:
        if anchor not in source_map.roles or anchor not in target_map.roles:
            continue
        anchor_joint = _role_joint(src, source_map, anchor)
        anchor_body = tree.body(target_map.roles[anchor])
        source_length = np.linalg.norm(source_rest[joint] - source_rest[anchor_joint])
        target_length = np.linalg.norm(target_rest_pos[body] - target_rest_pos[anchor_body])
        # Only an anchor whose span the scaling matched keeps the target reachable.
        if abs(source_length - target_length) <= ANCHOR_LENGTH_TOLERANCE * max(target_length, 1e-6):
            return body_pos[:, anchor_body] + (src_pos[:, joint] - src_pos[:, anchor_joint])
    return src_pos[:, joint]


def joints_between(tree: KinematicTree, body: int, top: int) -> int:
    """Joints on the bodies from `body` up to and including `top` (paper 6: a link limit)."""
    count = 0
    while body > 0:
        count += int(tree.body_jntnum[body])
        if body == top:
            return count
        body = int(tree.body_parent[body])
    return count


def build_effectors(tree: KinematicTree, target_map: TargetMap, options: RunOptions) -> list[Effector]:
    """Feet, pelvis, head and hands at their role bodies' origins, prioritised per options.

    Link limits (paper 6) keep each limb's goal on its own limb: a swing foot moves only its
    leg (hip to ankle), a hand only its arm (shoulder to wrist), so that a swing foot never
    drags the pelvis, nor a hand the head; the pelvis and head move the trunk. The last two
    effectors hold a planted foot that is not the base (double support): they rank with the
    support foot and may move every joint back to the base, pelvis included.
    """
    rank = {group: i for i, group in enumerate(options.priorities)}
    roles = target_map.roles
    body = {role: tree.body(name) for role, name in roles.items()}

    def limb(end: str, top: str) -> int | None:
        return max(1, joints_between(tree, body[end], body[top])) if top in body else None

    planted = [
        Effector(f"{side}_foot_planted", roles[f"{side}_ankle"], priority=rank["support_foot"],
                 orientation_weight=PLANTED_ORIENTATION_WEIGHT, tolerance_m=PLANTED_TOLERANCE_M)
        for side in ("left", "right")
    ]
    effectors = [
        Effector("left_foot", roles["left_ankle"], priority=rank["swing_foot"],
                 orientation_weight=options.foot_orientation_weight, link_limit=limb("left_ankle", "left_hip")),
        Effector("right_foot", roles["right_ankle"], priority=rank["swing_foot"],
                 orientation_weight=options.foot_orientation_weight, link_limit=limb("right_ankle", "right_hip")),
        Effector("pelvis", roles["pelvis"], priority=rank["pelvis"],
                 orientation_weight=options.pelvis_orientation_weight),
    ]
    if options.upper_body:
        effectors += [
            Effector("head", roles["head"], priority=rank["head"], orientation_weight=options.limb_orientation_weight),
            Effector("left_hand", roles["left_wrist"], priority=rank["hands"],
                     link_limit=limb("left_wrist", "left_shoulder"), orientation_weight=options.limb_orientation_weight),
            Effector("right_hand", roles["right_wrist"], priority=rank["hands"],
                     link_limit=limb("right_wrist", "right_shoulder"), orientation_weight=options.limb_orientation_weight),
        ]
    return effectors + planted


def effector_targets(effectors: list[Effector], src: Motion, src_pos: np.ndarray, body_pos: np.ndarray,
                     body_quat: np.ndarray, plan: SupportPlan, source_map: SourceMap, tree: KinematicTree,
                     target_map: TargetMap, ankles: list[int], foot_bodies: list[int],
                     blend_frames: int, outlines: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Targets (F, E, 3), orientations (F, E, 4) and the on/off mask (F, E) of every effector.

    Swing feet follow the scaled source's ankles (eased into landings), with the transferred
    foot orientation; a planted foot that is not the base is held at its planted pose; the
    pelvis follows the transferred pelvis (off in flight, when it is the base); head and hands
    follow the source, re-anchored on the target's trunk.
    """
    names = [e.name for e in effectors]
    frames = src.num_frames
    target_pos = np.zeros((frames, len(effectors), 3))
    target_quat = np.tile([1.0, 0, 0, 0], (frames, len(effectors), 1))
    active = np.ones((frames, len(effectors)), bool)
    for k, side in enumerate(("left", "right")):
        swing, held = names.index(f"{side}_foot"), names.index(f"{side}_foot_planted")
        swing_pos, target_quat[:, swing] = blend_toward_planted(
            src_pos[:, ankles[k]], body_quat[:, foot_bodies[k]], plan, k, blend_frames)
        # A swing foot never dips into the floor (the target's foot may be longer than the actor's).
        target_pos[:, swing] = lift_above_floor(swing_pos, target_quat[:, swing], outlines[k])
        planted = np.isfinite(plan.planted_pos[:, k, 0])
        target_pos[planted, held], target_quat[planted, held] = plan.planted_pos[planted, k], plan.planted_quat[planted, k]
        active[:, swing] = ~planted
        active[:, held] = planted & (plan.base_foot != k)
    pelvis = names.index("pelvis")
    pelvis_body = tree.body(target_map.roles["pelvis"])
    target_pos[:, pelvis], target_quat[:, pelvis] = body_pos[:, pelvis_body], body_quat[:, pelvis_body]
    active[plan.base_foot < 0, pelvis] = False
    for name, role, anchors in REANCHORED:
        if name in names:
            k = names.index(name)
            target_pos[:, k] = reanchored_target(src_pos, body_pos, src, source_map, tree, target_map, role, anchors)
            target_quat[:, k] = body_quat[:, tree.body(target_map.roles[role])]
    return target_pos, target_quat, active


LIMBS = (("left_foot", ("left_hip", "left_knee", "left_ankle")), ("right_foot", ("right_hip", "right_knee", "right_ankle")),
         ("left_hand", ("left_shoulder", "left_elbow", "left_wrist")),
         ("right_hand", ("right_shoulder", "right_elbow", "right_wrist")))


def limb_reach(tree: KinematicTree, target_map: TargetMap, roles: tuple[str, str, str],
               windows: dict[str, tuple[float, float]]) -> float:
    """Farthest root-to-end distance of a two-bone limb [m] when its middle joint may not
    straighten past its reach window (paper 10)."""
    rest, _ = target_rest(tree)
    top, mid, end = (tree.body(target_map.roles[r]) for r in roles)
    a = float(np.linalg.norm(rest[mid] - rest[top]))
    b = float(np.linalg.norm(rest[end] - rest[mid]))
    bend = 0.0
    for j in range(tree.body_jntadr[mid], tree.body_jntadr[mid] + tree.body_jntnum[mid]):
        lo, hi = windows.get(tree.joint_names[j], (-np.inf, np.inf))
        bend = max(bend, lo if lo > 0 else (-hi if hi < 0 else 0.0))
    return float(np.sqrt(a * a + b * b + 2.0 * a * b * np.cos(bend)))


def clamp_reach(targets: np.ndarray, anchors: np.ndarray, reach: float) -> np.ndarray:
    """Targets (F, 3) pulled in along the anchor->target line to at most `reach` [m] away."""
    offset = targets - anchors
    length = np.linalg.norm(offset, axis=1, keepdims=True)
    scale = np.minimum(1.0, reach / np.maximum(length, 1e-12))
    return anchors + offset * scale


#: A frame whose worst error exceeds both this [m] and OUTLIER_RATIO times its neighbours' is
#: solved again from the previous frame's solution (a poor start from the transfer).
OUTLIER_ERROR_M = 0.005
OUTLIER_RATIO = 2.0


def resolve_outliers(tree: KinematicTree, effectors: list[Effector], target_pos: np.ndarray, target_quat: np.ndarray,
                     active: np.ndarray, base_body: np.ndarray, base_pos: np.ndarray, base_quat: np.ndarray,
                     options: SolverOptions, solved, rounds: int = 2):
    """Re-solve isolated bad frames from their predecessor's solution; keep what is better.

    Every frame starts from its own rotation transfer, which is coherent but now and then lands
    the CCD in a poor minimum for one frame; its neighbour's solution is a start close to the
    answer. Returns an IKResult-like tuple with the improved frames replaced.
    """
    qpos, error = solved.qpos.copy(), solved.error_m.copy()
    oerr, iters, success = solved.orientation_error_rad.copy(), solved.iterations.copy(), solved.success.copy()
    for _ in range(rounds):
        worst = error.max(axis=1)
        around = np.maximum(np.r_[worst[1:2], worst[:-1]], np.r_[worst[1:], worst[-2:-1]])
        bad = np.flatnonzero((worst > OUTLIER_ERROR_M) & (worst > OUTLIER_RATIO * around))
        bad = bad[bad > 0]
        if bad.size == 0:
            break
        start = place_bases(tree, qpos[bad - 1], base_body[bad], base_pos[bad], base_quat[bad], np.arange(bad.size))
        again = solve(tree, effectors, target_pos[bad], target_quat[bad], active[bad], base_body[bad], start, options)
        better = again.error_m.max(axis=1) < worst[bad]
        keep = bad[better]
        qpos[keep], error[keep] = again.qpos[better], again.error_m[better]
        oerr[keep], iters[keep], success[keep] = again.orientation_error_rad[better], iters[keep] + again.iterations[better], again.success[better]
    return type(solved)(qpos, error, oerr, iters, success)


#: Per-frame joint-step clamp of the upper body (paper 10: clamp large angular displacements
#: between updates): at most this many radians per frame, nor faster than MAX_JOINT_SPEED_RAD_S,
#: unless the rotation transfer itself moves faster.
MAX_JOINT_STEP_RAD = 0.3
MAX_JOINT_SPEED_RAD_S = 30.0


def leg_bodies(tree: KinematicTree, foot_bodies: list[int]) -> set[int]:
    """Bodies on the paths from the root to each foot, and the feet's subtrees: their joints
    hold the planted feet and must follow the solver exactly."""
    legs: set[int] = set()
    for foot in foot_bodies:
        b = foot
        while b > 0:
            legs.add(b)
            b = int(tree.body_parent[b])
    legs |= {b for b in range(1, tree.num_bodies) if any(_is_in_subtree(tree, f, b) for f in foot_bodies)}
    return legs


def clamp_upper_body_steps(tree: KinematicTree, qpos: np.ndarray, qpos_transfer: np.ndarray, fps: float,
                           foot_bodies: list[int]) -> np.ndarray:
    """qpos (F, nq) with the hinge/slide joints off the legs rate-limited frame to frame.

    The IK may jump between equivalent arm or neck poses (a nearly straight arm's twist, a head
    at the edge of its reach); the rotation transfer does not, so each such joint may move per
    frame at most max(MAX_JOINT_STEP_RAD, the transfer's own step). Leg joints are left alone:
    they carry the planted feet, and nothing above the pelvis moves a foot or the pelvis.
    """
    legs = leg_bodies(tree, foot_bodies)
    cols = [int(tree.jnt_qposadr[j]) for j in range(len(tree.joint_names))
            if tree.jnt_type[j] in (HINGE, SLIDE) and int(tree.jnt_body[j]) not in legs]
    if not cols or qpos.shape[0] < 2:
        return qpos
    limit = min(MAX_JOINT_STEP_RAD, MAX_JOINT_SPEED_RAD_S / fps)
    allowed = np.maximum(limit, np.abs(np.diff(qpos_transfer[:, cols], axis=0)))
    out = qpos.copy()
    for f in range(1, qpos.shape[0]):
        out[f, cols] = out[f - 1, cols] + np.clip(qpos[f, cols] - out[f - 1, cols], -allowed[f - 1], allowed[f - 1])
    return out


def reported_effectors(effectors: list[Effector], error_m: np.ndarray, target_pos: np.ndarray,
                       active: np.ndarray) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Effector names, errors (F, E') and targets (F, E', 3) with each foot's swing and planted
    effectors merged into one column (a base foot has error 0: it is held exactly)."""
    names = [e.name for e in effectors]
    keep = [i for i, n in enumerate(names) if not n.endswith("_planted")]
    errors = error_m[:, keep].copy()
    targets = target_pos[:, keep].copy()
    for side in ("left", "right"):
        out, held = keep.index(names.index(f"{side}_foot")), names.index(f"{side}_foot_planted")
        errors[active[:, held], out] = error_m[active[:, held], held]
        targets[active[:, held], out] = target_pos[active[:, held], held]
    return [names[i] for i in keep], errors, targets


#: Frame 0 is a reference pose, not motion, when some joint turns by more than this between
#: frames 0 and 1 while no later step of the clip comes near it.
REFERENCE_JUMP_RAD = 1.0
MOTION_STEP_RAD = 0.35


def leading_reference_frame(motion: Motion) -> bool:
    """True when frame 0 is a pose added before the motion (a T-pose), not part of it."""
    if motion.num_frames < 3:
        return False
    q = motion.local_rotations
    dots = np.abs(np.sum(q[1:] * q[:-1], axis=-1)).clip(0.0, 1.0)
    steps = 2.0 * np.arccos(dots).max(axis=1)  # (F-1,) largest joint turn per step [rad]
    return bool(steps[0] > REFERENCE_JUMP_RAD and np.percentile(steps[1:], 99.9) < MOTION_STEP_RAD)


def without_first_frame(motion: Motion) -> Motion:
    trans = None if motion.local_translations is None else motion.local_translations[1:]
    return Motion(skeleton=motion.skeleton, fps=motion.fps, root_translation=motion.root_translation[1:],
                  local_rotations=motion.local_rotations[1:], local_translations=trans)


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

    ankles = [_role_joint(src, source_map, r) for r in FOOT_ROLES]
    toes = [_toe_joint(src, source_map, f, t) for f, t in zip(FOOT_ROLES, TOE_ROLES)]
    feet = detect_feet_contacts(src_pos[:, ankles], src_pos[:, toes], src.fps, ground_height=0.0,
                                options=options.contact)
    frames = src.num_frames
    contacts = feet.contacts if options.reroot else np.zeros((frames, 2), bool)

    foot_bodies = [tree.body(target_map.roles[r]) for r in FOOT_ROLES]
    _, rest_quat = tree_fk(tree, tree.qpos0[None])
    outlines = foot_outlines(model, tree, foot_bodies)
    rest_heights = sole_heights(outlines, rest_quat[0, foot_bodies])
    gap = int(round(REPLANT_GAP_S * src.fps))
    if options.flat_feet:
        plan = plan_support(contacts, src_pos[:, ankles], body_quat[:, foot_bodies], rest_heights,
                            rest_quat[0, foot_bodies], replant_gap_frames=gap)
    else:
        plan = plan_support(contacts, body_pos[:, foot_bodies], body_quat[:, foot_bodies], replant_gap_frames=gap)
    contacts = plan.contacts

    effectors = build_effectors(tree, target_map, options)
    pelvis_body = tree.body(target_map.roles["pelvis"])
    target_pos, target_quat, active = effector_targets(effectors, src, src_pos, body_pos, body_quat, plan,
                                                       source_map, tree, target_map, ankles, foot_bodies,
                                                       max(1, int(round(options.blend_s * src.fps))), outlines)
    base_body = np.full(frames, pelvis_body)
    base_pos, base_quat = body_pos[:, pelvis_body].copy(), body_quat[:, pelvis_body].copy()
    for k in range(2):
        on = plan.base_foot == k
        base_body[on] = foot_bodies[k]
        base_pos[on], base_quat[on] = plan.planted_pos[on, k], plan.planted_quat[on, k]
    qpos_init = place_bases(tree, qpos_transfer, base_body, base_pos, base_quat, np.arange(frames))

    hints = solver_hints(tree, target_map, options)
    names = [e.name for e in effectors]
    windows = dict(hints.reach_windows)
    for name, roles in LIMBS:
        if name in names and all(r in target_map.roles for r in roles):
            # A goal beyond what the limb reaches without straightening past its window would
            # leave CCD wandering between arm poses from frame to frame; pull it within reach.
            k = names.index(name)
            anchor = body_pos[:, tree.body(target_map.roles[roles[0]])]
            target_pos[:, k] = clamp_reach(target_pos[:, k], anchor,
                                           REACH_MARGIN * limb_reach(tree, target_map, roles, windows))
    solved = solve(tree, effectors, target_pos, target_quat, active, base_body, qpos_init, hints)
    solved = resolve_outliers(tree, effectors, target_pos, target_quat, active, base_body, base_pos, base_quat,
                              hints, solved)
    qpos = clamp_upper_body_steps(tree, solved.qpos, qpos_transfer, src.fps, foot_bodies)
    xpos, xquat = tree_fk(tree, qpos)
    # Errors of the final pose (every effector sits at its body's origin).
    error_m = np.linalg.norm(xpos[:, [tree.body(e.body) for e in effectors]] - target_pos, axis=-1) * active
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
              "leg_ratio": scaled.leg_ratio, "foot_bodies": [tree.body_names[b] for b in foot_bodies]},
    )
    summary = summarise(result, tree, plan, src_pos[:, ankles], solved, qpos_transfer, elapsed,
                        foot_bodies, rest_heights if options.flat_feet else None)
    summary["dropped_reference_frame"] = dropped
    result = replace(result, info={**result.info, "summary": summary})
    return RunOutput(result=result, summary=summary, tree=tree, source_motion=src)


def retarget_clip(path: str | Path | None = None, options: RunOptions = RunOptions()) -> RunOutput:
    """Read a clip (default: the bundled sample) and retarget it onto `options.target`."""
    path = Path(path) if path is not None else sample_path()
    reader = {k: v for k, v in (("scale", options.scale), ("up", options.up)) if v is not None}
    if options.topic is not None and path.suffix.lower() == ".mcap":
        reader["topic"] = options.topic
    clip = load_clip(path, **reader)
    target = Path(options.target) if options.target else skeleton_path()
    model = load_model(target)
    tree = compile_mjcf(target)
    source_map = resolve_source_map(clip.skeleton.names, options.map_path)
    target_map = load_target_map(tree, options.map_path)
    return retarget_motion(clip.motion, source_map, tree, target_map, model, options, str(path))
