"""`--plot`: the figure, with the rollout panels when the rollout ran."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from validation_cases import FPS, load, planted, standing

from retarget.validation import ValidationConfig, validate
from retarget.validation.plot import plot_report


def _png_size(path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


def test_rollout_adds_reference_against_simulation_panels(tmp_path):
    pytest.importorskip("matplotlib")
    model = load("humanoid")
    qpos = standing(model, 60)
    qpos[30:, 2] += 0.2  # raised and held: off track, shaded in the root-height panel
    with_roll = validate(model, qpos, FPS, planted(60), ValidationConfig())
    without = validate(model, qpos, FPS, planted(60), ValidationConfig().without_rollout())
    a = plot_report(with_roll, tmp_path / "a.png")
    b = plot_report(without, tmp_path / "b.png")
    # 8 panels at 100 dpi (19 in tall) against the 4 of the pose checks (10 in)
    assert _png_size(a) == (1100, 1900)
    assert _png_size(b) == (1100, 1000)
    assert np.any(~with_roll.rollout.on_track)
