"""The first solve of a run: CCD of the whole clip (`IKProblem.solve`)."""

from __future__ import annotations

from dataclasses import replace

from .state import RunContext, RunState


def solve_clip(run: RunContext, state: RunState) -> RunState:
    """Every frame of the problem solved from its own start (the transfer, bases placed)."""
    return replace(state, solved=state.current_problem().solve())
