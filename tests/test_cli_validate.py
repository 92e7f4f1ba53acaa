"""`retarget validate` from the command line: progress on a terminal only, outputs checked first."""

from __future__ import annotations

import json

from retarget_cli.main import main
from test_cli_run import FakeTerminal, _progress_lines
from test_fuzz_inputs import cut_bvh

from retarget.resources import sample_path


def test_validate_progress_on_a_terminal_only(monkeypatch, capsys, tmp_path):
    clip = tmp_path / "walk600.bvh"
    clip.write_text(cut_bvh(sample_path().read_text(), 600))
    result = tmp_path / "walk.npz"
    assert main(["run", str(clip), "-o", str(result), "--json", "--no-reroot"]) == 0
    capsys.readouterr()

    assert main(["validate", str(result), "--no-rollout"]) in (0, 1)
    assert capsys.readouterr().err == ""  # not a terminal: quiet
    terminal = FakeTerminal()
    monkeypatch.setattr("sys.stderr", terminal)
    assert main(["validate", str(result), "--no-rollout", "--json"]) in (0, 1)
    assert terminal.buffer.getvalue() == ""  # --json: quiet
    assert json.loads(capsys.readouterr().out)["frames"] == 599
    assert main(["validate", str(result), "--no-rollout"]) in (0, 1)
    lines = _progress_lines(terminal.buffer.getvalue())
    assert lines[0] == "retarget validate: validating: kinematics: 0/599 frames (0%)"
    assert any(x.startswith("retarget validate: validating: dynamics: 599/599 frames (100%)") for x in lines)
    assert "verdict:" in capsys.readouterr().out
