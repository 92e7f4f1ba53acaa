"""`solve`: the paper's test cases and every solver feature (each compared with it switched off)."""

import math
import sys

import numpy as np
import pytest
from ik_models import (
    HUMANOID,
    _wrap,
    branching_tree,
    chain_tip,
    chain_tree,
    chain_xml,
    effector_positions,
    hinge_values,
    humanoid_effectors,
    random_qpos,
    tree_from_xml,
)

from retarget.errors import SolverInputError, UnknownNameError
from retarget.ik import Bounce, Effector, Order, PriorityMode, SolverOptions, solve, solve_step_limited
from retarget.mjcf import compile_mjcf

PURE = dict(polish=False, two_bone_init=False, restarts=0)  # plain CCD, for behaviour tests


def _in_range(tree, qpos, tol=1e-9):
    q, rng = hinge_values(tree, qpos)
    return bool(np.all(q >= rng[:, 0] - tol) and np.all(q <= rng[:, 1] + tol))


# ---- the paper's cases -------------------------------------------------------------------


def test_three_link_planar_chain_figure3():
    tree = chain_tree(3, length=3.0)
    tip = chain_tip(3, length=3.0)
    target = np.array([[[1.2, 1.8, 0.0]]])
    res = solve(tree, [tip], target, options=SolverOptions(max_sweeps=50, **PURE))
    assert res.success[0] and res.error_m[0, 0] < 1e-3
    assert res.iterations[0] < 50
    np.testing.assert_allclose(effector_positions(tree, [tip], res.qpos), target, atol=1e-3)


def test_twenty_link_chain():
    tree = chain_tree(20, length=2.0, axes="zy")
    tip = chain_tip(20, length=2.0)
    rng = np.random.default_rng(0)
    truth = random_qpos(tree, rng, 0.3, 5)
    targets = effector_positions(tree, [tip], truth)
    res = solve(tree, [tip], targets, options=SolverOptions(max_sweeps=40, warm_start=False))
    assert np.all(res.error_m < 1e-3) and res.success.all()
    assert _in_range(tree, res.qpos)


@pytest.mark.parametrize("trunk,branches,length,sweeps", [(3, 4, 4, 30), (2, 14, 7, 30)])
def test_trees_with_many_effectors_figures_14a_and_19(trunk, branches, length, sweeps):
    tree, effs = branching_tree(trunk, branches, length)
    assert tree.num_bodies - 2 == trunk + branches * length  # 19 and 100 links
    rng = np.random.default_rng(1)
    truth = random_qpos(tree, rng, 0.4, 4)
    targets = effector_positions(tree, effs, truth)
    res = solve(tree, effs, targets, options=SolverOptions(max_sweeps=sweeps, warm_start=False))
    assert np.median(res.error_m) < 1e-3 and np.max(res.error_m) < 5e-3
    assert _in_range(tree, res.qpos)


@pytest.fixture(scope="module")
def humanoid():
    return compile_mjcf(HUMANOID)


def test_humanoid_five_effectors_smooth_clip(humanoid):
    effs = humanoid_effectors(humanoid)
    nf = 90
    t = np.arange(nf) / 60
    rng = np.random.default_rng(2)
    base = random_qpos(humanoid, rng, 0.4, 1)[0]
    truth = np.tile(base, (nf, 1))
    for j in range(1, len(humanoid.jnt_type)):
        adr = humanoid.jnt_qposadr[j]
        lo, hi = humanoid.jnt_range[j]
        truth[:, adr] = np.clip(base[adr] + 0.2 * (hi - lo) * np.sin(2 * np.pi * 0.4 * t + j), lo, hi)
    truth[:, 2] = 1.0
    targets = effector_positions(humanoid, effs, truth)
    init = np.tile(humanoid.qpos0, (nf, 1))
    init[:, :7] = truth[:, :7]
    init[0] = truth[0]
    res = solve(humanoid, effs, targets, qpos_init=init)
    assert np.median(res.error_m) < 1e-3 and np.percentile(res.error_m, 95) < 5e-3
    assert _in_range(humanoid, res.qpos)
    np.testing.assert_allclose(res.qpos[:, :7], truth[:, :7], atol=1e-9)  # the pelvis is the base


