"""The last pass of a run (`options.smooth_pelvis`, off by default): the pelvis held on a smooth
path within the legs' reach, and the body solved again from it (`retarget.pelvis_path` has the
geometry).

With a planted foot as the base, the pelvis ends wherever the leg chain stops; where its goal is
out of the legs' reach every frame stops at a different compromise and the pelvis height jitters
(tens of m/s^2 where the source has a few; a physics tracker cannot follow that). Here:
1. the pelvis goal, and the head and hand goals that hang from the trunk, go down where a hip of
   the pelvis goal is farther from its held ankle than the leg reaches (`pelvis_drop`: smooth,
   never less than needed);
2. every frame's legs are solved with the pelvis held on its path (turned as the first solve
   turned it): each leg is a chain of its own from the pelvis (no closed loop through the base
   foot, which CCD solves poorly); the upper body keeps its step-limited pose relative to the
   trunk (solved again frame by frame, the arms would take other branches); then the base foot
   is put back exactly on its plant (carrying the body by the leg's tiny miss);
3. a held foot that cannot be held flat from the path pivots: about its toe edge when behind its
   hip or just off a plant, its heel edge when ahead of it or about to land; the edge stays on
   its planted spot and the sole tilts as little as it can (a trailing foot rolls onto its toe
   rather than pulling the pelvis back);
4. a frame whose feet end worse than the first solve left them (any foot's error up by more than
   FOOT_SLACK_M, a foot deeper in the floor), or that steps to a neighbour further than the step
   limit allows (`coherence.limit_joint_steps`), moves its path one level on - from the lowered goal
   to the solved pelvis smoothed (`smooth_offsets`), then to the solved pelvis itself, whose
   solved pose it then keeps - and the frames around it follow smoothly (`covering_smooth` of
   the levels), solved again.
Flights (the pelvis is the base) and the frames around them start at the top level: they keep
their solved pose. Last, head and hands are solved again from the trunk where it now is, with the
step limit, where that keeps the feet and adds no jump. The goals as set (what errors are
reported against) are the pelvis, head and hand goals lowered where the path is the lowered goal,
as transferred where it follows the solved pelvis.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .. import planting
from ..conventions import quat_to_matrix
from ..effectors import REACH_MARGIN, limb_reach, sole_clearance
from ..ik import Effector, IKProblem, IKResult
from ..mjcf import forward_kinematics as tree_fk
from ..mjcf import scalar_joint_columns
from ..pelvis_path import (
    DROP_WINDOW_S,
    FLAT,
    HEEL,
    TOE,
    covering_smooth,
    half_window,
    nlerp,
    pelvis_drop,
    smooth_offsets,
    sole_edge,
)
from ..planting import SupportPlan
from ..validation.foot_geometry import TOUCH_M
from .coherence import FOOT_EFFECTORS, HUNG_FROM_TRUNK, step_allowance
from .state import RunContext, RunState, TargetFeet, ready

LEGS = (("left_hip", "left_knee", "left_ankle"), ("right_hip", "right_knee", "right_ankle"))
SIDES = ("left", "right")
#: The feet are solved from the held pelvis to this tolerance [m]: each leg is a short chain of
#: its own that the least-squares polish brings there in a few steps, and a planted foot's error
#: changing by 0.1 mm from frame to frame is already 1.2 cm/s of skid at 120 fps.
LEG_TOLERANCE_M = 2e-5
LEG_POLISH_ITERATIONS = 10
LEG_SWEEPS = 2
#: ... and a held foot's orientation to this [rad]: the base foot is put back exactly on its plant
#: afterwards, turning the whole body about it, so its tilt error moves the pelvis (about 1 m
#: above it) by as many metres.
LEG_TOLERANCE_RAD = 2e-5
#: A frame whose path is within this of where the solve had the pelvis keeps its solved pose [m]
#: (its second difference then moves by at most about 0.1 mm, 1.4 m/s^2 at 120 fps).
KEEP_M = 5e-5
#: A re-solved foot may miss its goal, or a touching foot slide from one frame to the next, by
#: this much more than in the first solve [m].
FOOT_SLACK_M = 1e-4
#: A pivoting foot's lowest point may come this far below where its flat plant has it [m].
PIVOT_PENETRATION_M = 5e-4
#: A pivoting foot keeps its sole as flat as it can: 1 rad of tilt weighs like 1 cm of its edge's
#: position, so the edge stays put (well within PLANTED_TOLERANCE_M) and the tilt is only what
#: the leg needs.
PIVOT_ORIENTATION_WEIGHT = 1e-4
#: Around a frame whose feet its path cannot hold, the path moves toward the next level over
#: +- this long [s] (fully at the frame, `covering_smooth`): the levels' paths are up to about
#: 8 cm apart, which over DROP_WINDOW_S accelerates the pelvis by at most about 4 m/s^2.
LEVEL_WINDOW_S = DROP_WINDOW_S
#: Levels of the path: 0 the lowered goal, 1 the solved pelvis smoothed, 2 the solved pelvis.
TOP_LEVEL = 2
UP = np.array([0.0, 0.0, 1.0])
#: Rounds of solving frames whose path or pivots changed (a frame rarely needs more than three).
MAX_ROUNDS = 6


def leg_reach(run: RunContext, windows: dict[str, tuple[float, float]]) -> np.ndarray:
    """(2,) farthest hip-to-ankle distance of each leg [m] (knee within its reach window), kept
    REACH_MARGIN inside as the limb goals are."""
    return np.array([REACH_MARGIN * limb_reach(run.tree, run.target_map, roles, windows) for roles in LEGS])


def body_offsets(xpos: np.ndarray, xquat: np.ndarray, parent: int, child: int) -> np.ndarray:
    """(F, 3) position of body `child` in the frame of body `parent` [m], from world poses
    xpos (F, B, 3) and xquat (F, B, 4)."""
    return np.einsum("fji,fj->fi", quat_to_matrix(xquat[:, parent]), xpos[:, child] - xpos[:, parent])


def carried(pos: np.ndarray, quat: np.ndarray, local: np.ndarray) -> np.ndarray:
    """(F, 3) world position of points `local` ((F, 3) or (3,)) fixed in frames at pos (F, 3),
    quat (F, 4) (w, x, y, z)."""
    return pos + np.einsum("fij,fj->fi", quat_to_matrix(quat), np.broadcast_to(local, np.shape(pos)))


def evaluate(problem: IKProblem, qpos: np.ndarray) -> IKResult:
    """The `IKResult` of the poses `qpos` (F, nq) as they are, against `problem`'s goals (no
    sweep, no polish: only the errors are computed)."""
    options = replace(problem.options, max_sweeps=0, polish=False, two_bone_init=False, restarts=0)
    return replace(problem, qpos_init=qpos, options=options).solve()


def smooth_pelvis(run: RunContext, state: RunState) -> RunState:
    """The pelvis held on its goal lowered within the legs' reach and the body solved again from
    it (see the module docstring). Needs a free root, both legs' roles and the feet effectors;
    else the state is returned as it is. Off unless `options.smooth_pelvis`."""
    if not run.options.smooth_pelvis:
        return state
    tree, target_map = run.tree, run.target_map
    problem, solved = state.current_problem(), ready(state.solved, "solved")
    plan, feet = ready(state.plan, "plan"), ready(state.feet, "feet")
    names = list(problem.effector_names)
    needed = ("pelvis", *FOOT_EFFECTORS)
    if (
        tree.root_free_joint() is None
        or not all(n in names for n in needed)
        or not all(r in target_map.roles for leg in LEGS for r in leg)
    ):
        return state
    fps, frames = state.fps, problem.num_frames
    k = names.index("pelvis")
    pelvis = tree.body(problem.effectors[k].body)
    xpos, xquat = tree_fk(tree, solved.qpos)
    reached, reached_quat = xpos[:, pelvis], xquat[:, pelvis]
    legs = LegSolve(problem, solved, plan, feet)
    pivot = np.zeros((frames, 2), np.int64)

    # 1. How far the pelvis goal must go down for its hips to reach the held ankles.
    hips_local = [body_offsets(xpos, xquat, pelvis, tree.body(target_map.roles[leg[0]])) for leg in LEGS]
    ankles = np.full((frames, 2, 3), np.nan)
    for s, leg in enumerate(LEGS):
        local = body_offsets(xpos, xquat, feet.bodies[s], tree.body(target_map.roles[leg[2]]))
        held = legs.held_on[:, s]
        ankles[held, s] = carried(legs.held_pos[held, s], legs.held_quat[held, s], local[held])
    goal_pos, goal_quat = problem.target_pos[:, k], problem.target_quat[:, k]
    hips = np.stack([carried(goal_pos, goal_quat, local) for local in hips_local], axis=1)
    drop = pelvis_drop(hips, ankles, leg_reach(run, dict(problem.options.reach_windows)), fps)
    goal_pos = goal_pos - drop[:, None] * UP

    # 2.-4. The path's levels: the lowered goal, the solved pelvis smoothed, the solved pelvis.
    path_pos = np.stack([goal_pos, smooth_offsets(reached, goal_pos, fps), reached])
    path_quat = np.stack([reached_quat, reached_quat, reached_quat])
    # Flights (the pelvis is the base, on its transferred path) and the frames around them keep
    # their solved pose: a take-off from a lowered pelvis asks the legs for more than the source's
    # jump did (a physics tracker following the bundled sample fell in its first flight).
    flight = (problem.base_body == pelvis).astype(float) * TOP_LEVEL
    level = np.minimum(covering_smooth(flight, half_window(LEVEL_WINDOW_S, fps)), TOP_LEVEL)
    qpos, kept_level = solved.qpos.copy(), np.full(frames, float(TOP_LEVEL))
    kept_level[np.linalg.norm(goal_pos - reached, axis=1) <= KEEP_M] = 0.0
    rolling = np.zeros((frames, 2), bool)
    # No joint may step further than the step limit lets it (`coherence.limit_joint_steps`).
    columns, _ = scalar_joint_columns(tree)
    allowed_steps = step_allowance(run, state) + 1e-9
    todo = np.flatnonzero((np.linalg.norm(goal_pos - reached, axis=1) > KEEP_M) & (level < TOP_LEVEL))
    for _ in range(MAX_ROUNDS):
        if todo.size == 0:
            break
        low = np.minimum(np.floor(level[todo]).astype(int), TOP_LEVEL - 1)
        w = level[todo] - low
        pos = path_pos[low, todo] + w[:, None] * (path_pos[low + 1, todo] - path_pos[low, todo])
        quat = nlerp(path_quat[low, todo], path_quat[low + 1, todo], w)
        good, side_failed, placed = legs.solve(todo, pos, quat, pivot[todo], lowering(drop[todo], level[todo]))
        qpos[todo] = np.where(good[:, None], placed, solved.qpos[todo])
        kept_level[todo] = np.where(good, level[todo], TOP_LEVEL)
        rolling[todo] = good[:, None] & (pivot[todo] != FLAT)
        # A foot that could not be held flat pivots (and the frame is tried again at its level);
        # a frame that cannot do better moves on a level.
        can_pivot = side_failed & (pivot[todo] == FLAT)
        retry = can_pivot.any(axis=1) & ~good
        modes = legs.pivot_modes(todo, pos, quat, [local[todo] for local in hips_local])
        pivot[todo] = np.where(can_pivot, modes, pivot[todo])
        # Frames that step further than allowed to a neighbour (that the first solve did not) fail too.
        # (not next to a frame about to be tried again with a pivot: it will change)
        pending = np.zeros(frames, bool)
        pending[todo[retry]] = True
        jumps = jumping(qpos, solved.qpos, columns, allowed_steps, pending) | legs.skidding(qpos, pending)
        jumps &= kept_level < TOP_LEVEL
        failed = np.zeros(frames)
        stuck = np.union1d(todo[~good & ~retry], np.flatnonzero(jumps))
        failed[stuck] = np.floor(level[stuck]) + 1.0
        raised = np.minimum(np.maximum(level, covering_smooth(failed, half_window(LEVEL_WINDOW_S, fps))), TOP_LEVEL)
        todo = np.union1d(np.flatnonzero((raised > level) & (raised < TOP_LEVEL)), todo[retry])
        qpos[raised >= TOP_LEVEL] = solved.qpos[raised >= TOP_LEVEL]
        kept_level[raised >= TOP_LEVEL] = TOP_LEVEL
        rolling[raised >= TOP_LEVEL] = False
        level = raised
    # The upper body solved again from the trunk where it now is, with the step limit, where that
    # keeps the feet and adds no jump.
    everything = np.arange(frames)
    low = np.minimum(np.floor(kept_level).astype(int), TOP_LEVEL - 1)
    w = kept_level - low
    pos = path_pos[low, everything] + w[:, None] * (path_pos[low + 1, everything] - path_pos[low, everything])
    quat = nlerp(path_quat[low, everything], path_quat[low + 1, everything], w)
    legs_only = qpos.copy()
    good, _, placed = legs.solve(
        everything, pos, quat, np.where(rolling, pivot, FLAT), lowering(drop, kept_level), qpos, allowed_steps
    )
    qpos[good] = placed[good]
    for _ in range(frames):
        none = np.zeros(frames, bool)
        jumps = jumping(qpos, legs_only, columns, allowed_steps, none) | legs.skidding(qpos, none, legs_only)
        if not jumps.any():
            break
        qpos[jumps] = legs_only[jumps]
    # The goals as set: lowered where the pose kept holds the pelvis on its lowered goal (level
    # 0), as transferred where it follows the solved pelvis (level 1 and up), linearly between.
    shift = legs.trunk_shift(lowering(drop, kept_level))
    base_problem = ready(state.problem, "problem")
    state = replace(
        state,
        problem=base_problem.with_goals(base_problem.target_pos + shift),
        goals=None if state.goals is None else state.goals + shift,
    )
    final = evaluate(problem.with_goals(problem.target_pos + shift), qpos)
    return replace(state, solved=final._replace(iterations=solved.iterations + legs.iterations), rolling=rolling)


def jumping(
    qpos: np.ndarray, solved: np.ndarray, columns: np.ndarray, allowed: np.ndarray, pending: np.ndarray
) -> np.ndarray:
    """(F,) frames next to a step of a hinge/slide column of `qpos` (F, nq) over `allowed`
    (F-1, C) that `solved` (F, nq) does not make as large, between frames not `pending` (F,)."""
    steps = np.abs(np.diff(qpos[:, columns], axis=0))
    over = (steps > np.maximum(allowed, np.abs(np.diff(solved[:, columns], axis=0)))).any(axis=1)
    over &= ~pending[1:] & ~pending[:-1]
    out = np.zeros(len(qpos), bool)
    out[:-1] |= over
    out[1:] |= over
    return out


def lowering(drop: np.ndarray, level: np.ndarray) -> np.ndarray:
    """(F,) how far the goals that hang from the trunk go down [m]: the full `drop` (F,) at path
    level 0, none from level 1 on (the path then follows the solved pelvis), linear between."""
    return drop * (1.0 - np.clip(level, 0.0, 1.0))


class LegSolve:
    """Frames of a run's problem solved with the pelvis held on a path, and their feet checked
    against the first solve (`solved`)."""

    def __init__(self, problem: IKProblem, solved: IKResult, plan: SupportPlan, feet: TargetFeet):
        names = list(problem.effector_names)
        frames = problem.num_frames
        self.problem, self.solved, self.plan, self.feet = problem, solved, plan, feet
        self.solved_skids: np.ndarray | None = None
        self.iterations = np.zeros(frames, np.int64)
        self.feet_columns = [names.index(name) for name in FOOT_EFFECTORS]
        self.held = np.array([names.index(f"{side}_foot_planted") for side in SIDES])
        self.allowed = solved.error_m[:, self.feet_columns] + FOOT_SLACK_M
        # Where each foot is held: its plant (the base foot too), or the held effector's goal
        # (about to land, just off).
        planted = np.isfinite(plan.planted_pos[:, :, 0])
        self.held_on = planted | problem.active[:, self.held]
        self.planted = planted
        pos = np.where(planted[:, :, None], np.nan_to_num(plan.planted_pos), problem.target_pos[:, self.held])
        quat = np.where(planted[:, :, None], np.nan_to_num(plan.planted_quat), problem.target_quat[:, self.held])
        quat[np.linalg.norm(quat, axis=2) < 0.5] = [1.0, 0.0, 0.0, 0.0]
        self.held_pos, self.held_quat = pos, quat
        self.flat_lowest = np.stack([sole_clearance(pos[:, s], quat[:, s], feet.soles[s]) for s in range(2)], axis=1)
        # How deep each foot went in the first solve: no re-solved foot goes deeper.
        xpos, xquat = tree_fk(problem.tree, solved.qpos)
        self.solved_lowest = np.stack(
            [sole_clearance(xpos[:, b], xquat[:, b], feet.soles[s]) for s, b in enumerate(feet.bodies)], axis=1
        )
        # The pivot effectors: two points on each foot's toe and heel edge, held where the plant has them.
        edges = [[sole_edge(feet.soles[s], feet.rest_quat[s], forward) for forward in (1.0, -1.0)] for s in range(2)]
        self.edges = edges
        self.pivot_names = [f"{SIDES[s]}_{end}_edge_{c}" for s in range(2) for end in ("toe", "heel") for c in range(2)]
        pivots = [
            Effector(
                self.pivot_names[4 * s + 2 * e + c],
                problem.tree.body_names[feet.bodies[s]],
                point=edges[s][e][c],
                priority=problem.effectors[self.held[s]].priority,
                orientation_weight=PIVOT_ORIENTATION_WEIGHT if c == 0 else 0.0,
                tolerance_m=LEG_TOLERANCE_M,
            )
            for s in range(2)
            for e in range(2)
            for c in range(2)
        ]
        self.pivot_pos = np.stack(
            [carried(pos[:, s], quat[:, s], edges[s][e][c]) for s in range(2) for e in range(2) for c in range(2)],
            axis=1,
        )
        self.pivot_quat = np.repeat(quat, 4, axis=1)
        self.effectors = (
            *(
                replace(e, tolerance_m=LEG_TOLERANCE_M) if c in self.feet_columns else e
                for c, e in enumerate(problem.effectors)
            ),
            *pivots,
        )
        self.options = replace(
            problem.options,
            orientation_tolerance_rad=LEG_TOLERANCE_RAD,
            polish_iterations=LEG_POLISH_ITERATIONS,
            max_sweeps=LEG_SWEEPS,
        )

    def skids(self, qpos: np.ndarray) -> np.ndarray:
        """(F-1, 2) horizontal displacement [m] from each frame to the next of the foot's sole
        point nearest the floor (the foot measure's skid, `validation.foot_geometry`, on the
        sole's spheres), 0 where that point is more than TOUCH_M above the floor."""
        xpos, xquat = tree_fk(self.problem.tree, qpos)
        out = np.zeros((len(qpos) - 1, 2))
        for s, body in enumerate(self.feet.bodies):
            sole = self.feet.soles[s]
            world = xpos[:, body, None] + np.einsum("fij,kj->fki", quat_to_matrix(xquat[:, body]), sole.points)
            height = world[:, :, 2] - sole.radii
            low = np.argmin(height, axis=1)[:-1]
            rows = np.arange(len(qpos) - 1)
            step = np.linalg.norm(world[rows + 1, low, :2] - world[rows, low, :2], axis=1)
            out[:, s] = np.where(height[rows, low] <= TOUCH_M, step, 0.0)
        return out

    def skidding(self, qpos: np.ndarray, pending: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
        """(F,) frames next to a step where a touching foot skids more than in `reference` (F, nq)
        (default: the first solve) by over FOOT_SLACK_M, between frames not `pending` (F,)."""
        if reference is None:
            if self.solved_skids is None:
                self.solved_skids = self.skids(self.solved.qpos)
            before = self.solved_skids
        else:
            before = self.skids(reference)
        over = (self.skids(qpos) > before + FOOT_SLACK_M).any(axis=1) & ~pending[1:] & ~pending[:-1]
        out = np.zeros(len(qpos), bool)
        out[:-1] |= over
        out[1:] |= over
        return out

    def trunk_shift(self, lowered: np.ndarray) -> np.ndarray:
        """(F, E, 3) the shift of the goals of the pelvis and what hangs from it (head, hands)
        lowered by `lowered` (F,) [m] (or (n,) for n frames); zero for the others."""
        names = self.problem.effector_names
        shift = np.zeros((len(lowered), len(names), 3))
        for name in ("pelvis", *HUNG_FROM_TRUNK):
            if name in names:
                shift[:, names.index(name), 2] = -lowered
        return shift

    def solve(
        self,
        frames: np.ndarray,
        pos: np.ndarray,
        quat: np.ndarray,
        pivot: np.ndarray,
        lowered: np.ndarray,
        upper_from: np.ndarray | None = None,
        steps: np.ndarray | None = None,
    ):
        """Solve `frames` with the pelvis held at (pos (n, 3), quat (n, 4)), the feet held flat or
        pivoting (`pivot` (n, 2) modes), head and hands aiming at their goals lowered by
        `lowered` (n,) [m]. Returns per frame whether its feet are no worse than in the first
        solve (n,) bool, which held feet failed (n, 2) bool, and the poses (n, nq) (the base foot
        put back on its plant).

        upper_from: (n, nq) start poses with head and hands solved too (else the upper body keeps
        its first-solve pose relative to the trunk); steps: (n-1, C) the step limit then applied
        to consecutive `frames` (`IKProblem.solve_step_limited`)."""
        problem, tree, n = self.problem, self.problem.tree, frames.size
        count = len(problem.effectors)
        goals = problem.target_pos[frames] + self.trunk_shift(lowered)
        target_pos = np.concatenate([goals, self.pivot_pos[frames]], axis=1)
        target_quat = np.concatenate([problem.target_quat[frames], self.pivot_quat[frames]], axis=1)
        active = np.concatenate([problem.active[frames], np.zeros((n, 8), bool)], axis=1)
        base = np.clip(self.plan.base_foot[frames], 0, 1)
        rows = np.arange(n)
        on_base = self.plan.base_foot[frames] >= 0
        # The base foot is held by its effector like any planted foot; the pelvis is the base.
        held = self.held[base]
        target_pos[on_base, held[on_base]] = problem.base_pos[frames][on_base]
        target_quat[on_base, held[on_base]] = problem.base_quat[frames][on_base]
        active[on_base, held[on_base]] = True
        active[:, problem.effector_names.index("pelvis")] = False
        # Head and hands keep their (step-limited) solved pose relative to the trunk unless asked:
        # solved again frame by frame, the arms take other branches from one frame to the next.
        for name in HUNG_FROM_TRUNK:
            if name in problem.effector_names and upper_from is None:
                active[:, problem.effector_names.index(name)] = False
        for s in range(2):
            for e, kind in enumerate((TOE, HEEL)):
                rolling = pivot[:, s] == kind
                active[rolling, self.held[s]] = False
                active[rolling, count + 4 * s + 2 * e] = active[rolling, count + 4 * s + 2 * e + 1] = True
        bases = np.full(n, tree.body(problem.effectors[problem.effector_names.index("pelvis")].body))
        first = self.solved.qpos[frames] if upper_from is None else upper_from
        start = planting.place_bases(tree, first, bases, pos, quat, rows)
        leg_problem = IKProblem(
            tree=tree,
            effectors=self.effectors,
            target_pos=target_pos,
            target_quat=target_quat,
            active=active,
            base_body=bases,
            base_pos=pos,
            base_quat=quat,
            qpos_init=start,
            options=self.options,
        )
        legs = leg_problem.solve()
        if steps is not None:
            legs, _ = leg_problem.solve_step_limited(legs, steps)
        self.iterations[frames] += legs.iterations
        # The base foot, held flat, is put back exactly on its plant, carrying the rest.
        base_flat = on_base & (pivot[rows, base] == FLAT)
        placed = planting.place_bases(
            tree,
            legs.qpos,
            problem.base_body[frames],
            problem.base_pos[frames],
            problem.base_quat[frames],
            np.flatnonzero(base_flat),
        )
        base_miss = legs.error_m[rows, held] + legs.orientation_error_rad[rows, held]
        check = evaluate(problem.frames(frames).with_goals(goals), placed)
        over = check.error_m[:, self.feet_columns] > self.allowed[frames]
        over[:, [1, 3]] &= pivot == FLAT  # a rolling foot's flat hold does not apply: its edge does
        side_failed = over[:, [1, 3]]
        side_failed[rows[base_flat], base[base_flat]] |= base_miss[base_flat] > FOOT_SLACK_M
        good = ~over.any(axis=1) & ~side_failed.any(axis=1)
        xpos, xquat = tree_fk(tree, placed)
        for s in range(2):
            rolling = pivot[:, s] != FLAT
            end = np.clip(pivot[:, s] - 1, 0, 1)
            body = self.feet.bodies[s]
            # The edge where the poses put it (the base foot put back on its plant moves it too).
            miss = np.zeros(n)
            for e in range(2):
                on = rolling & (end == e)
                for c in range(2):
                    at = carried(xpos[on, body], xquat[on, body], self.edges[s][e][c])
                    miss[on] = np.maximum(
                        miss[on], np.linalg.norm(at - self.pivot_pos[frames[on], 4 * s + 2 * e + c], axis=1)
                    )
            lowest = sole_clearance(xpos[:, body], xquat[:, body], self.feet.soles[s])
            sinks = lowest < self.flat_lowest[frames, s] - PIVOT_PENETRATION_M
            good &= ~rolling | ((miss <= FOOT_SLACK_M) & ~sinks)
            good &= lowest >= np.minimum(self.solved_lowest[frames, s], 0.0) - PIVOT_PENETRATION_M
        return good, side_failed, placed

    def pivot_modes(self, frames: np.ndarray, pos: np.ndarray, quat: np.ndarray, hips_local: list) -> np.ndarray:
        """(n, 2) the pivot a held foot takes where it cannot be held flat from the pelvis at
        (pos (n, 3), quat (n, 4)): a planted foot rolls over its toe when its ankle is behind its
        hip along the foot's forward axis, over its heel when ahead; a held foot not planted
        rolls over its toe just after a plant (a take-off) and its heel before one (a landing)."""
        out = np.zeros((frames.size, 2), np.int64)
        idx = np.arange(self.problem.num_frames)
        for s in range(2):
            planted = self.planted[frames, s]
            hip = carried(pos, quat, hips_local[s])
            forward = np.einsum("fij,j->fi", quat_to_matrix(self.held_quat[frames, s]), [1.0, 0.0, 0.0])
            ahead = np.sum((self.held_pos[frames, s] - hip) * forward, axis=1) > 0
            out[:, s] = np.where(ahead, HEEL, TOE)
            on = self.planted[:, s]
            last = np.maximum.accumulate(np.where(on, idx, -(10**9)))[frames]
            following = np.minimum.accumulate(np.where(on, idx, 10**9)[::-1])[::-1][frames]
            off = ~planted
            out[off, s] = np.where((frames - last) < (following - frames), TOE, HEEL)[off]
            out[~self.held_on[frames, s], s] = FLAT
        return out
