"""RetargetResult validation and the NPZ round trip."""

from __future__ import annotations

import numpy as np
import pytest

from retarget.errors import ParseError, ValidationError
from retarget.result import RetargetResult, Support, load_npz, save_npz


def make_result(frames: int = 4, seed: int = 0, with_source: bool = True) -> RetargetResult:
    rng = np.random.default_rng(seed)
    quat = rng.normal(size=(frames, 3, 4))
    quat /= np.linalg.norm(quat, axis=-1, keepdims=True)
    return RetargetResult(
        fps=30.0,
        qpos=rng.normal(size=(frames, 9)),
        joint_names=("root", "hinge_a", "hinge_b"),
        body_names=("world", "pelvis", "thigh"),
        body_parents=[-1, 0, 1],
        body_pos=rng.normal(size=(frames, 3, 3)),
        body_quat=quat,
        contacts=rng.random((frames, 2)) > 0.5,
        support=np.full(frames, int(Support.LEFT)),
        effector_names=("left_foot",),
        effector_error=rng.random((frames, 1)) * 1e-3,
        effector_targets=rng.normal(size=(frames, 1, 3)),
        target_model="/models/x.xml",
        target_sha256="ab" * 32,
        source_path="clip.bvh",
        joint_map="cmu",
        source_names=("Hips", "LeftUpLeg") if with_source else (),
        source_parents=[-1, 0] if with_source else None,
        source_pos=rng.normal(size=(frames, 2, 3)) if with_source else None,
        info={"options": {"scale": 1.0}},
    )


@pytest.mark.parametrize("with_source", [True, False])
def test_npz_round_trip_is_exact(tmp_path, with_source):
    result = make_result(with_source=with_source)
    save_npz(tmp_path / "out.npz", result)
    back = load_npz(tmp_path / "out.npz")
    for name in ("qpos", "body_pos", "body_quat", "contacts", "support", "effector_error", "effector_targets"):
        np.testing.assert_array_equal(getattr(back, name), getattr(result, name), err_msg=name)
    assert back.body_names == result.body_names and back.joint_names == result.joint_names
    assert back.fps == 30.0 and back.target_sha256 == result.target_sha256 and back.info == result.info
    assert (back.source_pos is None) == (not with_source)
    assert [p.name for p in tmp_path.iterdir()] == ["out.npz"]  # no temporary file left behind


def test_arrays_are_read_only():
    result = make_result()
    with pytest.raises(ValueError):
        result.qpos[0, 0] = 1.0


def test_shape_mismatch_is_rejected_with_expected_and_actual():
    good = make_result()
    with pytest.raises(ValidationError, match=r"body_pos: expected shape \(4, 3, 3\), got shape \(4, 2, 3\)"):
        RetargetResult(**{**good.__dict__, "body_pos": np.zeros((4, 2, 3))})


def test_nan_qpos_is_rejected():
    good = make_result()
    qpos = np.array(good.qpos)
    qpos[1, 2] = np.nan
    with pytest.raises(ValidationError, match="finite"):
        RetargetResult(**{**good.__dict__, "qpos": qpos})


def test_load_rejects_a_foreign_npz_listing_missing_keys(tmp_path):
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(ParseError, match=r"missing keys \['fps', 'qpos'"):
        load_npz(tmp_path / "other.npz")


def test_load_rejects_a_non_npz_file(tmp_path):
    (tmp_path / "x.npz").write_text("hello")
    with pytest.raises(ParseError, match="not a readable NPZ"):
        load_npz(tmp_path / "x.npz")
