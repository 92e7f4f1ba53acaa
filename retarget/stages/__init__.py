"""The stages of a run, one module per step of the data flow; `pipeline.STAGES` orders them.

source: reference frame, scaling, rotation transfer. contacts: the target's feet, contacts,
support plan. goals: the clip's `IKProblem`. solve: the first CCD solve. coherence: passes that
repair a solved clip. balance: the balance goal. pelvis: the pelvis held on a smooth path within
the legs' reach, the legs solved again from it. report: the result and its summary.
"""

from . import balance, coherence, contacts, goals, pelvis, report, solve, source
from .report import RunOutput
from .state import Contacts, RunContext, RunState, SourcePose, Stage, TargetFeet

__all__ = [
    "Contacts",
    "RunContext",
    "RunOutput",
    "RunState",
    "SourcePose",
    "Stage",
    "TargetFeet",
    "balance",
    "coherence",
    "contacts",
    "goals",
    "pelvis",
    "report",
    "solve",
    "source",
]
