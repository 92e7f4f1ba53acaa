"""The run as stages: the order of `pipeline.STAGES`, what each stage fills in, a stage alone on a
hand-made problem, and `IKProblem.frames`."""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np
import pytest
from ik_models import chain_tip, chain_tree
from scipy.spatial.transform import Rotation

from retarget.conventions import quat_to_matrix
from retarget.errors import InvariantError, SolverInputError
from retarget.ik import IKProblem, IKResult, SolverOptions
from retarget.io import load_clip
from retarget.jointmap import resolve_source_map
from retarget.options import RunOptions
from retarget.pelvis_path import sole_edge
from retarget.pipeline import STAGES, load_target, retarget_motion, run_stages
from retarget.resources import skeleton_path
from retarget.stages import RunContext, RunState, balance, coherence, contacts, report, source

#: Every frame solved on its own (no warm start, no random restarts), to full accuracy.
ALONE = SolverOptions(max_sweeps=60, warm_start=False, restarts=0, polish_iterations=20)


def chain_problem(goals_xy: np.ndarray) -> IKProblem:
    """A fixed-base planar 2-link chain (links 0.5 m, hinges about z) whose tip goes to each
    (x, y) of goals_xy (F, 2) [m]."""
    tree = chain_tree(2)
    frames = goals_xy.shape[0]
    target_pos = np.zeros((frames, 1, 3))
    target_pos[:, 0, :2] = goals_xy
    return IKProblem(
        tree=tree,
        effectors=(chain_tip(2),),
        target_pos=target_pos,
        target_quat=np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1, 1)),
        active=np.ones((frames, 1), bool),
        base_body=np.zeros(frames, np.int64),
        base_pos=np.zeros((frames, 3)),
        base_quat=np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1)),
        qpos_init=np.tile(tree.qpos0, (frames, 1)),
        options=ALONE,
    )


def goals_on_arc(frames: int) -> np.ndarray:
    """(F, 2) tip goals 0.8 m from the base (inside the 1 m reach), turning 0.1 rad a frame."""
    angle = 0.3 + 0.1 * np.arange(frames)
    return 0.8 * np.stack([np.cos(angle), np.sin(angle)], axis=1)


def test_frames_is_the_sub_problem_of_those_frames():
    problem = chain_problem(goals_on_arc(6))
    whole = problem.solve()
    for idx in (np.array([4, 1, 2]), np.arange(6) % 2 == 0, slice(2, 5)):
        sub = problem.frames(idx)
        assert sub.num_frames == np.arange(6)[idx].size
        np.testing.assert_array_equal(sub.target_pos, problem.target_pos[idx])
        # Frames are solved independently here, so the sub-problem's solution is the same numbers.
        np.testing.assert_array_equal(sub.solve().qpos, whole.qpos[idx])
    assert np.all(whole.error_m < 1e-3)  # every goal is reachable: within the effector's 1 mm


def test_a_problem_with_inconsistent_shapes_names_the_array():
    problem = chain_problem(goals_on_arc(3))
    with pytest.raises(SolverInputError, match=r"active.*\(3, 1\)"):
        replace(problem, active=np.ones((2, 1), bool))


def test_resolve_outliers_alone_repairs_a_bad_frame_and_leaves_the_others():
    problem = chain_problem(goals_on_arc(3))
    good = problem.frames([0, 2]).solve()
    # Frame 1 as a poor CCD minimum would leave it: the chain folded back (elbow at 160 deg).
    folded = np.array([0.0, np.radians(160.0)])
    tip = np.array([0.5 + 0.5 * np.cos(folded[1]), 0.5 * np.sin(folded[1])])
    miss = float(np.linalg.norm(tip - problem.target_pos[1, 0, :2]))  # 0.72 m
    solved = IKResult(
        qpos=np.stack([good.qpos[0], folded, good.qpos[1]]),
        error_m=np.array([good.error_m[0], [miss], good.error_m[1]]),
        orientation_error_rad=np.zeros((3, 1)),
        iterations=np.zeros(3, np.int64),
        success=np.array([True, False, True]),
    )
    state = coherence.resolve_outliers(None, RunState(problem=problem, solved=solved))
    tip = state.solved
    assert tip.error_m[1, 0] < 1e-3 and tip.success[1]  # within the effector's 1 mm tolerance
    np.testing.assert_array_equal(tip.qpos[[0, 2]], solved.qpos[[0, 2]])  # good frames untouched
    assert tip.iterations[1] > 0


