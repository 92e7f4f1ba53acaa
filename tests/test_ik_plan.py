"""Planning tables: two-bone detection, windows, names."""

import dataclasses

import numpy as np
import pytest
from ik_models import HUMANOID, chain_tip, chain_tree, humanoid_effectors

from retarget.errors import InvariantError, UnknownNameError
from retarget.ik import SolverOptions, solve, solve_step_limited
from retarget.ik.plan import build_plan, cached_model_arrays, cached_plan, model_arrays
from retarget.mjcf import compile_mjcf, scalar_joint_columns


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


def test_cached_tables_equal_fresh_ones_for_any_base_order():
    tree = compile_mjcf(HUMANOID)
    effs = [dataclasses.replace(e, priority=i % 3) for i, e in enumerate(humanoid_effectors(tree))]
    opts = SolverOptions(reach_windows={"left_knee": (0.1, 2.0)})
    bases = [tree.body("pelvis"), tree.body(effs[0].body), tree.body(effs[1].body)]
    fresh_m = model_arrays(tree, effs, opts)
    m = cached_model_arrays(tree, effs, opts)
    assert cached_model_arrays(tree, effs, opts) is m
    for field, value in fresh_m._asdict().items():
        assert np.array_equal(getattr(m, field), value), field
    for order in (bases, bases[::-1], bases[1:], bases[:1]):  # slots filled in other orders
        fresh = build_plan(tree, fresh_m, effs, opts, order)
        cached = cached_plan(tree, m, effs, opts, order)
        for field, value in fresh._asdict().items():
            got = getattr(cached, field)
            assert got.dtype == value.dtype and np.array_equal(got, value), field
    other = cached_plan(tree, m, effs, dataclasses.replace(opts, two_bone_init=False), bases[:1])
    assert (other.knee == -1).all()  # options are part of the key


def test_step_limited_solve_leaves_the_shared_ranges_as_they_were():
    # The cached model arrays are shared by every later solve: the bounded re-solve narrows
    # ranges, and must not leave them narrowed.
    tree = compile_mjcf(HUMANOID)
    effs = humanoid_effectors(tree)
    rng = np.random.default_rng(3)
    frames = 6
    # Hands, toes and head wander 0.3 m about 1 m up: far steps between frames.
    targets = rng.normal(0.0, 0.3, (frames, len(effs), 3)) + np.array([0.0, 0.0, 1.0])
    opts = SolverOptions()
    solved = solve(tree, effs, targets, options=opts)
    m = cached_model_arrays(tree, effs, opts)
    lo, hi = m.j_lo.copy(), m.j_hi.copy()
    allowed = np.full((frames - 1, scalar_joint_columns(tree)[1].size), 1e-3)  # 1 mrad per frame
    _, count = solve_step_limited(tree, effs, targets, None, None, None, None, solved, allowed, opts)
    assert count > 0  # frames were re-solved with narrowed ranges
    assert np.array_equal(m.j_lo, lo) and np.array_equal(m.j_hi, hi)