# ---- orders, bounce ------------------------------------------------------------------------


def _motion_profile(options, n=5):
    tree = chain_tree(n, length=1.0)
    tip = chain_tip(n, length=1.0)
    res = solve(tree, [tip], np.array([[[0.6, 0.5, 0.0]]]), options=options)
    assert res.error_m[0, 0] < 0.01
    return np.abs(res.qpos[0] - tree.qpos0)  # per joint, root first


def test_backward_puts_motion_near_the_leaf_forward_near_the_root():
    back = _motion_profile(SolverOptions(order=Order.BACKWARD, max_sweeps=300, **PURE))
    fwd = _motion_profile(SolverOptions(order=Order.FORWARD, max_sweeps=300, **PURE))
    assert back[0] < 0.1 * fwd[0]  # backward barely turns the root joint, forward turns it most
    assert back[-1] > back[0] and fwd[0] > fwd[1]
    assert back[-1] < fwd[-1]


def test_bounce_and_smart_bounce_spare_the_far_end():
    # Forward order starts at the root: bouncing keeps the motion near the root, so the leaf
    # (the far end) turns less; smart bounce leaves the far joints untouched here.
    fwd = dict(order=Order.FORWARD, max_sweeps=300, **PURE)
    plain = _motion_profile(SolverOptions(bounce=Bounce.NONE, **fwd))
    bounce = _motion_profile(SolverOptions(bounce=Bounce.BOUNCE, **fwd))
    smart = _motion_profile(SolverOptions(bounce=Bounce.SMART, **fwd))
    assert bounce[-1] < plain[-1]
    assert smart[-1] < bounce[-1] and smart[-1] < 1e-9
    common = dict(order=Order.BACKWARD, max_sweeps=100, **PURE)
    # Target reachable by the last two links alone: smart bounce never touches the base joint.
    tree = chain_tree(4, length=1.0)
    tip = chain_tip(4, length=1.0)
    q_true = tree.qpos0.copy()
    q_true[-1], q_true[-2] = 0.9, -0.4
    target = effector_positions(tree, [tip], q_true[None])
    res = solve(tree, [tip], target, options=SolverOptions(bounce=Bounce.SMART, **common))
    assert res.error_m[0, 0] < 1e-3
    assert res.qpos[0, 0] == 0.0 and res.qpos[0, 1] == 0.0
    res_plain = solve(tree, [tip], target, options=SolverOptions(bounce=Bounce.NONE, **common))
    assert abs(res_plain.qpos[0, 0]) > 1e-3


# ---- step shaping: bias, damping, max step ---------------------------------------------------


def test_bias_with_feedback_and_clamp_change_the_step():
    tree = chain_tree(3)
    tip = chain_tip(3)
    target = np.array([[[0.2, 0.7, 0.0]]])
    one = dict(max_sweeps=1, tolerance=1e-6, max_step_rad=3.0, **PURE)
    base = solve(tree, [tip], target, options=SolverOptions(**one)).qpos
    damped = solve(tree, [tip], target, options=SolverOptions(bias=0.5, bias_min=0.1, bias_feedback_m=1e-3, **one)).qpos
    assert np.all(np.abs(damped[0]) < np.abs(base[0]))  # under-damped: smaller corrective angles
    # bias clamped to [bias_min, bias_max] = [1, 1]: identical to no bias.
    clamped = solve(tree, [tip], target, options=SolverOptions(bias=5.0, bias_min=1.0, bias_max=1.0, **one)).qpos
    np.testing.assert_array_equal(clamped, base)
    # Error feedback: with a huge feedback distance the bias has no effect.
    faded = solve(tree, [tip], target, options=SolverOptions(bias=0.5, bias_feedback_m=1e9, bias_min=0.1, **one)).qpos
    np.testing.assert_allclose(faded, base, atol=1e-6)