def test_a_stage_run_before_what_it_needs_names_the_missing_field():
    with pytest.raises(InvariantError, match="run state 'problem'"):
        coherence.resolve_outliers(None, RunState())
    with pytest.raises(InvariantError, match="run state 'scaled'"):
        source.transfer_pose(None, RunState())


@pytest.fixture(scope="module")
def staged(repo_dir):
    """The small Mixamo clip through every stage one at a time, and each state."""
    clip = load_clip(repo_dir / "tests/data/mixamo_free_lf.bvh")
    target = load_target(skeleton_path())
    run = RunContext(
        source_map=resolve_source_map(clip.motion),
        tree=target.tree,
        target_map=target.target_map,
        model=target.model,
        source_path=str(clip.path),
    )
    states = [RunState(motion=clip.motion)]
    for stage in STAGES:
        states.append(stage(run, states[-1]))
    return run, states


def changed(before: RunState, after: RunState) -> set[str]:
    return {f.name for f in fields(RunState) if getattr(before, f.name) is not getattr(after, f.name)}


def test_each_stage_fills_in_its_part_in_the_order_of_the_data_flow(staged):
    _, states = staged
    names = [stage.__name__ for stage in STAGES]
    assert names == [
        "drop_reference_frame",
        "scale_to_target",
        "transfer_pose",
        "find_target_feet",
        "detect_contacts",
        "plan_support",
        "roll_planted_feet",
        "set_goals",
        "solve_clip",
        "ease_take_offs",
        "ease_pelvis_conflicts",
        "resolve_outliers",
        "keep_balance",
        "limit_joint_steps",
        "keep_dynamic_balance",
        "smooth_pelvis",
    ]
    filled = {name: changed(a, b) for name, a, b in zip(names, states, states[1:])}
    # Mixamo's clip has no reference pose at frame 0; the balance goal and the smooth pelvis are
    # off by default.
    assert filled["drop_reference_frame"] == set() and filled["keep_balance"] == set()
    assert filled["keep_dynamic_balance"] == set()
    assert filled["scale_to_target"] == {"scaled"} and filled["transfer_pose"] == {"source"}
    assert filled["find_target_feet"] == {"feet"}
    assert filled["detect_contacts"] == {"source", "contacts"}  # flat feet raise the source to the soles
    assert filled["plan_support"] == {"plan"} and filled["set_goals"] == {"problem"}
    assert filled["roll_planted_feet"] == set()  # off by default (options.roll_planted_feet)
    assert filled["solve_clip"] == {"solved"} and filled["limit_joint_steps"] == {"solved"}
    assert filled["smooth_pelvis"] == set()  # off by default (options.smooth_pelvis)
    assert states[-1].goals is None  # only the balance goal shifts goals
    problem = states[-1].problem
    rank = dict(zip(problem.effector_names, problem.priorities))
    # The default order: support foot (the planted effectors) > swing foot > pelvis > head > hands.
    assert rank["left_foot_planted"] < rank["left_foot"] < rank["pelvis"] < rank["head"] < rank["left_hand"]


