"""Compiled forward kinematics equals MuJoCo; base placement holds the base pose."""

import mujoco
import numpy as np
from ik_models import HUMANOID
from scipy.spatial.transform import Rotation

from retarget.conventions import quat_to_matrix
from retarget.ik import Effector, SolverOptions
from retarget.ik.fk import body_poses, forward, place_base
from retarget.ik.plan import model_arrays
from retarget.mjcf import KinematicTree

MIXED = """<mujoco><worldbody><body name="root" pos="0 0 1"><freejoint/><geom type="sphere" size="0.02"/>
  <body name="a" pos="0.1 0 0"><joint name="ball" type="ball" pos="0 0 0.05" range="0 80"/><geom type="sphere" size="0.02"/>
    <body name="b" pos="0 0.2 0" euler="10 20 30"><joint name="slide" type="slide" axis="1 1 0" range="-0.2 0.2"/>
      <joint name="hinge" type="hinge" axis="0 1 1" pos="0.02 0 0" range="-2 2" ref="0.3"/>
      <geom type="sphere" size="0.02"/></body></body></body></worldbody></mujoco>"""


def _random_qpos(model, rng):
    q = model.qpos0.copy()
    q[:3] = rng.normal(size=3)
    q[3:7] = Rotation.random(random_state=rng.integers(1e9)).as_quat(scalar_first=True)
    for j in range(1, model.njnt):
        adr = model.jnt_qposadr[j]
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
            q[adr : adr + 4] = Rotation.from_rotvec(rng.normal(size=3) * 0.5).as_quat(scalar_first=True)
        else:
            q[adr] = rng.uniform(*model.jnt_range[j])
    return q


def _state(tree):
    nb, nj = tree.num_bodies, len(tree.jnt_type)
    return (
        np.zeros((nb, 3)),
        np.zeros((nb, 3, 3)),
        np.zeros((nj, 3)),
        np.zeros((nj, 3)),
        np.zeros((nj, 3, 3)),
        np.zeros((3, 3, 3)),
    )


def _fk_args(m):
    return (m.b_parent, m.b_pos, m.b_mat, m.b_jntadr, m.b_jntnum, m.j_type, m.j_qadr, m.j_pos, m.j_axis, m.j_q0)


def test_forward_matches_mujoco_with_ball_slide_hinge_and_humanoid():
    rng = np.random.default_rng(0)
    for model in (mujoco.MjModel.from_xml_string(MIXED), mujoco.MjModel.from_xml_path(str(HUMANOID))):
        tree = KinematicTree.from_model(model)
        m = model_arrays(tree, [Effector("e", tree.body_names[-1])], SolverOptions())
        data = mujoco.MjData(model)
        for _ in range(5):
            q = _random_qpos(model, rng)
            data.qpos[:] = q
            mujoco.mj_kinematics(model, data)
            xpos, xmat, janchor, jaxis, jframe, scratch = _state(tree)
            forward(*_fk_args(m), q, xpos, xmat, janchor, jaxis, jframe, scratch)
            np.testing.assert_allclose(xpos, data.xpos, atol=1e-12)
            np.testing.assert_allclose(xmat.reshape(-1, 9), data.xmat, atol=1e-12)
            np.testing.assert_allclose(janchor[1:], data.xanchor[1:], atol=1e-12)
            np.testing.assert_allclose(jaxis[1:], data.xaxis[1:], atol=1e-12)


def test_place_base_moves_the_tree_so_the_base_keeps_its_pose_and_qpos_reproduces_it():
    model = mujoco.MjModel.from_xml_string(MIXED)
    tree = KinematicTree.from_model(model)
    m = model_arrays(tree, [Effector("e", "b")], SolverOptions())
    rng = np.random.default_rng(1)
    q = _random_qpos(model, rng)
    base = tree.body("b")
    want_pos = np.array([0.3, -0.2, 0.5])
    want_mat = Rotation.random(random_state=5).as_matrix()
    xpos, xmat, janchor, jaxis, jframe, scratch = _state(tree)
    forward(*_fk_args(m), q, xpos, xmat, janchor, jaxis, jframe, scratch)
    place_base(
        m.free_jnt,
        m.free_body,
        m.free_sub,
        m.b_jntadr,
        m.b_jntnum,
        m.j_type,
        m.j_qadr,
        base,
        want_pos,
        want_mat,
        q,
        xpos,
        xmat,
        janchor,
        jaxis,
        jframe,
        scratch,
    )
    np.testing.assert_allclose(xpos[base], want_pos, atol=1e-12)
    np.testing.assert_allclose(xmat[base], want_mat, atol=1e-12)
    out_pos, out_mat = np.zeros((1, 3)), np.zeros((1, 3, 3))
    body_poses(*_fk_args(m), q[None], np.array([base]), out_pos, out_mat)
    np.testing.assert_allclose(out_pos[0], want_pos, atol=1e-12)
    np.testing.assert_allclose(out_mat[0], want_mat, atol=1e-12)
    np.testing.assert_allclose(quat_to_matrix(q[3:7]), xmat[tree.body("root")], atol=1e-12)