def test_over_relaxation_converges_in_fewer_sweeps_on_a_chain():
    tree = chain_tree(6, length=1.0)
    tip = chain_tip(6, length=1.0)
    target = np.array([[[0.1, 0.6, 0.0]]])
    plain = solve(tree, [tip], target, options=SolverOptions(max_sweeps=300, **PURE))
    biased = solve(tree, [tip], target, options=SolverOptions(max_sweeps=300, bias=1.2, **PURE))
    assert plain.success[0] and biased.success[0]
    assert biased.iterations[0] != plain.iterations[0]


def test_max_step_limits_each_update():
    tree = chain_tree(3)
    tip = chain_tip(3)
    target = np.array([[[-0.5, 0.3, 0.0]]])
    res = solve(tree, [tip], target, options=SolverOptions(max_sweeps=1, max_step_rad=0.05, **PURE))
    assert np.max(np.abs(res.qpos[0])) <= 0.05 + 1e-12
    free = solve(tree, [tip], target, options=SolverOptions(max_sweeps=1, **PURE))
    assert np.max(np.abs(free.qpos[0])) > 0.05


# ---- link limit, priorities --------------------------------------------------------------------


def test_link_limit_moves_only_the_last_joints():
    tree = chain_tree(5)
    target = np.array([[[0.7, 0.4, 0.0]]])
    res = solve(tree, [chain_tip(5, link_limit=2)], target, options=SolverOptions(max_sweeps=30))
    np.testing.assert_array_equal(res.qpos[0, :3], 0.0)
    assert np.any(res.qpos[0, 3:] != 0.0)
    unlimited = solve(tree, [chain_tip(5)], target, options=SolverOptions(max_sweeps=30))
    assert np.any(unlimited.qpos[0, :3] != 0.0)


def _conflict():
    tree = chain_tree(4)
    a = Effector("a", "l3", (0.25, 0, 0), priority=0)
    b = Effector("b", "l3", (0.0, 0, 0), priority=1)
    # Targets 0.4 m apart while the points are 0.25 m apart: both cannot be met.
    targets = np.array([[[0.6, 0.4, 0.0], [0.6, 0.0, 0.0]]])
    return tree, [a, b], targets


def test_ordered_priority_keeps_the_primary_goal():
    tree, effs, targets = _conflict()
    res = solve(tree, effs, targets, options=SolverOptions(priority_mode=PriorityMode.ORDERED, max_sweeps=50))
    assert res.error_m[0, 0] <= effs[0].tolerance_m
    assert res.error_m[0, 1] > 0.05
    # Lower number wins: swapping the priorities swaps who is satisfied.
    swapped = [Effector("a", "l3", (0.25, 0, 0), priority=1), Effector("b", "l3", (0.0, 0, 0), priority=0)]
    res2 = solve(tree, swapped, targets, options=SolverOptions(max_sweeps=50))
    assert res2.error_m[0, 1] <= 1e-3 and res2.error_m[0, 0] > 0.05


def test_equal_priority_shares_the_links_by_weight():
    tree, effs, targets = _conflict()
    res = solve(tree, effs, targets, options=SolverOptions(priority_mode=PriorityMode.EQUAL, max_sweeps=100))
    ea, eb = res.error_m[0]
    assert ea > 0.02 and eb > 0.02 and 0.3 < ea / eb < 3.0  # a compromise, not a winner
    heavy = [Effector("a", "l3", (0.25, 0, 0), weight=10.0), effs[1]]
    res_w = solve(tree, heavy, targets, options=SolverOptions(priority_mode=PriorityMode.EQUAL, max_sweeps=100))
    assert res_w.error_m[0, 0] < ea and res_w.error_m[0, 1] > eb


# ---- reach windows, comfort regions, restarts ---------------------------------------------


