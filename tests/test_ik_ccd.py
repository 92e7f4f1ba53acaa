"""The hinge corrective rotation is the exact (weighted) optimum about the joint axis."""

import numpy as np
from ik_models import chain_tree, effector_positions

from retarget.ik import Effector, SolverOptions, solve
from retarget.ik.ccd import gain_factor

ONE = SolverOptions(max_sweeps=1, polish=False, two_bone_init=False, restarts=0, max_step_rad=4.0)


def test_gain_factor_feedback_and_clamp():
    assert gain_factor(1.2, 0.1, 0.5, 1.5, 1.0) == 1.2  # far: full bias
    assert abs(gain_factor(1.2, 0.1, 0.5, 1.5, 0.05) - 1.1) < 1e-12  # halfway: half the bias
    assert gain_factor(3.0, 0.1, 0.5, 1.5, 1.0) == 1.5  # clamped
    assert gain_factor(0.1, 0.1, 0.5, 1.5, 1.0) == 0.5


def test_single_hinge_step_matches_brute_force_with_weights_and_projection():
    # A hinge about z: targets off the rotation plane must be projected (3D target, 2D joint).
    tree = chain_tree(1, length=1.0)
    effs = [Effector("a", "l0", (1.0, 0.0, 0.0), weight=1.0), Effector("b", "l0", (0.5, 0.2, 0.3), weight=3.0)]
    targets = np.array([[[0.2, 0.9, 0.7], [-0.4, 0.1, -0.2]]])
    res = solve(
        tree,
        effs,
        targets,
        options=SolverOptions(
            priority_mode="equal",
            tolerance=1e-9,
            max_sweeps=1,
            polish=False,
            two_bone_init=False,
            restarts=0,
            max_step_rad=4.0,
        ),
    )
    angles = np.linspace(-np.pi, np.pi, 200001)
    q = np.tile(tree.qpos0, (len(angles), 1))
    q[:, 0] = angles
    pos = effector_positions(tree, effs, q)
    cost = 1.0 * np.sum((pos[:, 0] - targets[0, 0]) ** 2, 1) + 3.0 * np.sum((pos[:, 1] - targets[0, 1]) ** 2, 1)
    assert abs(res.qpos[0, 0] - angles[np.argmin(cost)]) < 1e-4
