"""Planning tables: two-bone detection, windows, names."""

import pytest
from ik_models import HUMANOID, chain_tip, chain_tree, humanoid_effectors

from retarget.errors import InvariantError, UnknownNameError
from retarget.ik import SolverOptions
from retarget.ik.plan import build_plan, model_arrays
from retarget.mjcf import compile_mjcf


def test_two_bone_pairs_are_knees_and_elbows():
    tree = compile_mjcf(HUMANOID)
    effs = humanoid_effectors(tree)
    opts = SolverOptions()
    m = model_arrays(tree, effs, opts)
    pl = build_plan(tree, m, effs, opts, [tree.body("pelvis")])
    names = {e.name: (tree.joint_names[pl.knee[i]] if pl.knee[i] >= 0 else None) for i, e in enumerate(effs)}
    assert names["left_toe"] == "left_knee" and names["right_toe"] == "right_knee"
    assert names["left_hand_site"] == "left_elbow" and names["right_hand_site"] == "right_elbow"
    assert tree.joint_names[pl.hip[0]].startswith("left_hip")


def test_reach_windows_intersect_ranges_and_unknown_names_fail():
    tree = chain_tree(3)
    effs = [chain_tip(3)]
    m = model_arrays(tree, effs, SolverOptions(reach_windows={"lj1": (-5.0, 0.5)}))
    assert m.j_lo[1] == pytest.approx(tree.jnt_range[1, 0]) and m.j_hi[1] == 0.5
    assert m.j_mhi[1] == pytest.approx(tree.jnt_range[1, 1])
    with pytest.raises(UnknownNameError, match="lj0"):
        model_arrays(tree, effs, SolverOptions(comfort_regions={"elbow": 0.1}))
    with pytest.raises(InvariantError):
        model_arrays(tree, effs, SolverOptions(reach_windows={"lj1": (4.0, 5.0)}))


def test_backward_order_visits_far_joints_first():
    tree = chain_tree(4)
    opts = SolverOptions()
    m = model_arrays(tree, [chain_tip(4)], opts)
    pl = build_plan(tree, m, [chain_tip(4)], opts, [0])
    assert list(pl.lev_order[0, 0, :4]) == [3, 2, 1, 0]
    fwd = build_plan(tree, m, [chain_tip(4)], SolverOptions(order="forward"), [0])
    assert list(fwd.lev_order[0, 0, :4]) == [0, 1, 2, 3]
