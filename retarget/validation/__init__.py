"""Physical plausibility of a retargeted motion on its MuJoCo model (`retarget validate`).

Kinematic checks (penetration, floating, skate, limits, speeds), dynamic checks (the root's
"hand of god" residual after contact support, joint torques against actuator limits), a physics
rollout in which a whole-body QP controller tracks the motion under the actuators' torque limits
(`tracker.py`), and a pass/fail verdict from `skeletons/validation.toml`.
"""

from importlib import import_module

#: Exported name -> submodule, imported on first use (PEP 562): `retarget run` imports
#: `validation.foot_geometry` alone, and the rollout stack (scipy.signal, the QP tracker) costs
#: about a second of start-up that a run without --validate never needs.
_EXPORTS = {
    "DynamicThresholds": ".config",
    "KinematicThresholds": ".config",
    "RolloutSettings": ".config",
    "ValidationConfig": ".config",
    "config_from_dict": ".config",
    "load_config": ".config",
    "load_result_file": ".inputs",
    "resolve_target": ".inputs",
    "validate_result": ".inputs",
    "validate": ".pipeline",
    "ValidationReport": ".report",
    "per_frame_metrics": ".report",
    "to_json": ".report",
    "Check": ".verdict",
    "Verdict": ".verdict",
}


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(_EXPORTS[name], __name__), name)
    globals()[name] = value
    return value


__all__ = [
    "Check",
    "DynamicThresholds",
    "KinematicThresholds",
    "RolloutSettings",
    "ValidationConfig",
    "ValidationReport",
    "config_from_dict",
    "load_config",
    "load_result_file",
    "per_frame_metrics",
    "resolve_target",
    "to_json",
    "validate",
    "validate_result",
    "Verdict",
]
