"""RetargetResult validation and the NPZ round trip."""

from __future__ import annotations

import numpy as np
import pytest

from retarget.errors import InvariantError, ParseError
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
    with pytest.raises(InvariantError, match=r"body_pos: expected shape \(4, 3, 3\), got shape \(4, 2, 3\)"):
        RetargetResult(**{**good.__dict__, "body_pos": np.zeros((4, 2, 3))})


def test_nan_qpos_is_rejected():
    good = make_result()
    qpos = np.array(good.qpos)
    qpos[1, 2] = np.nan
    with pytest.raises(InvariantError, match="finite"):
        RetargetResult(**{**good.__dict__, "qpos": qpos})


def test_load_rejects_a_foreign_npz_listing_missing_keys(tmp_path):
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(ParseError, match=r"missing keys \['fps', 'qpos'"):
        load_npz(tmp_path / "other.npz")


def test_load_rejects_a_non_npz_file(tmp_path):
    (tmp_path / "x.npz").write_text("hello")
    with pytest.raises(ParseError, match="not a readable NPZ"):
        load_npz(tmp_path / "x.npz")


# --- NPZ files that are not a result: one ParseError naming the file and the key ----------------


def _saved_arrays(tmp_path, **changes):
    path = tmp_path / "good.npz"
    save_npz(path, make_result())
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    arrays.update(changes)
    out = tmp_path / "bad.npz"
    np.savez(out, **{k: v for k, v in arrays.items() if v is not None})
    return out, arrays


def _refusal(path) -> str:
    with pytest.raises(ParseError) as info:
        load_npz(path)
    assert str(info.value).startswith(f"{path}: ") and "\n" not in str(info.value)
    return info.value.reason


def test_nan_contacts_are_refused_not_read_as_planted(tmp_path):
    contacts = make_result().contacts.astype(float)
    contacts[2, 1] = np.nan  # bool(NaN) is True: it used to read as a planted foot
    path, _ = _saved_arrays(tmp_path, contacts=contacts)
    assert _refusal(path) == "key 'contacts': expected a 2-d array of booleans, got a 2-d float64 array of shape (4, 2)"


def test_strings_in_qpos_are_refused(tmp_path):
    path, arrays = _saved_arrays(tmp_path)
    path, _ = _saved_arrays(tmp_path, qpos=arrays["qpos"].astype(str))
    assert _refusal(path).startswith("key 'qpos': expected a 2-d array of numbers, got a 2-d <U")


def test_a_0d_array_is_refused(tmp_path):
    path, _ = _saved_arrays(tmp_path, body_pos=np.float64(1.0))
    assert _refusal(path) == "key 'body_pos': expected a 3-d array of numbers, got a 0-d float64 array of shape ()"


def test_a_shape_that_disagrees_with_the_others_names_the_key(tmp_path):
    path, arrays = _saved_arrays(tmp_path)
    path, _ = _saved_arrays(tmp_path, effector_targets=arrays["effector_targets"][:3])
    assert _refusal(path) == "key 'effector_targets': expected shape (4, 1, 3), got shape (3, 1, 3)"


@pytest.mark.parametrize("fps", [1e-300, 0.0, -30.0, np.nan, 1e12])
def test_an_absurd_fps_is_refused(tmp_path, fps):
    path, _ = _saved_arrays(tmp_path, fps=np.float64(fps))
    assert _refusal(path).startswith("key 'fps': ")


@pytest.mark.parametrize(
    "text, reason",
    [("{oops", "key 'info_json': not JSON"), ("[1]", "key 'info_json': expected a JSON object, got list")],
)
def test_bad_info_json_is_refused(tmp_path, text, reason):
    path, _ = _saved_arrays(tmp_path, info_json=np.array(text))
    assert _refusal(path).startswith(reason)


def test_an_object_array_is_refused_without_unpickling(tmp_path):
    path, _ = _saved_arrays(tmp_path, joint_names=np.array([object(), None], dtype=object))
    assert _refusal(path).startswith("key 'joint_names': cannot be loaded (Object arrays cannot be loaded")


def test_an_empty_file_a_cut_archive_and_a_renamed_npy_are_refused(tmp_path):
    good = tmp_path / "good.npz"
    save_npz(good, make_result())
    empty, cut, npy = tmp_path / "empty.npz", tmp_path / "cut.npz", tmp_path / "npy.npz"
    empty.write_bytes(b"")
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with open(npy, "wb") as handle:
        np.save(handle, np.zeros(3))
    assert _refusal(empty) == "empty file (0 bytes), expected an NPZ result"
    assert _refusal(cut).startswith("not a readable NPZ file (")
    assert _refusal(npy) == (
        "holds a single array (a 1-d float64 array of shape (3,)), not an NPZ archive of named "
        "arrays (a .npy file renamed .npz?)"
    )


def test_nan_com_margin_is_kept_as_flight(tmp_path):
    result = make_result()
    margin = np.array([0.01, np.nan, np.nan, 0.02])
    path = tmp_path / "m.npz"
    from dataclasses import replace

    save_npz(path, replace(result, com_margin=margin))
    np.testing.assert_array_equal(load_npz(path).com_margin, margin)
