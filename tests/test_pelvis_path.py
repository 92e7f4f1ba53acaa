"""The geometry of the smooth pelvis path (`retarget.pelvis_path`)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from retarget.effectors import FootSole
from retarget.pelvis_path import (
    DROP_WINDOW_S,
    PATH_SMOOTHING_S,
    covering_smooth,
    half_window,
    needed_drop,
    nlerp,
    pelvis_drop,
    smooth_offsets,
    smooth_quats,
    sole_edge,
)

#: Largest |second derivative| of a unit step smoothed by a Gaussian of standard deviation 1:
#: max |phi'(u)| = exp(-1/2) / sqrt(2 pi) at u = +-1.
GAUSS_STEP_ACC = np.exp(-0.5) / np.sqrt(2 * np.pi)


def test_needed_drop_brings_the_hip_exactly_to_reach():
    # A leg reaching 0.8 m, its hip 0.9 m above and 0.3 m in front of the ankle: lowered by
    # d the hip is sqrt(0.3^2 + (0.9 - d)^2) away, 0.8 m for d = 0.9 - sqrt(0.8^2 - 0.3^2).
    hips = np.array([[[0.3, 0.0, 1.0]]])
    ankles = np.array([[[0.0, 0.0, 0.1]]])
    drop = needed_drop(hips, ankles, np.array([0.8]))
    assert drop[0] == pytest.approx(0.9 - np.sqrt(0.55), abs=1e-12)
    assert np.linalg.norm(hips[0, 0] - [0, 0, drop[0]] - ankles[0, 0]) == pytest.approx(0.8, abs=1e-12)


def test_needed_drop_is_zero_within_reach_free_or_below_and_the_largest_over_legs():
    hips = np.array(
        [
            [[0.0, 0.1, 0.9], [0.0, -0.1, 0.9]],  # left 0.5 m above its ankle, reach 0.8: 0
            [[0.0, 0.1, 0.9], [0.0, -0.1, 0.9]],  # both free (NaN): 0
            [[0.0, 0.1, 0.9], [0.0, -0.1, 0.9]],  # left 0.85 m up (0.05), right 0.9 m (0.1)
            [[0.0, 0.1, 0.0], [0.0, -0.1, 0.0]],  # hips 0.9 m below their ankles: 0
            [[1.0, 0.1, 0.9], [0.0, -0.1, 0.9]],  # left 1 m ahead, beyond reach: down to the ankle (0.9)
        ]
    )
    ankles = np.array(
        [
            [[0.0, 0.1, 0.4], [np.nan] * 3],
            [[np.nan] * 3, [np.nan] * 3],
            [[0.0, 0.1, 0.05], [0.0, -0.1, 0.0]],
            [[0.0, 0.1, 0.9], [0.0, -0.1, 0.9]],
            [[0.0, 0.1, 0.0], [np.nan] * 3],
        ]
    )
    drop = needed_drop(hips, ankles, np.array([0.8, 0.8]))
    np.testing.assert_allclose(drop, [0.0, 0.0, 0.1, 0.0, 0.9], atol=1e-12)


def test_covering_smooth_of_a_spike_keeps_its_height_and_spreads_over_twice_the_window():
    # Every frame's value is a mean of maxima over windows that contain it: the spike keeps its
    # height; the maxima reach `half` frames away and the Gaussian `half` more.
    values = np.zeros(121)
    values[60] = 0.05
    out = covering_smooth(values, 15)
    assert out[60] == pytest.approx(0.05, abs=1e-15)
    assert np.flatnonzero(out > 0).tolist() == list(range(30, 91))
    assert np.all(np.diff(out[30:61]) >= 0) and np.all(np.diff(out[60:91]) <= 0)


def test_covering_smooth_of_a_step_accelerates_no_more_than_a_gaussian_step():
    # A 10 cm step comes out as a Gaussian's integral of standard deviation half / 3 frames:
    # its second difference stays under 0.242 D / sigma^2 (cut off at 3 sigma, 1% more).
    half, depth = 30, 0.10
    values = np.r_[np.zeros(200), np.full(200, depth)]
    out = covering_smooth(values, half)
    sigma = half / 3.0
    assert np.abs(np.diff(out, 2)).max() <= 1.01 * GAUSS_STEP_ACC * depth / sigma**2
    assert np.abs(np.diff(out, 2)).max() >= 0.9 * GAUSS_STEP_ACC * depth / sigma**2


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.0, 0.2), min_size=1, max_size=80), st.integers(0, 25))
def test_covering_smooth_is_never_below_its_input_nor_above_its_peak(values, half):
    values = np.array(values)
    out = covering_smooth(values, half)
    assert out.shape == values.shape
    assert np.all(out >= values - 1e-12)
    assert np.all(out <= values.max() + 1e-12)


@pytest.mark.parametrize("fps", [30.0, 120.0])
def test_pelvis_drop_window_is_in_seconds(fps):
    # A single frame 0.04 m beyond reach: the drop lasts 4 DROP_WINDOW_S whatever the frame rate.
    frames = int(3 * fps)
    hips = np.tile([[0.0, 0.0, 0.84]], (frames, 1, 1))
    ankles = np.full((frames, 1, 3), np.nan)
    ankles[frames // 2, 0] = 0.0
    drop = pelvis_drop(hips, ankles, np.array([0.8]), fps)
    assert drop.max() == pytest.approx(0.04, abs=1e-12)
    assert np.count_nonzero(drop) / fps == pytest.approx(4 * DROP_WINDOW_S, abs=1.5 / fps)
    assert half_window(DROP_WINDOW_S, fps) == round(DROP_WINDOW_S * fps)


def test_smooth_offsets_keeps_the_goal_and_a_steady_offset_and_removes_scatter():
    fps, frames = 120.0, 600
    t = np.arange(frames) / fps
    goal = np.stack([t, np.zeros(frames), 0.9 + 0.03 * np.sin(2 * np.pi * 1.0 * t)], axis=1)  # a 1 Hz bob
    steady = goal + [0.0, 0.0, -0.04]
    np.testing.assert_allclose(smooth_offsets(steady, goal, fps), steady, atol=1e-12)
    # A 5 mm scatter flipping sign every frame (the solver's compromises) is gone: at the
    # Nyquist frequency a Gaussian of sigma frames passes exp(-pi^2 sigma^2 / 2) (< 1e-40 here);
    # scipy cuts the kernel at 4 sigma, which leaves about 2e-5 of it (0.1 um).
    jitter = goal + np.where(np.arange(frames) % 2 == 0, 0.005, -0.005)[:, None] * [0.0, 0.0, 1.0]
    assert np.abs(smooth_offsets(jitter, goal, fps) - goal)[20:-20].max() < 0.005 * 1e-4
    assert np.exp(-(np.pi**2) * (PATH_SMOOTHING_S * fps) ** 2 / 2) < 1e-40


def test_smooth_quats_ignores_the_sign_of_a_quaternion():
    q = Rotation.from_euler("z", 0.3).as_quat(scalar_first=True)
    signs = np.where(np.arange(50) % 3 == 0, -1.0, 1.0)[:, None]
    out = smooth_quats(signs * q, 60.0)
    np.testing.assert_allclose(np.abs(out @ q), 1.0, atol=1e-12)


def test_nlerp_halfway_between_two_turns_is_the_middle_turn():
    a = Rotation.from_euler("z", 0.0).as_quat(scalar_first=True)[None]
    b = -Rotation.from_euler("z", 0.8).as_quat(scalar_first=True)[None]  # the other sign: same turn
    mid = nlerp(a, b, np.array([0.5]))
    angle = Rotation.from_quat(mid, scalar_first=True).as_euler("xyz")[0, 2]
    assert angle == pytest.approx(0.4, abs=1e-12)
    np.testing.assert_allclose(nlerp(a, b, np.array([0.0])), a, atol=1e-12)


def test_sole_edge_of_a_box_and_of_two_capsules():
    # A box sole 0.2 m long, 0.08 m wide, its bottom 0.05 m below the body: front corners at x = 0.1.
    corners = np.array([[x, y, z] for x in (-0.1, 0.1) for y in (-0.04, 0.04) for z in (-0.05, 0.0)])
    box = FootSole(corners, np.zeros(len(corners)))
    rest = np.array([1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(sole_edge(box, rest, 1.0), [[0.1, -0.04, -0.05], [0.1, 0.04, -0.05]])
    np.testing.assert_allclose(sole_edge(box, rest, -1.0), [[-0.1, -0.04, -0.05], [-0.1, 0.04, -0.05]])
    # Two capsules side by side (end spheres of radius 0.02 at z = -0.03): the edge is under the
    # front spheres, on their surface (z = -0.05).
    centres = np.array([[x, y, -0.03] for x in (-0.08, 0.12) for y in (-0.03, 0.03)])
    capsules = FootSole(centres, np.full(4, 0.02))
    np.testing.assert_allclose(sole_edge(capsules, rest, 1.0), [[0.12, -0.03, -0.05], [0.12, 0.03, -0.05]])
