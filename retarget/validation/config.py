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

from ..errors import InvariantError, ParseError


def _check_positive(owner: object, names: tuple[str, ...], allow_zero: bool = False) -> None:
    for name in names:
        value = getattr(owner, name)
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        ok = ok and (value >= 0 if allow_zero else value > 0)
        if not ok:
            kind = "a number >= 0" if allow_zero else "a number > 0"
            raise InvariantError(f"{type(owner).__name__}.{name}", kind, repr(value))


def _check_fraction(owner: object, names: tuple[str, ...]) -> None:
    for name in names:
        value = getattr(owner, name)
        if not (isinstance(value, (int, float)) and 0.0 <= value <= 1.0):
            raise InvariantError(f"{type(owner).__name__}.{name}", "a fraction in [0, 1]", repr(value))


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
        _check_positive(
            self,
            (
                "penetration_depth_m",
                "max_penetration_m",
                "self_penetration_m",
                "float_height_m",
                "max_skate_mean_cm_s",
                "max_skate_p95_cm_s",
                "max_contact_skid_p95_cm",
                "max_body_speed_m_s",
                "max_joint_speed_rad_s",
            ),
        )
        _check_positive(self, ("joint_limit_tolerance_rad",), allow_zero=True)
        _check_fraction(
            self,
            ("max_penetrating_fraction", "max_self_penetrating_fraction", "max_floating_fraction", "max_drag_fraction"),
        )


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
        _check_positive(
            self,
            (
                "smoothing_window_s",
                "friction",
                "support_height_m",
                "max_residual_force_median",
                "max_residual_force_p95",
                "max_residual_torque_median",
                "max_residual_torque_p95",
            ),
        )
        _check_positive(self, ("touch_height_m",), allow_zero=True)
        _check_fraction(self, ("max_torque_over_fraction",))
        for name, low in (("smoothing_polyorder", 1), ("cone_edges", 3)):
            value = getattr(self, name)
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= low):
                raise InvariantError(f"DynamicThresholds.{name}", f"an integer >= {low}", repr(value))


@dataclass(frozen=True)
class RolloutSettings:
    """The physics rollout: a whole-body QP tracker following the reference (see tracker.py),
    its gains and weights, the fall detector and the thresholds of the verdict."""

    enabled: bool = True
    assist: bool = False
    control_every: int = 1
    joint_frequency_hz: float = 4.0
    root_frequency_hz: float = 2.0
    foot_frequency_hz: float = 4.0
    damping_ratio: float = 1.0
    root_weight: float = 1.0
    com_weight: float = 0.0
    com_frequency_hz: float = 1.0
    foot_weight: float = 1.0
    contact_weight: float = 10.0
    lift_height_m: float = 0.01
    contact_damping_hz: float = 5.0
    force_weight: float = 1e-3
    assist_weight: float = 1.0
    max_height_deviation_m: float = 0.25
    max_horizontal_deviation_m: float = 0.5
    max_frame_root_error_m: float = 0.1
    max_frame_effector_error_m: float = 0.15
    min_tracked_fraction: float = 0.95
    max_joint_error_mean_rad: float = 0.1
    max_root_error_mean_m: float = 0.1
    max_effector_error_mean_m: float = 0.1
    max_assist_force_median: float = 0.05
    max_assist_force_peak: float = 0.3
    max_assist_torque_median: float = 0.05
    max_assist_torque_peak: float = 0.3
    assist_report_fraction: float = 0.05
    max_saturated_fraction: float = 0.05

    def __post_init__(self) -> None:
        _check_positive(
            self,
            (
                "joint_frequency_hz",
                "root_frequency_hz",
                "foot_frequency_hz",
                "damping_ratio",
                "root_weight",
                "com_frequency_hz",
                "foot_weight",
                "contact_weight",
                "lift_height_m",
                "force_weight",
                "assist_weight",
                "max_height_deviation_m",
                "max_horizontal_deviation_m",
                "max_frame_root_error_m",
                "max_frame_effector_error_m",
                "max_joint_error_mean_rad",
                "max_root_error_mean_m",
                "max_effector_error_mean_m",
            ),
        )
        _check_positive(
            self,
            (
                "contact_damping_hz",
                "com_weight",
                "max_assist_force_median",
                "max_assist_force_peak",
                "max_assist_torque_median",
                "max_assist_torque_peak",
                "assist_report_fraction",
            ),
            allow_zero=True,
        )
        _check_fraction(self, ("min_tracked_fraction", "max_saturated_fraction"))
        every = self.control_every
        if not (isinstance(every, int) and not isinstance(every, bool) and every >= 1):
            raise InvariantError("RolloutSettings.control_every", "an integer >= 1", repr(every))
        for name in ("enabled", "assist"):
            if not isinstance(getattr(self, name), bool):
                raise InvariantError(f"RolloutSettings.{name}", "true or false", repr(getattr(self, name)))


@dataclass(frozen=True)
class ValidationConfig:
    """All settings of a validation: one section per family of checks."""

    kinematic: KinematicThresholds = field(default_factory=KinematicThresholds)
    dynamic: DynamicThresholds = field(default_factory=DynamicThresholds)
    rollout: RolloutSettings = field(default_factory=RolloutSettings)

    def without_rollout(self) -> ValidationConfig:
        return replace(self, rollout=replace(self.rollout, enabled=False))

    def with_assist(self, assist: bool = True) -> ValidationConfig:
        return replace(self, rollout=replace(self.rollout, assist=assist))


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
