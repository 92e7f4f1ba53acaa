"""Re-rooting (paper 13): a planted foot as base, path joints, pelvis-rooted qpos out."""

import numpy as np
import pytest
from ik_models import HUMANOID, effector_positions, humanoid_effectors, random_qpos

from retarget.conventions import quat_angle
from retarget.ik import SolverOptions, solve
from retarget.ik.reroot import dof_path
from retarget.mjcf import compile_mjcf, forward_kinematics


@pytest.fixture(scope="module")
def humanoid():
    return compile_mjcf(HUMANOID)


def test_dof_path_sides(humanoid):
    foot = humanoid.body("left_foot")
    hand = humanoid.body("right_hand")
    path = dof_path(humanoid, foot, hand)
    names = [(humanoid.joint_names[j], s) for j, s in path]
    # From the foot up: ankle joints (last first), knee, hip (path joints, side -1) ...
    assert names[0] == ("left_ankle_inversion", -1)
    assert ("left_knee", -1) in names and ("left_hip_flexion", -1) in names
    # ... then down the spine and the right arm as ordinary joints.
    assert ("lumbar_flexion", 1) in names and names[-1] == ("right_wrist_deviation", 1)
    assert all(s == 1 for _, s in dof_path(humanoid, humanoid.body("pelvis"), hand))


def test_planted_foot_stays_fixed_while_the_rest_reaches(humanoid):
    rng = np.random.default_rng(3)
    effs = [e for e in humanoid_effectors(humanoid) if e.name != "left_toe"]
    nf = 6
    truth = random_qpos(humanoid, rng, frac=0.5, n=nf)
    truth[:, 2] = 1.0
    targets = effector_positions(humanoid, effs, truth)
    # Init: the true left foot pose, everything else at the rest pose but a different pelvis.
    init = truth.copy()
    init[:, 7:] = humanoid.qpos0[7:] + 0.5 * (truth[:, 7:] - humanoid.qpos0[7:])
    foot = humanoid.body("left_foot")
    xpos0, xquat0 = forward_kinematics(humanoid, truth)
    init_pos, init_quat = forward_kinematics(humanoid, init)
    # Give qpos_init the foot pose of the truth (that is what a planted foot means).
    bases = np.full(nf, foot)
    res = solve(
        humanoid,
        effs,
        targets,
        base_body=bases,
        qpos_init=truth,
        options=SolverOptions(warm_start=False, max_sweeps=20, restarts=2),
    )
    xpos, xquat = forward_kinematics(humanoid, res.qpos)
    np.testing.assert_allclose(xpos[:, foot], xpos0[:, foot], atol=1e-9)
    assert np.max(quat_angle(xquat[:, foot], xquat0[:, foot])) < 1e-9
    got = effector_positions(humanoid, effs, res.qpos)
    np.testing.assert_allclose(np.linalg.norm(got - targets, axis=-1), res.error_m, atol=1e-9)
    assert np.median(res.error_m) < 1e-3 and res.error_m.max() < 5e-3
    np.testing.assert_allclose(np.linalg.norm(res.qpos[:, 3:7], axis=1), 1.0, atol=1e-12)


def test_reroot_from_a_bad_start_moves_the_pelvis(humanoid):
    """From a start whose joints differ, the root free joint changes but the foot does not."""
    rng = np.random.default_rng(4)
    effs = [e for e in humanoid_effectors(humanoid) if e.name not in ("left_toe",)]
    truth = random_qpos(humanoid, rng, frac=0.5, n=1)
    truth[:, 2] = 1.0
    targets = effector_positions(humanoid, effs, truth)
    init = truth.copy()
    init[:, 7:] = humanoid.qpos0[7:]
    init[:, humanoid.jnt_qposadr[humanoid.joint("left_knee")]] = truth[
        0, humanoid.jnt_qposadr[humanoid.joint("left_knee")]
    ]
    foot = humanoid.body("left_foot")
    res = solve(
        humanoid,
        effs,
        targets,
        base_body=np.array([foot]),
        qpos_init=init,
        options=SolverOptions(max_sweeps=30, restarts=3),
    )
    x_init, _ = forward_kinematics(humanoid, init)
    x_res, _ = forward_kinematics(humanoid, res.qpos)
    np.testing.assert_allclose(x_res[0, foot], x_init[0, foot], atol=1e-9)
    assert np.linalg.norm(res.qpos[0, :3] - init[0, :3]) > 1e-3  # the pelvis moved
    assert np.max(res.error_m) < 0.02