def test_the_stages_are_the_run_and_one_can_be_left_out(staged):
    run, states = staged
    out = retarget_motion(
        states[0].motion, run.source_map, run.tree, run.target_map, run.model, source_path=run.source_path
    )
    np.testing.assert_array_equal(out.result.qpos, states[-1].solved.qpos)
    # Without the balance goal, leaving its stage out changes nothing.
    without = run_stages(run, states[0], tuple(s for s in STAGES if s is not balance.keep_balance))
    np.testing.assert_array_equal(without.solved.qpos, states[-1].solved.qpos)
    summary = report.report(run, without, 0.0).summary
    assert summary.frames == out.summary.frames == states[0].motion.num_frames
    assert summary.to_dict()["effector_error"] == out.summary.to_dict()["effector_error"]
    # The typed summary's document keeps the keys (and their order) of `retarget run --json`.
    assert list(out.summary.to_dict()) == [
        "frames",
        "fps",
        "duration_s",
        "time_s",
        "frames_per_s",
        "feet",
        "support_frames",
        "effector_error",
        "solved_fraction",
        "joint_limit_violations",
        "joint_limit_worst_excess",
        "max_joint_step_rad",
        "max_joint_step_transfer_rad",
        "joint_jumps",
        "foot_geometry",
        "hinge_jumps",
        "dropped_reference_frame",
        "flat_feet",
        "planted_soles",
        "balance",
    ]
    assert list(out.summary.to_dict()["feet"]["left"]) == [
        "contact_phases",
        "contact_fraction",
        "skate_source_cm_s",
        "skate_result_cm_s",
        "contact_height_error_max_mm",
    ]


def test_the_step_limit_does_not_push_a_foot_off_its_goal(staged):
    """The small Mixamo walk is 30 fps: at its take-off at frame 23 the first solve turns the
    swing hip by 1.07 rad in one frame, and bounding every joint to 0.3 rad a frame from its
    neighbour left that foot 13 cm off its goal and the pelvis 36 cm off its own. Feet come
    first: no foot effector ends more than the kept slack (5 mm, the foot measure's touch
    distance) farther from its goal than the first solve had it (orientation counted as the
    solver weighs it), and the pelvis is back within 1 cm at frame 24."""
    _, states = staged
    names = [stage.__name__ for stage in STAGES]
    before = states[names.index("limit_joint_steps")]
    after = states[names.index("limit_joint_steps") + 1]
    problem = after.current_problem()
    feet = [k for k, e in enumerate(problem.effectors) if e.name in coherence.FOOT_EFFECTORS]
    assert len(feet) == 4
    turn = np.sqrt([problem.effectors[k].orientation_weight for k in feet])

    def placed(result):
        return result.error_m[:, feet] + turn * result.orientation_error_rad[:, feet]

    tolerance = np.array([problem.effectors[k].tolerance_m for k in feet])
    grown = np.where(problem.active[:, feet], placed(after.solved) - np.maximum(placed(before.solved), tolerance), 0.0)
    assert grown.max() <= 5e-3 + 1e-9  # m
    assert after.solved.error_m[24, problem.effector_names.index("pelvis")] < 0.01  # m