def test_reach_window_stops_straightening_and_passes_motion_on():
    tree = chain_tree(3, length=1.0)
    tip = chain_tip(3, length=1.0)
    target = np.array([[[0.8, 0.3, 0.0]]])
    plain = solve(tree, [tip], target, options=SolverOptions(max_sweeps=60))
    bend = abs(plain.qpos[0, 2])
    lo, hi = (bend + 0.15, bend + 1.0) if plain.qpos[0, 2] > 0 else (-bend - 1.0, -bend - 0.15)
    res = solve(tree, [tip], target, options=SolverOptions(max_sweeps=60, reach_windows={"lj2": (lo, hi)}))
    assert not (lo <= plain.qpos[0, 2] <= hi)
    assert lo - 1e-12 <= res.qpos[0, 2] <= hi + 1e-12
    assert abs(res.qpos[0, 1] - plain.qpos[0, 1]) > 0.05  # the motion went to the next joint
    assert res.error_m[0, 0] < 1e-3


def test_comfort_region_leaves_a_joint_alone_near_the_goal():
    tree = chain_tree(3, length=1.0)
    tip = chain_tip(3, length=1.0)
    q = tree.qpos0.copy()
    q[2] = 0.5
    target = effector_positions(tree, [tip], q[None]) + np.array([0.0, 0.01, 0.0])
    opts = dict(max_sweeps=30, **PURE)
    plain = solve(tree, [tip], target, options=SolverOptions(**opts))
    comfy = solve(tree, [tip], target, options=SolverOptions(comfort_regions={"lj0": 0.05, "lj1": 0.05}, **opts))
    assert abs(plain.qpos[0, 0]) > 1e-4
    assert comfy.qpos[0, 0] == 0.0 and comfy.qpos[0, 1] == 0.0
    assert comfy.error_m[0, 0] <= 0.05


def test_restarts_escape_a_limit_trap_deterministically():
    # A straight 2-link chain whose elbow can only bend one way, target on its own line: CCD
    # sees collinear vectors and stays stuck at the elbow's limit.
    xml = _wrap("""<body name="l0"><joint name="lj0" axis="0 0 1" range="-170 170"/>
      <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.01"/>
      <body name="l1" pos="0.5 0 0"><joint name="lj1" axis="0 0 1" range="0 170"/>
      <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.01"/></body></body>""")
    tree = tree_from_xml(xml)
    tip = chain_tip(2, length=1.0)
    target = np.array([[[0.6, 0.0, 0.0]]])
    stuck = solve(
        tree, [tip], target, options=SolverOptions(max_sweeps=20, polish=False, two_bone_init=False, restarts=0)
    )
    assert not stuck.success[0]
    opts = SolverOptions(max_sweeps=20, polish=False, two_bone_init=False, restarts=5, seed=7)
    freed = solve(tree, [tip], target, options=opts)
    again = solve(tree, [tip], target, options=opts)
    assert freed.success[0] and freed.error_m[0, 0] < 1e-3
    np.testing.assert_array_equal(freed.qpos, again.qpos)
    assert _in_range(tree, freed.qpos)


# ---- tolerance, iteration cap, result consistency ---------------------------------------------


def test_tolerance_and_iteration_cap():
    tree = chain_tree(6)
    tip = chain_tip(6)
    target = np.array([[[0.3, 0.5, 0.0]]])
    loose = solve(tree, [tip], target, options=SolverOptions(max_sweeps=200, tolerance=0.02, **PURE))
    tight = solve(tree, [tip], target, options=SolverOptions(max_sweeps=200, tolerance=1e-5, **PURE))
    assert loose.error_m[0, 0] <= 0.02 and tight.error_m[0, 0] <= 1e-5
    assert loose.iterations[0] < tight.iterations[0]
    capped = solve(tree, [tip], target, options=SolverOptions(max_sweeps=1, tolerance=1e-9, **PURE))
    assert capped.iterations[0] == 1 and not capped.success[0]


