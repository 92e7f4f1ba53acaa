"""CCD inverse kinematics on MuJoCo kinematic trees (see `solve`)."""

from .problem import Bounce, Effector, IKResult, Order, PriorityMode, SolverOptions
from .solve import solve

__all__ = ["Bounce", "Effector", "IKResult", "Order", "PriorityMode", "SolverOptions", "solve"]
