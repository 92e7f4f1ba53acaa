"""`IKProblem`: the whole IK problem of a clip as one value, solved by `IKProblem.solve`.

A run solves the same problem several times (the clip, then again for frames around pelvis
conflicts, for isolated bad frames, with balance shifts, with joint steps limited): each pass
takes the problem, or `.frames(idx)` of it, changes what it changes (`.with_goals`, a new
`qpos_init`) and solves that.

Units: metres, radians; quaternions (w, x, y, z); world frame Z up.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..errors import SolverInputError
from ..mjcf import KinematicTree
from .problem import Effector, IKResult, SolverOptions
from .solve import solve, solve_step_limited


@dataclass(frozen=True, eq=False)
class IKProblem:
    """The IK problem of F frames with E effectors on one model.

    tree: the target model.
    effectors: the E effectors; their `priority` fields are the priorities (0 first).
    target_pos: (F, E, 3) world position goal of each effector's point [m].
    target_quat: (F, E, 4) world (w, x, y, z) orientation goal of each effector's body.
    active: (F, E) bool, False switches an effector off for a frame.
    base_body: (F,) body index held fixed in each frame (a planted foot, or the pelvis).
    base_pos: (F, 3) world position of the base body [m]; base_quat: (F, 4) its world (w, x, y, z).
    qpos_init: (F, nq) start pose of each frame, its free joint placing the base at its pose.
    options: the solver's options (with the target's reach windows and comfort regions).

    The arrays are not copied; a pass that changes goals makes new arrays (`with_goals`).
    """

    tree: KinematicTree
    effectors: tuple[Effector, ...]
    target_pos: np.ndarray
    target_quat: np.ndarray
    active: np.ndarray
    base_body: np.ndarray
    base_pos: np.ndarray
    base_quat: np.ndarray
    qpos_init: np.ndarray
    options: SolverOptions

    def __post_init__(self) -> None:
        object.__setattr__(self, "effectors", tuple(self.effectors))
        frames, count = self.target_pos.shape[0], len(self.effectors)
        expected = {
            "target_pos": (frames, count, 3),
            "target_quat": (frames, count, 4),
            "active": (frames, count),
            "base_body": (frames,),
            "base_pos": (frames, 3),
            "base_quat": (frames, 4),
            "qpos_init": (frames, self.tree.nq),
        }
        for name, shape in expected.items():
            actual = np.shape(getattr(self, name))
            if actual != shape:
                raise SolverInputError(
                    name, f"shape {shape} (F = {frames} frames, E = {count} effectors)", f"shape {actual}"
                )

    @property
    def num_frames(self) -> int:
        return int(self.target_pos.shape[0])

    @property
    def effector_names(self) -> tuple[str, ...]:
        return tuple(e.name for e in self.effectors)

    @property
    def priorities(self) -> tuple[int, ...]:
        """(E,) each effector's priority (0 first; `Effector.priority`)."""
        return tuple(e.priority for e in self.effectors)

    def frames(self, idx: np.ndarray | Sequence[int] | slice) -> IKProblem:
        """The sub-problem of the frames `idx` (indices, a bool mask or a slice), in that order."""
        return replace(
            self,
            target_pos=self.target_pos[idx],
            target_quat=self.target_quat[idx],
            active=self.active[idx],
            base_body=self.base_body[idx],
            base_pos=self.base_pos[idx],
            base_quat=self.base_quat[idx],
            qpos_init=self.qpos_init[idx],
        )

    def with_goals(self, target_pos: np.ndarray) -> IKProblem:
        """The same problem with other position goals (F, E, 3) world [m]."""
        return replace(self, target_pos=target_pos)

    def solve(self) -> IKResult:
        """`ik.solve` of this problem."""
        return solve(
            self.tree,
            self.effectors,
            self.target_pos,
            self.target_quat,
            self.active,
            self.base_body,
            self.qpos_init,
            self.options,
        )

    def solve_step_limited(
        self, solved: IKResult, allowed: np.ndarray, kept: np.ndarray | None = None
    ) -> tuple[IKResult, int]:
        """`ik.solve_step_limited` of this problem: `solved` with its joint steps within `allowed`
        ((F-1, C) [rad or m] per hinge/slide column), the effectors of `kept` ((E,) bool) not
        pushed off their goals by the bounds."""
        return solve_step_limited(
            self.tree,
            self.effectors,
            self.target_pos,
            self.target_quat,
            self.active,
            self.base_body,
            self.qpos_init,
            solved,
            allowed,
            self.options,
            kept,
        )
