"""The IK problem's data: effectors, solver options and the result.

Units: metres, radians; quaternions (w, x, y, z); world frame Z up.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ..errors import ValidationError


class Order(enum.Enum):
    """Order in which a sweep visits the joints of the effectors' chains (paper section 5)."""

    BACKWARD = "backward"  #: leaf to base: most of the motion lands near the effectors.
    FORWARD = "forward"  #: base to leaf: motion lands near the base.


class Bounce(enum.Enum):
    """Bouncing back to the start of the order after each new joint (paper 5.1-5.2)."""

    NONE = "none"
    BOUNCE = "bounce"  #: after joint i, redo joints 0..i (prefixes of growing length).
    SMART = "smart"  #: restart at joint 0 only when a joint moved more than `smart_threshold_rad`.


class PriorityMode(enum.Enum):
    """How effectors with different `priority` interact (paper section 9)."""

    ORDERED = "ordered"  #: lower priority numbers are solved first and guarded afterwards.
    EQUAL = "equal"  #: priorities ignored; shared joints take the weighted optimum of all goals.


def _check(what: str, ok: bool, expected: str, actual: object) -> None:
    if not ok:
        raise ValidationError(what, expected, repr(actual))


@dataclass(frozen=True)
class Effector:
    """A point fixed on a body that should reach a position (and optionally orientation) target.

    name: label used in results and messages.
    body: MJCF body name the point is attached to.
    point: (3,) position in the body frame [m].
    weight: relative weight among effectors of the same priority (> 0).
    priority: 0 is the most important; lower numbers win (PriorityMode.ORDERED).
    orientation_weight: > 0 makes the body frame follow the orientation target; an orientation
        error of t [rad] costs about as much as a position error of sqrt(orientation_weight)*t [m].
    tolerance_m: the effector counts as reached within this distance [m].
    link_limit: at most this many joints up the chain (towards the base) may move to reach this
        effector (paper section 6); None = the whole chain.
    """

    name: str
    body: str
    point: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0)
    weight: float = 1.0
    priority: int = 0
    orientation_weight: float = 0.0
    tolerance_m: float = 1e-3
    link_limit: int | None = None

    def __post_init__(self) -> None:
        point = np.asarray(self.point, dtype=float)
        _check(
            f"effector {self.name!r} point",
            point.shape == (3,) and bool(np.all(np.isfinite(point))),
            "3 finite numbers [m]",
            self.point,
        )
        object.__setattr__(self, "point", tuple(float(x) for x in point))
        _check(f"effector {self.name!r} weight", math.isfinite(self.weight) and self.weight > 0, "> 0", self.weight)
        _check(
            f"effector {self.name!r} priority",
            int(self.priority) == self.priority and self.priority >= 0,
            "integer >= 0",
            self.priority,
        )
        _check(
            f"effector {self.name!r} orientation_weight",
            math.isfinite(self.orientation_weight) and self.orientation_weight >= 0,
            ">= 0",
            self.orientation_weight,
        )
        _check(
            f"effector {self.name!r} tolerance_m",
            math.isfinite(self.tolerance_m) and self.tolerance_m > 0,
            "> 0 [m]",
            self.tolerance_m,
        )
        _check(
            f"effector {self.name!r} link_limit",
            self.link_limit is None or int(self.link_limit) >= 1,
            "None or an integer >= 1",
            self.link_limit,
        )


def _frozen_mapping(value: Mapping | tuple | None, what: str, pair: bool) -> tuple:
    if value is None:
        return ()
    items: list[tuple[str, object]] = []
    for name, v in dict(value).items():
        if pair:
            lo, hi = (float(x) for x in v)
            _check(
                f"{what}[{name!r}]",
                math.isfinite(lo) and math.isfinite(hi) and lo <= hi,
                "(lo, hi) finite with lo <= hi",
                v,
            )
            items.append((str(name), (lo, hi)))
        else:
            r = float(v)
            _check(f"{what}[{name!r}]", math.isfinite(r) and r >= 0, "a distance >= 0 [m]", v)
            items.append((str(name), r))
    return tuple(sorted(items))