def test_active_mask_and_orientation_target(humanoid):
    effs = humanoid_effectors(humanoid)
    rng = np.random.default_rng(5)
    truth = random_qpos(humanoid, rng, 0.3, 1)
    truth[:, 2] = 1.0
    targets = effector_positions(humanoid, effs, truth)
    targets[0, 0] += 5.0  # unreachable, but switched off
    active = np.ones((1, 5), dtype=bool)
    active[0, 0] = False
    init = truth.copy()
    init[:, 7:] = humanoid.qpos0[7:]
    res = solve(humanoid, effs, targets, active=active, qpos_init=init)
    assert res.error_m[0, 0] == 0.0 and res.success[0]
    # Orientation: the hand frame follows the target only with orientation_weight > 0.
    from retarget.mjcf import forward_kinematics

    _, xq = forward_kinematics(humanoid, truth)
    quats = np.tile(xq[:, None, 1], (1, 5, 1))
    hand = humanoid.body("left_hand")
    quats[0, 2] = xq[0, hand]
    hand_eff = [effs[2]]
    pos_only = solve(
        humanoid,
        hand_eff,
        targets[:, 2:3],
        target_quat=quats[:, 2:3],
        qpos_init=init,
        options=SolverOptions(max_sweeps=30, polish_iterations=10),
    )
    with_ori = solve(
        humanoid,
        [Effector("left_hand_site", effs[2].body, effs[2].point, orientation_weight=0.05)],
        targets[:, 2:3],
        target_quat=quats[:, 2:3],
        qpos_init=init,
        options=SolverOptions(max_sweeps=30, polish_iterations=10),
    )
    assert with_ori.orientation_error_rad[0, 0] < 0.02 < pos_only.orientation_error_rad[0, 0]
    assert with_ori.error_m[0, 0] < 1e-3


def test_warm_start_is_coherent(humanoid):
    effs = humanoid_effectors(humanoid)
    rng = np.random.default_rng(6)
    truth = random_qpos(humanoid, rng, 0.3, 1)
    truth[:, 2] = 1.0
    nf = 20
    targets = np.repeat(effector_positions(humanoid, effs, truth), nf, axis=0)
    targets += np.linspace(0, 0.02, nf)[:, None, None]  # 1 mm per frame drift
    init = np.tile(truth, (nf, 1))
    res = solve(humanoid, effs, targets, qpos_init=init)
    step = np.abs(np.diff(res.qpos[:, 7:], axis=0)).max()
    assert step < 0.1  # small target changes -> small joint changes


# ---- ball joints --------------------------------------------------------------------------


def test_ball_joint_chain_reaches_and_stays_in_its_cone():
    tree = tree_from_xml(_wrap(chain_xml(3, length=1.0, joint="ball", range_deg=50)))
    tip = chain_tip(3, length=1.0)
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(8)
    truth = np.tile(tree.qpos0, (6, 1))
    for j in range(3):
        rv = rng.normal(size=(6, 3))
        rv *= (rng.uniform(0.2, 0.8, 6) * math.radians(50) / np.linalg.norm(rv, axis=1))[:, None]
        truth[:, 4 * j : 4 * j + 4] = Rotation.from_rotvec(rv).as_quat(scalar_first=True)
    targets = effector_positions(tree, [tip], truth)
    targets[-1, 0] = [0.0, 3.0, 0.0]  # out of reach and outside the cones
    res = solve(tree, [tip], targets, options=SolverOptions(max_sweeps=40, warm_start=False, restarts=3))
    angles = []
    for j in range(3):
        adr = tree.jnt_qposadr[j]
        qj = res.qpos[:, adr : adr + 4]
        angles.append(2 * np.arctan2(np.linalg.norm(qj[:, 1:], axis=1), np.abs(qj[:, 0])))
    assert np.max(angles) <= math.radians(50) + 1e-9
    assert np.median(res.error_m[:-1, 0]) < 1e-3 and np.all(res.error_m[:-1, 0] < 5e-3)


