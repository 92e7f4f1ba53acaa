"""Validation of the problem dataclasses."""

import math

import pytest

from retarget.errors import InvariantError
from retarget.ik import Bounce, Effector, Order, SolverOptions


def test_effector_validates_and_freezes_point():
    e = Effector("hand", "hand_body", [0.1, 0, 0])
    assert e.point == (0.1, 0.0, 0.0)
    for bad in (
        dict(point=(0, 0)),
        dict(point=(math.nan, 0, 0)),
        dict(weight=0),
        dict(priority=-1),
        dict(tolerance_m=0),
        dict(link_limit=0),
        dict(orientation_weight=-1),
    ):
        with pytest.raises(InvariantError):
            Effector("x", "b", **bad)


def test_options_enums_from_strings_and_mappings_frozen():
    o = SolverOptions(
        order="forward", bounce="smart", reach_windows={"knee": (0.1, 2.0)}, comfort_regions={"hip": 0.02}
    )
    assert o.order is Order.FORWARD and o.bounce is Bounce.SMART
    assert o.reach_windows == (("knee", (0.1, 2.0)),)
    assert o.comfort_regions == (("hip", 0.02),)
    with pytest.raises(InvariantError):
        SolverOptions(order="sideways")
    with pytest.raises(InvariantError):
        SolverOptions(reach_windows={"knee": (2.0, 0.1)})
    with pytest.raises(InvariantError):
        SolverOptions(bias_min=2.0, bias_max=1.0)
    with pytest.raises(InvariantError):
        SolverOptions(max_step_rad=0)
