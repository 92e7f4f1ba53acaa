"""MCAP in and out: Foxglove-ready output (`write_result_mcap`), FrameTransforms input (`load_mcap`).

The reader lives in `retarget.io.mcap_read`, the writer in `retarget.io.mcap_write`, Foxglove
message building in `retarget.io.foxglove`; this module is the import point.
"""

from __future__ import annotations

from .mcap_read import FRAME_STEP_TOLERANCE, McapClip, load_mcap
from .mcap_write import (
    INFO_TOPIC,
    METRICS_TOPIC,
    SKELETON_TOPIC,
    SOURCE_FRAME_PREFIX,
    SOURCE_TF_TOPIC,
    TF_TOPIC,
    McapEncoding,
    McapMotionWriter,
    write_result_mcap,
)

__all__ = [
    "FRAME_STEP_TOLERANCE",
    "INFO_TOPIC",
    "METRICS_TOPIC",
    "SKELETON_TOPIC",
    "SOURCE_FRAME_PREFIX",
    "SOURCE_TF_TOPIC",
    "TF_TOPIC",
    "McapClip",
    "McapEncoding",
    "McapMotionWriter",
    "load_mcap",
    "write_result_mcap",
]