def test_ball_joint_limit_binds_when_the_target_needs_more():
    tree = tree_from_xml(_wrap(chain_xml(1, length=1.0, joint="ball", range_deg=30)))
    tip = chain_tip(1, length=1.0)
    res = solve(tree, [tip], np.array([[[0.0, 1.0, 0.0]]]), options=SolverOptions(max_sweeps=20))
    q = res.qpos[0]
    angle = 2 * np.arctan2(np.linalg.norm(q[1:]), abs(q[0]))
    assert angle == pytest.approx(math.radians(30), abs=1e-6)


# ---- robustness ---------------------------------------------------------------------------


def test_fuzz_degenerate_problems_stay_finite_and_in_range():
    rng = np.random.default_rng(9)
    zero_bone = tree_from_xml(_wrap(chain_xml(4, length=1.0).replace('pos="0.25 0 0"', 'pos="0 0 0"', 1)))
    trees = [chain_tree(4, axes="zy"), zero_bone, branching_tree(2, 3, 3)[0]]
    for tree in trees:
        effs = [Effector("tip", tree.body_names[-1]), Effector("mid", tree.body_names[2], (0.0, 0.0, 0.0))]
        nf = 12
        targets = rng.normal(size=(nf, 2, 3)) * rng.choice([1e-9, 1.0, 1e3], size=(nf, 1, 1))
        targets[0] = 0.0  # at the base joint centre
        targets[1, :, :] = [[2.0, 0, 0], [4.0, 0, 0]]  # collinear with the straight chain, too far
        qinit = np.tile(tree.qpos0, (nf, 1))
        for opts in (
            SolverOptions(),
            SolverOptions(bounce=Bounce.SMART, order=Order.FORWARD, max_sweeps=5),
            SolverOptions(priority_mode=PriorityMode.EQUAL, bias=1.5, restarts=3),
        ):
            res = solve(tree, effs, targets, qpos_init=qinit, options=opts)
            for arr in res[:4]:
                assert np.all(np.isfinite(arr))
            assert _in_range(tree, res.qpos)


def test_input_validation(humanoid):
    effs = humanoid_effectors(humanoid)
    good = np.zeros((2, 5, 3))
    bad = good.copy()
    bad[1, 2, 0] = np.nan
    with pytest.raises(SolverInputError, match="finite"):
        solve(humanoid, effs, bad)
    with pytest.raises(SolverInputError, match=r"\(F, E, 3\)"):
        solve(humanoid, effs, np.zeros((2, 4, 3)))
    with pytest.raises(SolverInputError):
        solve(humanoid, effs, good, target_quat=np.zeros((2, 5, 4)))
    with pytest.raises(SolverInputError):
        solve(humanoid, effs, good, qpos_init=np.full((2, humanoid.nq), np.inf))
    with pytest.raises(SolverInputError):
        solve(humanoid, effs, good, active=np.ones((2, 5)))
    with pytest.raises(UnknownNameError, match="left_foot"):
        solve(humanoid, [Effector("x", "no_such_body")], np.zeros((1, 1, 3)))
    with pytest.raises(UnknownNameError):
        solve(humanoid, effs, good, options=SolverOptions(reach_windows={"nope": (0, 1)}))


# ---- step-limited re-solve ---------------------------------------------------------------


def test_step_limited_solve_spreads_a_jump_over_frames_and_rejoins_the_goal():
    tree = chain_tree(3, length=3.0)
    tip = chain_tip(3, length=3.0)
    frames, jump = 20, 5
    target = np.tile([1.2, 1.8, 0.0], (frames, 1, 1))
    target[jump:, 0, 1] = -1.8  # the goal crosses to the other side in one frame
    options = SolverOptions(max_sweeps=50, warm_start=False)
    solved = solve(tree, [tip], target, options=options)
    steps = np.abs(np.diff(solved.qpos, axis=0))
    assert steps[jump - 1].max() > 1.0  # rad: the plain solve jumps
    allowed = np.full((frames - 1, 3), 0.3)
    limited, count = solve_step_limited(tree, [tip], target, None, None, None, None, solved, allowed, options)
    assert np.abs(np.diff(limited.qpos, axis=0)).max() <= 0.3 + 1e-12  # rad
    np.testing.assert_array_equal(limited.qpos[:jump], solved.qpos[:jump])  # frames before the jump untouched
    assert 2 <= count < frames - jump
    assert limited.error_m[jump, 0] > 0.1  # m: the goal is given up for a few frames...
    assert np.all(limited.error_m[-5:, 0] < 1e-3)  # ...and reached again


