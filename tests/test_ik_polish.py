"""The damped least-squares polish (CCD + Jacobian hybrid)."""

import mujoco
import numpy as np
from ik_models import HUMANOID, effector_positions, humanoid_effectors, random_qpos

from retarget.ik import SolverOptions, solve
from retarget.ik.polish import cholesky_solve
from retarget.mjcf import KinematicTree, compile_mjcf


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
    hybrid = solve(
        tree, effs, targets, qpos_init=init, options=SolverOptions(polish=True, polish_iterations=6, **common)
    )
    assert np.median(hybrid.error_m) < 0.2 * np.median(plain.error_m)
    assert hybrid.success.mean() > plain.success.mean()
    assert np.all(hybrid.iterations <= 1 + 6)


# ---------------------------------------------------------------- Jacobian vs finite differences


def _jacobian_and_fd(tree, effectors, base_body, qpos, step=1e-6):
    """The polish Jacobian at qpos (all scalar/ball columns, position and orientation rows) and
    its central finite difference through the solver's own kinematics with the base re-placed."""
    from retarget.ik import SolverOptions
    from retarget.ik.fk import refresh
    from retarget.ik.polish import fill_jacobian
    from retarget.ik.rotmath import matrix_to_rotvec, quat_mul, rotvec_to_quat
    from retarget.ik.solve import _Problem
    from retarget.mjcf import BALL, HINGE, SLIDE

    frames = 1
    target_pos = np.zeros((frames, len(effectors), 3))
    target_quat = np.tile([1.0, 0.0, 0.0, 0.0], (frames, len(effectors), 1))
    problem = _Problem(
        tree, effectors, target_pos, target_quat, None, np.array([base_body]), qpos[None], SolverOptions()
    )
    m, pl, _, _, _, slots, base_pos, base_mat, tp, tmats, act, _ = problem.kernel_args
    st, slot = problem.state, int(slots[0])
    base = pl.base_body[slot]

    def effector_poses(q):
        st.q[:] = q
        refresh(m, st, base, base_pos[0], base_mat[0], tp[0], tmats[0], act[0], True)
        return st.pe.copy(), st.re.copy()

    col_j, col_c = [], []
    for j, t in enumerate(m.j_type):
        if t in (HINGE, SLIDE):
            col_j.append(j), col_c.append(0)
        elif t == BALL:
            col_j.extend([j] * 3), col_c.extend([0, 1, 2])
    ne = len(effectors)
    rows_e = np.repeat(np.arange(ne), 6)
    rows_kind = np.tile(np.repeat([0, 1], 3), ne)
    nc, nr = len(col_j), len(rows_e)
    jac = np.zeros((nr, nc))
    effector_poses(qpos)
    fill_jacobian(
        m.j_type,
        pl.side[slot],
        pl.moves[slot],
        m.e_level,
        m.e_weight,
        m.e_ow,
        st.jaxis,
        st.jframe,
        st.janchor,
        st.pe,
        np.array(col_j),
        np.array(col_c),
        nc,
        rows_e,
        rows_kind,
        nr,
        0,
        False,
        0.1,
        jac,
    )

    fd = np.zeros_like(jac)
    for col, (j, c) in enumerate(zip(col_j, col_c)):
        adr = m.j_qadr[j]
        poses = []
        for sign in (1.0, -1.0):
            q = qpos.copy()
            if m.j_type[j] == BALL:
                axis = np.zeros(3)
                axis[c] = sign * step
                dq, qn = np.zeros(4), np.zeros(4)
                rotvec_to_quat(axis, dq)
                quat_mul(dq, q[adr : adr + 4].copy(), qn)
                q[adr : adr + 4] = qn
            else:
                q[adr] += sign * step
            poses.append(effector_poses(q))
        (p_plus, r_plus), (p_minus, r_minus) = poses
        for e in range(ne):
            w_pos = np.sqrt(m.e_weight[e])
            w_rot = np.sqrt(m.e_weight[e] * m.e_ow[e])
            fd[6 * e : 6 * e + 3, col] = w_pos * (p_plus[e] - p_minus[e]) / (2 * step)
            turn = np.zeros(3)
            matrix_to_rotvec(r_plus[e] @ r_minus[e].T, turn)
            fd[6 * e + 3 : 6 * e + 6, col] = w_rot * turn / (2 * step)
    return jac, fd


def test_polish_jacobian_matches_finite_differences_on_the_humanoid_rooted_on_a_foot():
    # A planted left foot is the base: the left leg's joints lie between the base and the root,
    # so their columns carry side = -1 and move every other effector (the re-rooted case).
    from retarget.ik import Effector

    tree = compile_mjcf(HUMANOID)
    effectors = [
        Effector(name, body, (0.02, 0.01, -0.03), weight=w, orientation_weight=ow)
        for name, body, w, ow in (
            ("rf", "right_foot", 2.0, 0.3),
            ("lh", "left_hand", 1.0, 0.0),
            ("rh", "right_hand", 0.5, 0.1),
            ("head", "head", 1.0, 0.2),
        )
    ]
    qpos = random_qpos(tree, np.random.default_rng(7), frac=0.6)[0]
    jac, fd = _jacobian_and_fd(tree, effectors, tree.body("left_foot"), qpos)
    assert np.abs(jac).max() > 0.1  # the check is not vacuous
    np.testing.assert_allclose(jac, fd, rtol=0, atol=1e-6)  # [m/rad], [rad/rad] (weighted)


def test_polish_jacobian_matches_finite_differences_with_ball_and_slide_joints():
    from test_ik_fk import MIXED, _random_qpos

    from retarget.ik import Effector

    model = mujoco.MjModel.from_xml_string(MIXED)
    tree = KinematicTree.from_model(model)
    effectors = [Effector("tip", "b", (0.05, -0.02, 0.1), weight=1.5, orientation_weight=0.4)]
    qpos = _random_qpos(model, np.random.default_rng(3))
    jac, fd = _jacobian_and_fd(tree, effectors, tree.body("root"), qpos)
    assert np.abs(jac).max() > 0.1
    np.testing.assert_allclose(jac, fd, rtol=0, atol=1e-6)