def test_planted_feet_roll_about_the_sole_edge_the_source_foot_rolls_over(staged):
    """A walk's plants: the flat plan turned about the front edge of the sole where the source's
    heel is up (toe down), about the back edge where its toe is up (heel down); the edge stays where
    the flat plant had it, no sole point goes below the flat sole's floor, and the turn is the
    source foot's pitch away from its median over the plant, less the pitch that lifts its far end
    by the contact detector's entry height."""
    run, states = staged
    names = [stage.__name__ for stage in STAGES]
    before = states[names.index("roll_planted_feet")]
    flat = before.plan
    after = contacts.roll_planted_feet(replace(run, options=RunOptions(roll_planted_feet=True)), before)
    rolled, feet, pose = after.plan, after.feet, after.source
    seen = {1.0: 0, -1.0: 0}
    for side in range(2):
        sole = feet.soles[side]
        edges = {e: sole_edge(sole, feet.rest_quat[side], e) for e in seen}
        for start, end in flat.phases[side]:
            frames = np.arange(start, end)
            frames = frames[np.isfinite(flat.planted_pos[frames, side, 0])]
            if frames.size < 3:
                continue
            r0 = quat_to_matrix(flat.planted_quat[frames, side])
            r1 = quat_to_matrix(rolled.planted_quat[frames, side])
            p0, p1 = flat.planted_pos[frames, side], rolled.planted_pos[frames, side]
            turn = Rotation.from_matrix(np.einsum("nji,njk->nik", r0, r1)).magnitude()  # rad
            line = pose.positions[frames, pose.ankles[side]] - pose.positions[frames, pose.toes[side]]
            pitch = np.arctan2(line[:, 2], np.linalg.norm(line[:, :2], axis=1))
            pitch -= np.median(pitch)
            # ... less the pitch that lifts the foot's far end by the detector's entry height
            onset = np.arcsin(run.options.contact.height_enter_m / np.median(np.linalg.norm(line, axis=1)))
            pitch = np.sign(pitch) * np.clip(np.abs(pitch) - onset, 0.0, None)
            floor = ((p0[:, None] + np.einsum("nij,kj->nki", r0, sole.points))[:, :, 2] - sole.radii).min(axis=1)
            lowest = ((p1[:, None] + np.einsum("nij,kj->nki", r1, sole.points))[:, :, 2] - sole.radii).min(axis=1)
            for i in np.flatnonzero(turn > 1e-6):
                edge = 1.0 if pitch[i] > 0 else -1.0
                seen[edge] += 1
                assert abs(turn[i] - abs(pitch[i])) < 1e-9  # rad: the source's pitch
                at0 = p0[i] + edges[edge] @ r0[i].T
                at1 = p1[i] + edges[edge] @ r1[i].T
                np.testing.assert_allclose(at1, at0, atol=1e-9)  # m: the edge stays on its spot
                assert lowest[i] >= floor[i] - 1e-9  # m: nothing below the flat sole's floor
    assert seen[1.0] > 0 and seen[-1.0] > 0  # a walk pushes off from its toes and strikes with its heels


def zmp_outside_share(result, margin_m: float = 0.02) -> float:
    """Share of the result's frames with a foot on the floor whose cart-table zero-moment point
    (`balance.zero_moment_point` of its centre of mass) is more than margin_m outside the hull
    of its foot points within 5 mm of the floor: measured on the output's geometry."""
    import mujoco
    from scipy.spatial import ConvexHull

    from retarget.balance import nearest_in_polygon, zero_moment_point
    from retarget.validation.kinematic import kinematic_pass
    from retarget.validation.prepared import prepare
    from retarget.validation.targets import centre_of_mass

    model = mujoco.MjModel.from_xml_path(str(skeleton_path()))
    prep = prepare(model)
    kp = kinematic_pass(prep, result.qpos)
    zmp = zero_moment_point(centre_of_mass(model, kp.xpos, kp.xmat), result.fps)
    far = []
    for f in range(result.num_frames):
        down = kp.points[f, prep.point_side >= 0]
        down = down[down[:, 2] < 0.005, :2]
        if len(down) >= 3:
            ring = down[ConvexHull(down).vertices]
            far.append(np.linalg.norm(nearest_in_polygon(zmp[f : f + 1], ring)[0] - zmp[f]) > margin_m)
    return float(np.mean(far))


def test_dynamic_balance_brings_the_walks_zero_moment_point_over_its_feet(shared_dir):
    from retarget.pipeline import RunOptions, retarget_clip

    clip = shared_dir / "mocap/bvh/bandai_walk_6ch.bvh"
    plain = retarget_clip(clip, RunOptions())
    balanced = retarget_clip(clip, RunOptions(dynamic_balance=True))
    before, after = zmp_outside_share(plain.result), zmp_outside_share(balanced.result)
    # Bandai's walk on the bundled humanoid: its cart-table ZMP is beyond 2 cm of the feet in
    # 91 % of its supported frames (the retargeting's centre of mass jitters from frame to
    # frame); measured with the goal, 38 %. What is left is the re-solve's own jitter.
    assert before > 0.8
    assert after < before - 0.4