@dataclass(frozen=True)
class SolverOptions:
    """Knobs of the CCD solver; the defaults are tuned for retargeting humanoids.

    max_sweeps: CCD sweeps per frame (one sweep visits every joint of every priority level once).
    tolerance: if set [m], replaces every effector's `tolerance_m`.
    orientation_tolerance_rad: an effector with orientation_weight > 0 counts as reached only
        when its orientation error is below this as well.
    order, bounce, priority_mode: see the Enums.
    smart_threshold_rad: SMART bounce restarts at the first joint when a joint moved more.
    bias: corrective-angle factor (paper 8): > 1 over-relaxes (faster on chains), < 1 damps.
    bias_feedback_m: error feedback: the applied factor is 1 + (bias - 1) * min(1, err / this),
        so the bias fades out near the target (err = largest error the joint serves).
    bias_min, bias_max: clamp of the applied factor.
    max_step_rad: largest rotation per joint update [rad]; max_step_m likewise for slides [m].
    restarts: extra attempts from perturbed poses for frames that end unsolved with a joint of
        their chains at a limit (paper 7); the best attempt is kept. Deterministic: frame f uses
        the random stream seeded with (seed, f).
    restart_spread: perturbation as a fraction of each joint's range (or of pi if unlimited).
    seed: seed of the restarts.
    reach_windows: joint name -> (lo, hi) [rad or m]: a solver-side sub-range the joint may not
        leave (paper 10); a straightening chain then passes the motion on to the next joint.
        Intersected with the MJCF range.
    comfort_regions: joint name -> distance [m] (paper 11): the joint is left alone while every
        effector it serves is already within that distance of its target.
    ball_twist_limits: ball joint name -> twist limit [rad]; default: the joint's range[1].
    polish: after the CCD sweeps, frames still out of tolerance get a few damped least-squares
        (Levenberg-Marquardt) steps on the same joints (a CCD + Jacobian hybrid).
    polish_iterations, polish_damping: LM step budget and initial damping lambda, added to the
        diagonal of JᵀJ (units of JᵀJ: m² per rad² of joint step for position rows; not a length).
    two_bone_init: analytic law-of-cosines initialisation of knee/elbow-like hinges before the
        sweeps (for chains hip-knee-ankle whose middle hinge sets the hip-to-ankle distance).
    warm_start: start frame f from frame f-1's solution (temporal coherence); the base pose
        always comes from qpos_init[f]. Without it every frame starts from qpos_init[f].
    """

    max_sweeps: int = 2
    tolerance: float | None = None
    orientation_tolerance_rad: float = 0.02
    order: Order = Order.BACKWARD
    bounce: Bounce = Bounce.NONE
    priority_mode: PriorityMode = PriorityMode.ORDERED
    smart_threshold_rad: float = 1e-3
    bias: float = 1.0
    bias_feedback_m: float = 0.05
    bias_min: float = 0.5
    bias_max: float = 1.5
    max_step_rad: float = 0.6
    max_step_m: float = 0.1
    restarts: int = 1
    restart_spread: float = 0.3
    seed: int = 0
    reach_windows: Mapping[str, tuple[float, float]] | tuple = field(default=())
    comfort_regions: Mapping[str, float] | tuple = field(default=())
    ball_twist_limits: Mapping[str, float] | tuple = field(default=())
    polish: bool = True
    polish_iterations: int = 4
    polish_damping: float = 1e-2
    two_bone_init: bool = True
    warm_start: bool = True

    def __post_init__(self) -> None:
        for name in ("order", "bounce", "priority_mode"):
            enum_type = {"order": Order, "bounce": Bounce, "priority_mode": PriorityMode}[name]
            value = getattr(self, name)
            if not isinstance(value, enum_type):
                try:
                    object.__setattr__(self, name, enum_type(value))
                except ValueError:
                    raise ValidationError(name, f"one of {[m.value for m in enum_type]}", repr(value)) from None
        _check(
            "max_sweeps",
            int(self.max_sweeps) == self.max_sweeps and self.max_sweeps >= 0,
            "integer >= 0",
            self.max_sweeps,
        )
        _check(
            "tolerance",
            self.tolerance is None or (math.isfinite(self.tolerance) and self.tolerance > 0),
            "None or > 0 [m]",
            self.tolerance,
        )
        for name in (
            "orientation_tolerance_rad",
            "smart_threshold_rad",
            "bias",
            "bias_feedback_m",
            "bias_min",
            "bias_max",
            "max_step_rad",
            "max_step_m",
            "polish_damping",
        ):
            value = getattr(self, name)
            _check(name, isinstance(value, (int, float)) and math.isfinite(value) and value > 0, "> 0", value)
        _check(
            "bias_min/bias_max", self.bias_min <= self.bias_max, "bias_min <= bias_max", (self.bias_min, self.bias_max)
        )
        _check("restarts", int(self.restarts) == self.restarts and self.restarts >= 0, "integer >= 0", self.restarts)
        _check("restart_spread", 0 <= self.restart_spread <= 1, "in [0, 1]", self.restart_spread)
        _check(
            "polish_iterations",
            int(self.polish_iterations) == self.polish_iterations and self.polish_iterations >= 0,
            "integer >= 0",
            self.polish_iterations,
        )
        object.__setattr__(self, "reach_windows", _frozen_mapping(self.reach_windows, "reach_windows", True))
        object.__setattr__(self, "comfort_regions", _frozen_mapping(self.comfort_regions, "comfort_regions", False))
        object.__setattr__(
            self, "ball_twist_limits", _frozen_mapping(self.ball_twist_limits, "ball_twist_limits", False)
        )


class IKResult(NamedTuple):
    """Solution of a clip.

    qpos: (F, nq) MuJoCo qpos; the root free joint (if any) places the base where it was asked.
    error_m: (F, E) position error per effector [m] (0 where the effector was inactive).
    orientation_error_rad: (F, E) [rad] (0 without orientation target or when inactive).
    iterations: (F,) CCD sweeps plus polish steps spent on the frame (restarts included).
    success: (F,) every active effector within tolerance (and orientation tolerance if weighted).
    """

    qpos: np.ndarray
    error_m: np.ndarray
    orientation_error_rad: np.ndarray
    iterations: np.ndarray
    success: np.ndarray