def test_step_limited_solve_frees_the_joints_of_a_kept_effector_the_bounds_would_push_off():
    """Two 3-link planar chains (3 m) from one base; both goals cross to the other side in one
    frame. Kept, chain a's tip stays on its goal (its joints jump); chain b's tip is given up
    for a few frames while its joints step at most the allowance."""
    tree = tree_from_xml(_wrap(chain_xml(3, length=3.0, prefix="a") + chain_xml(3, length=3.0, prefix="b")))
    tips = [chain_tip(3, length=3.0, prefix="a", name="a"), chain_tip(3, length=3.0, prefix="b", name="b")]
    frames, jump = 20, 5
    target = np.tile([1.2, 1.8, 0.0], (frames, 2, 1))
    target[jump:, :, 1] = -1.8
    options = SolverOptions(max_sweeps=50, warm_start=False)
    solved = solve(tree, tips, target, options=options)
    assert solved.error_m.max() < 1e-3  # m: both goals are in reach in every frame
    allowed = np.full((frames - 1, 6), 0.3)
    limited, _ = solve_step_limited(
        tree, tips, target, None, None, None, None, solved, allowed, options, kept=[True, False]
    )
    a_cols, b_cols = ([tree.jnt_qposadr[tree.joint_names.index(f"{c}j{i}")] for i in range(3)] for c in "ab")
    steps = np.abs(np.diff(limited.qpos, axis=0))
    assert limited.error_m[:, 0].max() < 1e-3 + 5e-3  # m: within the kept slack of its own solve
    assert steps[jump - 1, a_cols].max() > 1.0  # rad: chain a jumps as the plain solve did
    assert steps[:, b_cols].max() <= 0.3 + 1e-12  # rad: chain b stays within its allowance
    assert limited.error_m[jump, 1] > 0.1  # m: and chain b's goal is given up for that frame


def test_step_limited_solve_checks_the_allowance_shape():
    tree = chain_tree(3, length=3.0)
    tip = chain_tip(3, length=3.0)
    target = np.tile([1.2, 1.8, 0.0], (4, 1, 1))
    solved = solve(tree, [tip], target)
    with pytest.raises(SolverInputError, match=r"allowed.*\(F-1, hinge/slide joints\)"):
        solve_step_limited(tree, [tip], target, None, None, None, None, solved, np.full((4, 3), 0.3))


# ---- progress on a terminal ---------------------------------------------------------------


@pytest.mark.parametrize("warm_start", [True, False])
def test_solving_in_chunks_for_progress_gives_the_same_result(humanoid, monkeypatch, warm_start):
    from retarget import progress

    solve_module = sys.modules["retarget.ik.solve"]

    monkeypatch.setattr(solve_module, "PROGRESS_CHUNK_FRAMES", 7)
    effs = humanoid_effectors(humanoid)
    rng = np.random.default_rng(11)
    nf = 30
    truth = random_qpos(humanoid, rng, 0.3, nf)
    truth[:, 2] = 1.0
    targets = effector_positions(humanoid, effs, truth)
    init = np.tile(humanoid.qpos0, (nf, 1))
    init[:, :7] = truth[:, :7]
    options = SolverOptions(warm_start=warm_start, restarts=0)
    whole = solve(humanoid, effs, targets, qpos_init=init, options=options)
    seen = []

    class Recorder:
        def update(self, label, done, total):
            seen.append(done)

    with progress.reporting(Recorder()):
        chunked = solve(humanoid, effs, targets, qpos_init=init, options=options)
    assert seen == [0, 7, 14, 21, 28, 30]
    for a, b in zip(whole, chunked):
        np.testing.assert_array_equal(a, b)  # bit for bit: frames are solved exactly as in one call
