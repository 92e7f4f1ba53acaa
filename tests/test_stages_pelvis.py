"""The smooth pelvis pass (`retarget.stages.pelvis.smooth_pelvis`) on real clips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.ndimage import binary_dilation

from retarget.io import load_clip
from retarget.jointmap import resolve_source_map
from retarget.mjcf import forward_kinematics as tree_fk
from retarget.pelvis_path import DROP_WINDOW_S, half_window, sole_edge
from retarget.pipeline import STAGES, RunOptions, load_target
from retarget.resources import sample_path, skeleton_path
from retarget.stages import RunContext, RunState, pelvis
from retarget.stages.pelvis import FOOT_SLACK_M, KEEP_M, LEVEL_WINDOW_S, carried

#: Largest |second derivative| of a unit step smoothed by a Gaussian of standard deviation 1.
GAUSS_STEP_ACC = np.exp(-0.5) / np.sqrt(2 * np.pi)


def acceleration_p95(z: np.ndarray, fps: float, frames: np.ndarray | None = None) -> float:
    """95th percentile of |second difference| x fps^2 of a height track (F,) [m], in m/s^2, over
    the second differences centred on `frames` (F,) bool (default all)."""
    acc = np.abs(np.diff(z, 2)) * fps**2
    return float(np.percentile(acc if frames is None else acc[frames[1:-1]], 95))


def staged(path: Path) -> tuple[RunContext, RunState, RunState]:
    """The run of `path` onto the bundled humanoid: the state before the pass and after it."""
    clip = load_clip(path)
    target = load_target(skeleton_path())
    run = RunContext(
        source_map=resolve_source_map(clip.motion),
        tree=target.tree,
        target_map=target.target_map,
        model=target.model,
        options=RunOptions(smooth_pelvis=True),
    )
    assert STAGES[-1] is pelvis.smooth_pelvis
    state = RunState(motion=clip.motion)
    for stage in STAGES[:-1]:
        state = stage(run, state)
    return run, state, pelvis.smooth_pelvis(run, state)


def source_pelvis_height(run: RunContext, state: RunState) -> np.ndarray:
    """(F,) height of the scaled source's pelvis joint [m]."""
    names = list(state.scaled.motion.skeleton.names)  # type: ignore[union-attr]
    return state.source.positions[:, names.index(run.source_map.roles["pelvis"]), 2]  # type: ignore[union-attr]


def pelvis_height(run: RunContext, state: RunState) -> np.ndarray:
    xpos, _ = tree_fk(run.tree, state.solved.qpos)  # type: ignore[union-attr]
    return xpos[:, run.tree.body(run.target_map.roles["pelvis"]), 2]


def check_smooth_pelvis(run: RunContext, before: RunState, after: RunState) -> None:
    fps = before.fps
    problem = after.problem
    k = problem.effector_names.index("pelvis")
    # The path is the source's pelvis motion (the transferred pelvis) lowered by a drop D smoothed
    # by a Gaussian of DROP_WINDOW_S / 3 (`covering_smooth`), whose own vertical acceleration is
    # at most 0.242 D / sigma^2; frames left on their solved pose are within KEEP_M of the path,
    # which moves a second difference by at most 2 KEEP_M. So the result's pelvis accelerates by
    # at most that much more than the source's, away from flights (the pass leaves them and the
    # 2 LEVEL_WINDOW_S around them, where it blends back, as they were). Where the feet cannot be
    # held from the lowered goal the path blends to the first solve's pelvis over LEVEL_WINDOW_S
    # (the same Gaussian): at most 0.242 L / sigma^2 more, L the largest height between the two.
    flight = problem.base_body == run.tree.body(run.target_map.roles["pelvis"])
    near = binary_dilation(flight, iterations=2 * half_window(LEVEL_WINDOW_S, fps)) if flight.any() else flight
    depth = float(np.max(before.problem.target_pos[:, k, 2] - problem.target_pos[:, k, 2]))
    sigma_s = DROP_WINDOW_S / 3.0
    gap = float(np.max(np.abs(problem.target_pos[~near, k, 2] - pelvis_height(run, before)[~near])))
    allowance = GAUSS_STEP_ACC * (depth + gap) / sigma_s**2 + 2 * KEEP_M * fps**2
    source = acceleration_p95(source_pelvis_height(run, before), fps, ~near)
    result = acceleration_p95(pelvis_height(run, after), fps, ~near)
    assert 0.0 < depth < 0.2  # the drop is what a walk's legs need, not a crouch
    assert result <= source + allowance, (result, source, allowance)
    # The feet are no worse than the first solve left them: swing feet no farther from their
    # goals, held feet no farther from their plants unless they roll over their toe or heel
    # edge, which stays where the flat plant has it.
    names = problem.effector_names
    xpos, xquat = tree_fk(run.tree, after.solved.qpos)  # type: ignore[union-attr]
    feet = before.feet
    for side, name in enumerate(("left", "right")):
        body = feet.bodies[side]  # type: ignore[union-attr]
        for column in (names.index(f"{name}_foot"), names.index(f"{name}_foot_planted")):
            worse = after.solved.error_m[:, column] - before.solved.error_m[:, column]  # type: ignore[union-attr]
            bad = worse > FOOT_SLACK_M + 1e-9
            if column == names.index(f"{name}_foot_planted"):
                goal_pos, goal_quat = problem.target_pos[:, column], problem.target_quat[:, column]
                for forward in (1.0, -1.0):
                    edge = sole_edge(feet.soles[side], feet.rest_quat[side], forward)  # type: ignore[union-attr]
                    moved = np.max(
                        [
                            np.linalg.norm(
                                carried(xpos[:, body], xquat[:, body], p) - carried(goal_pos, goal_quat, p), axis=1
                            )
                            for p in edge
                        ],
                        axis=0,
                    )
                    bad &= moved > FOOT_SLACK_M + 1e-9
            assert not bad.any(), (names[column], np.flatnonzero(bad)[:10], worse[bad][:10])
    # Away from flights the pelvis misses its goal as set in no more stance frames than it missed
    # the transferred one.
    stance = ~flight & ~near
    misses = lambda state: np.mean(state.solved.error_m[stance, k] > 0.01)  # noqa: E731
    assert misses(after) <= misses(before)


def test_the_bundled_walk_keeps_the_sources_pelvis_smoothness():
    # CMU 01_01 at 120 fps onto the bundled humanoid: the source's pelvis height accelerates by
    # 23 m/s^2 (p95); the first solve's by 45 (the legs stop short of the pelvis goal in double
    # support at a different compromise every frame). Its jumps are left as they were.
    run, before, after = staged(sample_path())
    assert acceleration_p95(pelvis_height(run, before), before.fps) > 1.5 * acceleration_p95(
        source_pelvis_height(run, before), before.fps
    )
    check_smooth_pelvis(run, before, after)


def test_a_walk_in_a_circle_keeps_the_sources_pelvis_smoothness(shared_dir):
    # A slow walk (120 fps) whose source pelvis accelerates by 3 m/s^2 (p95), the first solve's
    # by about 110: the trailing foot must roll onto its toe at every push-off.
    path = shared_dir / "mocap" / "bvh" / "root_above_pelvis_walkcircle_sst.bvh"
    if not path.is_file():
        pytest.skip(f"{path} not present")
    run, before, after = staged(path)
    check_smooth_pelvis(run, before, after)
