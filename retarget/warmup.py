"""Compile (or load from numba's on-disk cache) the CCD solver's kernels before timed work.

The first solve on a machine compiles the kernels (about 35-40 s); later runs load them from the
cache beside `retarget/ik` in about a second. `warm_up_solver` does either on a problem of two
frames of a small model, so a run's `solved in ... (N frames/s)` figure measures solving only,
and the CLI can say that it is compiling (`retarget.ik.kernels_cached`).
"""

from __future__ import annotations

import sys
from typing import TextIO

import mujoco
import numpy as np

from .ik import Effector, SolverOptions, kernels_cached, solve, solve_step_limited
from .mjcf import KinematicTree, scalar_joint_columns

# A free root, hinges and a ball joint in two branches: every joint type and code path the
# kernels specialise on (types, not sizes, decide what numba compiles).
_WARM_MODEL = """
<mujoco><worldbody><body name="root"><freejoint/><geom type="sphere" size="0.05"/>
  <body name="thigh" pos="0 0.1 -0.1"><joint name="hip" type="ball" range="0 90"/>
    <geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.03"/>
    <body name="shin" pos="0 0 -0.4"><joint name="knee" type="hinge" axis="0 1 0" range="0 150"/>
      <geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.03"/>
      <body name="foot" pos="0 0 -0.4"><joint name="ankle" type="hinge" axis="0 1 0" range="-40 40"/>
        <geom type="box" size="0.1 0.04 0.02"/></body></body></body>
  <body name="arm" pos="0 -0.1 0.1"><joint name="shoulder" type="hinge" axis="1 0 0" range="-90 90"/>
    <joint name="slide" type="slide" axis="0 0 1" range="-0.1 0.1"/>
    <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.03"/>
    <body name="hand" pos="0 0 0.3"><geom type="sphere" size="0.03"/></body></body>
</body></worldbody></mujoco>"""


def warm_up_solver(stream: TextIO | None = sys.stderr, prog: str = "retarget") -> bool:
    """Compile or load the solver kernels; print one line on `stream` when they really compile
    (None: silent). Returns whether they were compiled."""
    compiling = not kernels_cached()
    if compiling and stream is not None:
        print(
            f"{prog}: compiling the CCD solver (first run on this machine only, about 40 s)...", file=stream, flush=True
        )
    tree = KinematicTree.from_model(mujoco.MjModel.from_xml_string(_WARM_MODEL))
    effectors = [
        Effector("foot", "foot", priority=0, orientation_weight=0.1),
        Effector("hand", "hand", (0.0, 0.0, 0.05), priority=1, link_limit=2),
    ]
    frames = 2
    targets = np.array([[[0.1, 0.1, -0.8], [0.0, -0.3, 0.3]], [[0.2, 0.1, -0.7], [0.1, -0.2, 0.4]]])
    quats = np.tile([1.0, 0.0, 0.0, 0.0], (frames, len(effectors), 1))
    active = np.ones((frames, len(effectors)), bool)
    bases = np.array([tree.body("root"), tree.body("foot")])
    qinit = np.tile(tree.qpos0, (frames, 1))
    options = SolverOptions(restarts=1, polish_iterations=2)
    solved = solve(tree, effectors, targets, quats, active, bases, qinit, options)
    allowed = np.zeros((frames - 1, scalar_joint_columns(tree)[1].size))
    solve_step_limited(tree, effectors, targets, quats, active, bases, qinit, solved, allowed, options)
    return compiling
