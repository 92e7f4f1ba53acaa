"""CCD inverse kinematics on MuJoCo kinematic trees (see `solve`)."""

from pathlib import Path

from .clip_problem import IKProblem
from .problem import Bounce, Effector, IKResult, Order, PriorityMode, SolverOptions
from .solve import solve, solve_step_limited

__all__ = [
    "Bounce",
    "Effector",
    "IKProblem",
    "IKResult",
    "Order",
    "PriorityMode",
    "SolverOptions",
    "kernels_cached",
    "solve",
    "solve_step_limited",
]


def kernels_cached() -> bool:
    """Whether numba's on-disk cache already holds the compiled solver (else the first solve
    compiles it, which takes about half a minute)."""
    return any((Path(__file__).parent / "__pycache__").glob("kernel.solve_frames-*.nbi"))
