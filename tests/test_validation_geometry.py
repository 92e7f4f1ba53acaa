"""Support points: the lowest point of every primitive agrees with MuJoCo's plane collision."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget.validation.geometry import GeomPoints

SHAPES = {
    "sphere": 'type="sphere" size=".1"',
    "capsule": 'type="capsule" size=".05 .2"',
    "cylinder": 'type="cylinder" size=".08 .15"',
    "box": 'type="box" size=".1 .2 .05"',
    "ellipsoid": 'type="ellipsoid" size=".1 .2 .05"',
}


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_lowest_point_matches_mj_collision_depth(shape):
    xml = f"""<mujoco><worldbody><geom type="plane" size="2 2 .1"/>
      <body pos="0 0 1"><freejoint/><geom {SHAPES[shape]}/></body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    points = GeomPoints.from_model(model)
    rng = np.random.default_rng(7)
    for quat in Rotation.random(20, random_state=rng).as_quat(scalar_first=True):
        data.qpos[:3] = [0.1, -0.2, 0.05]  # low enough to penetrate in every orientation
        data.qpos[3:7] = quat
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        lowest = points.world_points(model, data.geom_xpos[None], data.geom_xmat.reshape(1, -1, 3, 3))[0, :, 2].min()
        assert data.ncon >= 1
        depth = -data.contact.dist[: data.ncon].min()
        assert -lowest == pytest.approx(depth, abs=1e-5)  # 10 um: ellipsoids go through MuJoCo's convex solver


def test_world_geoms_have_no_points():
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><geom type="plane" size="1 1 .1"/><geom type="box" size=".1 .1 .1"/></worldbody></mujoco>'
    )
    assert GeomPoints.from_model(model).point_geom.size == 0
