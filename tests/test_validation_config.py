"""validation.toml and ValidationConfig."""

from __future__ import annotations

import pytest

from retarget.errors import InvariantError, ParseError
from retarget.validation import KinematicThresholds, ValidationConfig, config_from_dict, load_config
from retarget.validation.config import default_config_path


def test_bundled_file_documents_exactly_the_code_defaults():
    assert load_config() == ValidationConfig()
    text = default_config_path().read_text()
    for section in ("kinematic", "dynamic", "rollout"):
        for key in getattr(ValidationConfig(), section).__dataclass_fields__:
            assert f"\n{key} = " in text, f"{section}.{key} is not documented in validation.toml"


def test_partial_file_overrides_only_its_keys(tmp_path):
    path = tmp_path / "strict.toml"
    path.write_text("[kinematic]\nmax_penetration_m = 0.01\n[rollout]\nenabled = false\n")
    config = load_config(path)
    assert config.kinematic.max_penetration_m == 0.01
    assert config.kinematic.float_height_m == KinematicThresholds().float_height_m
    assert config.rollout.enabled is False


def test_integer_for_a_float_setting_is_accepted():
    assert config_from_dict({"kinematic": {"max_body_speed_m_s": 20}}).kinematic.max_body_speed_m_s == 20.0


@pytest.mark.parametrize(
    "table, words",
    [
        ({"kinematics": {}}, "unknown section"),
        ({"kinematic": {"max_depth": 1.0}}, "valid: ["),
        ({"rollout": 3}, "must be a table"),
    ],
)
def test_unknown_names_list_the_valid_ones(table, words):
    with pytest.raises(ParseError, match=words.replace("[", r"\[")):
        config_from_dict(table)


@pytest.mark.parametrize(
    "table",
    [
        {"kinematic": {"max_penetration_m": -1.0}},
        {"kinematic": {"max_floating_fraction": 1.5}},
        {"dynamic": {"cone_edges": 2}},
        {"rollout": {"enabled": "yes"}},
        {"rollout": {"control_every": 0}},
        {"rollout": {"control_every": 1.5}},
    ],
)
def test_bad_values_are_rejected(table):
    with pytest.raises(InvariantError):
        config_from_dict(table)


def test_missing_or_broken_files(tmp_path):
    with pytest.raises(ParseError, match="no such"):
        load_config(tmp_path / "absent.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text("[kinematic\n")
    with pytest.raises(ParseError, match="not valid TOML"):
        load_config(broken)


def test_without_rollout():
    assert ValidationConfig().without_rollout().rollout.enabled is False
