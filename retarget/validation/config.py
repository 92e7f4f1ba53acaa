"""Thresholds and settings of `retarget validate`, and their TOML form.

The defaults below are the ones documented in `skeletons/validation.toml`; a test keeps the two
equal. A config file may set any subset of the keys; unknown sections or keys are an error that
lists the valid ones.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from ..errors import ParseError, ValidationError


def _check_positive(owner: object, names: tuple[str, ...], allow_zero: bool = False) -> None:
    for name in names:
        value = getattr(owner, name)
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        ok = ok and (value >= 0 if allow_zero else value > 0)
        if not ok:
            kind = "a number >= 0" if allow_zero else "a number > 0"
            raise ValidationError(f"{type(owner).__name__}.{name}", kind, repr(value))


def _check_fraction(owner: object, names: tuple[str, ...]) -> None:
    for name in names:
        value = getattr(owner, name)
        if not (isinstance(value, (int, float)) and 0.0 <= value <= 1.0):
            raise ValidationError(f"{type(owner).__name__}.{name}", "a fraction in [0, 1]", repr(value))


@dataclass(frozen=True)
class KinematicThresholds:
    """Limits on what a pose sequence may do, geometrically (see validation.toml)."""

    penetration_depth_m: float = 0.005
    max_penetration_m: float = 0.03
    max_penetrating_fraction: float = 0.05
    self_penetration_m: float = 0.01
    max_self_penetrating_fraction: float = 0.05
    float_height_m: float = 0.03
    max_floating_fraction: float = 0.1
    max_skate_mean_cm_s: float = 1.0
    max_skate_p95_cm_s: float = 30.0
    max_drag_fraction: float = 0.005
    max_contact_skid_p95_cm: float = 2.0
    joint_limit_tolerance_rad: float = 0.02
    max_body_speed_m_s: float = 15.0
    max_joint_speed_rad_s: float = 40.0

    def __post_init__(self) -> None:
        _check_positive(self, ("penetration_depth_m", "max_penetration_m", "self_penetration_m",
                               "float_height_m", "max_skate_mean_cm_s", "max_skate_p95_cm_s", "max_contact_skid_p95_cm",
                               "max_body_speed_m_s", "max_joint_speed_rad_s"))
        _check_positive(self, ("joint_limit_tolerance_rad",), allow_zero=True)
        _check_fraction(self, ("max_penetrating_fraction", "max_self_penetrating_fraction",
                               "max_floating_fraction", "max_drag_fraction"))


@dataclass(frozen=True)
class DynamicThresholds:
    """Differentiator settings, contact model of the support fit, and residual limits."""

    smoothing_window_s: float = 0.15
    smoothing_polyorder: int = 3
    friction: float = 0.8
    cone_edges: int = 4
    support_height_m: float = 0.03
    touch_height_m: float = 0.01
    max_residual_force_median: float = 0.05
    max_residual_force_p95: float = 0.3
    max_residual_torque_median: float = 0.05
    max_residual_torque_p95: float = 0.3
    max_torque_over_fraction: float = 0.05

    def __post_init__(self) -> None:
        _check_positive(self, ("smoothing_window_s", "friction", "support_height_m",
                               "max_residual_force_median", "max_residual_force_p95",
                               "max_residual_torque_median", "max_residual_torque_p95"))
        _check_positive(self, ("touch_height_m",), allow_zero=True)
        _check_fraction(self, ("max_torque_over_fraction",))
        for name, low in (("smoothing_polyorder", 1), ("cone_edges", 3)):
            value = getattr(self, name)
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= low):
                raise ValidationError(f"DynamicThresholds.{name}", f"an integer >= {low}", repr(value))


@dataclass(frozen=True)
class RolloutSettings:
    """The physics rollout that tracks the reference with the model's actuators."""

    enabled: bool = True
    max_height_deviation_m: float = 0.25
    max_horizontal_deviation_m: float = 0.5
    min_tracked_s: float = 2.0
    feedforward: bool = True
    motor_saturation_rad: float = 0.05
    motor_damping_ratio: float = 1.0
    chunk_s: float = 1.0

    def __post_init__(self) -> None:
        _check_positive(self, ("max_height_deviation_m", "max_horizontal_deviation_m",
                               "motor_saturation_rad", "motor_damping_ratio", "chunk_s"))
        _check_positive(self, ("min_tracked_s",), allow_zero=True)
        for name in ("enabled", "feedforward"):
            if not isinstance(getattr(self, name), bool):
                raise ValidationError(f"RolloutSettings.{name}", "true or false", repr(getattr(self, name)))


@dataclass(frozen=True)
class ValidationConfig:
    """All settings of a validation: one section per family of checks."""

    kinematic: KinematicThresholds = field(default_factory=KinematicThresholds)
    dynamic: DynamicThresholds = field(default_factory=DynamicThresholds)
    rollout: RolloutSettings = field(default_factory=RolloutSettings)

    def without_rollout(self) -> "ValidationConfig":
        return replace(self, rollout=replace(self.rollout, enabled=False))


_SECTIONS = {"kinematic": KinematicThresholds, "dynamic": DynamicThresholds, "rollout": RolloutSettings}


def config_from_dict(table: dict, source: str = "<dict>") -> ValidationConfig:
    """Build a config from a TOML-like dict; missing keys keep their defaults."""
    unknown = sorted(set(table) - set(_SECTIONS))
    if unknown:
        raise ParseError(source, f"unknown section(s) {unknown}; valid: {sorted(_SECTIONS)}")
    parts = {}
    for section, cls in _SECTIONS.items():
        values = table.get(section, {})
        if not isinstance(values, dict):
            raise ParseError(source, f"[{section}] must be a table, got {type(values).__name__}")
        valid = {f.name: f for f in fields(cls)}
        bad = sorted(set(values) - set(valid))
        if bad:
            raise ParseError(source, f"unknown key(s) {bad} in [{section}]; valid: {sorted(valid)}")
        coerced = {}
        for key, value in values.items():
            default = getattr(cls(), key)
            if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)  # TOML `1` for a float setting is fine
            coerced[key] = value
        parts[section] = cls(**coerced)
    return ValidationConfig(**parts)


def default_config_path() -> Path:
    from ..resources import skeleton_path

    return skeleton_path("validation.toml")


def load_config(path: str | Path | None = None) -> ValidationConfig:
    """Read a validation config TOML (default: the bundled `validation.toml`)."""
    path = Path(path) if path is not None else default_config_path()
    if not path.is_file():
        raise ParseError(path, "no such validation config file")
    try:
        table = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParseError(path, f"not valid TOML ({exc})") from None
    return config_from_dict(table, str(path))
