"""Per-frame driver: analytic two-bone initialisation, warm start vs per-frame init."""

import numpy as np
from ik_models import HUMANOID, effector_positions, humanoid_effectors, random_qpos

from retarget.ik import Effector, SolverOptions, solve
from retarget.mjcf import compile_mjcf


def test_two_bone_init_unsticks_a_straight_knee():
    tree = compile_mjcf(HUMANOID)
    # The ankle itself (not the toe, which the ankle hinge could swing into place instead):
    # only the knee can shorten the hip-to-ankle distance.
    ankle = Effector("left_ankle", "left_foot")
    truth = tree.qpos0.copy()[None]
    knee = tree.jnt_qposadr[tree.joint("left_knee")]
    truth[0, knee] = 1.2
    truth[0, tree.jnt_qposadr[tree.joint("left_hip_flexion")]] = 0.6
    target = effector_positions(tree, [ankle], truth)
    start = tree.qpos0.copy()[None]  # knee straight: on its limit, CCD cannot bend it
    pure = dict(max_sweeps=3, polish=False, restarts=0)
    stuck = solve(tree, [ankle], target, qpos_init=start, options=SolverOptions(two_bone_init=False, **pure))
    fixed = solve(tree, [ankle], target, qpos_init=start, options=SolverOptions(two_bone_init=True, **pure))
    assert stuck.qpos[0, knee] == 0.0 and stuck.error_m[0, 0] > 0.1
    assert fixed.error_m[0, 0] < 0.6 * stuck.error_m[0, 0]
    assert 0.3 <= fixed.qpos[0, knee] <= np.radians(150) + 1e-12


def test_without_warm_start_each_frame_starts_from_its_init():
    tree = compile_mjcf(HUMANOID)
    effs = humanoid_effectors(tree)
    rng = np.random.default_rng(2)
    truth = random_qpos(tree, rng, 0.4, 3)
    truth[:, 2] = 1.0
    targets = effector_positions(tree, effs, truth)
    targets[1] = targets[0]
    # Frame 1's init is already its solution for frame 0's targets... only without warm start.
    init = np.stack([tree.qpos0, truth[0], tree.qpos0])
    init[:, :7] = truth[:, :7]
    init[1, :7] = truth[0, :7]
    res = solve(tree, effs, targets, qpos_init=init, options=SolverOptions(warm_start=False))
    np.testing.assert_allclose(res.qpos[1], truth[0], atol=1e-12)  # nothing to do: untouched
    assert res.iterations[1] == 0
