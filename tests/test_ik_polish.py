"""The damped least-squares polish (CCD + Jacobian hybrid)."""

import numpy as np

from ik_models import HUMANOID, effector_positions, humanoid_effectors, random_qpos
from retarget.ik import SolverOptions, solve
from retarget.ik.polish import cholesky_solve
from retarget.mjcf import compile_mjcf


def test_cholesky_solve_matches_numpy():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(7, 7))
    a = a @ a.T + 0.1 * np.eye(7)
    b = rng.normal(size=7)
    x = np.zeros(7)
    cholesky_solve(a.copy(), b, x)
    np.testing.assert_allclose(x, np.linalg.solve(a, b), atol=1e-10)


def test_polish_finishes_what_the_sweeps_started():
    tree = compile_mjcf(HUMANOID)
    effs = humanoid_effectors(tree)
    rng = np.random.default_rng(1)
    truth = random_qpos(tree, rng, 0.5, 8)
    truth[:, 2] = 1.0
    targets = effector_positions(tree, effs, truth)
    init = truth.copy()
    init[:, 7:] += rng.normal(scale=0.1, size=init[:, 7:].shape)
    common = dict(max_sweeps=1, restarts=0, warm_start=False)
    plain = solve(tree, effs, targets, qpos_init=init, options=SolverOptions(polish=False, **common))
    hybrid = solve(tree, effs, targets, qpos_init=init, options=SolverOptions(polish=True, polish_iterations=6, **common))
    assert np.median(hybrid.error_m) < 0.2 * np.median(plain.error_m)
    assert hybrid.success.mean() > plain.success.mean()
    assert np.all(hybrid.iterations <= 1 + 6)
