"""Physical plausibility of a retargeted motion on its MuJoCo model (`retarget validate`).

Kinematic checks (penetration, floating, skate, limits, speeds), dynamic checks (the root's
"hand of god" residual after contact support, joint torques against actuator limits), a physics
rollout in which a whole-body QP controller tracks the motion under the actuators' torque limits
(`tracker.py`), and a pass/fail verdict from `skeletons/validation.toml`.
"""

from .config import (DynamicThresholds, KinematicThresholds, RolloutSettings, ValidationConfig,
                     config_from_dict, load_config)
from .inputs import load_result_file, resolve_target, validate_result
from .pipeline import validate
from .report import ValidationReport, per_frame_metrics, to_json
from .verdict import Check

__all__ = [
    "Check", "DynamicThresholds", "KinematicThresholds", "RolloutSettings", "ValidationConfig",
    "ValidationReport", "config_from_dict", "load_config", "load_result_file", "per_frame_metrics",
    "resolve_target",
    "to_json", "validate", "validate_result",
]
