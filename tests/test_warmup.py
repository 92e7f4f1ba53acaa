"""retarget.warmup: the solver compiles (or loads) before timed work, and says so when it compiles."""

from __future__ import annotations

import io
import time

import pytest
from test_fuzz_inputs import cut_bvh

import retarget.warmup as warmup
from retarget.ik import ccd, fk, kernel, limits, polish
from retarget.resources import sample_path


def _signatures() -> dict[str, int]:
    """Compiled specialisations of every kernel entry point called from Python."""
    return {
        f"{m.__name__}.{name}": len(obj.signatures)
        for m in (kernel, ccd, fk, limits, polish)
        for name, obj in vars(m).items()
        if hasattr(obj, "signatures")
    }


@pytest.fixture(scope="module")
def clip(tmp_path_factory):
    path = tmp_path_factory.mktemp("warm") / "clip.bvh"
    path.write_text(cut_bvh(sample_path().read_text(), 30))
    return path


def test_a_run_and_a_cleanup_compile_nothing_after_the_warm_up(clip, tmp_path):
    from retarget.cleanup import cleanup_file
    from retarget.pipeline import RunOptions, retarget_clip

    warmup.warm_up_solver(None)
    before = _signatures()
    assert before["retarget.ik.kernel.solve_frames"] >= 1 and before["retarget.ik.kernel.limit_steps"] >= 1
    retarget_clip(clip, RunOptions(balance=True))
    cleanup_file(clip, tmp_path / "clean.bvh")
    assert _signatures() == before  # no new specialisation: nothing compiled inside the timed work


@pytest.mark.parametrize("cached", [True, False])
def test_the_compile_line_is_printed_only_when_compiling(monkeypatch, cached):
    monkeypatch.setattr(warmup, "kernels_cached", lambda: cached)
    stream = io.StringIO()
    assert warmup.warm_up_solver(stream, prog="retarget run") is (not cached)
    expected = (
        "" if cached else "retarget run: compiling the CCD solver (first run on this machine only, about 40 s)...\n"
    )
    assert stream.getvalue() == expected


def test_time_spent_before_the_solve_is_not_in_the_solved_figure(clip):
    from retarget.pipeline import retarget_clip

    pause_s = 0.6
    started = time.perf_counter()
    out = retarget_clip(clip, before_solve=lambda: time.sleep(pause_s))
    total = time.perf_counter() - started
    assert out.summary.time_s <= total - pause_s + 1e-3  # rounded to ms in the summary


def test_the_cli_warms_up_once_the_inputs_are_read_and_not_for_a_bad_clip(monkeypatch, tmp_path, capsys, clip):
    import retarget_cli.run_cmd as run_cmd
    from retarget_cli.main import main

    calls = []
    monkeypatch.setattr(run_cmd, "warm_up_solver", lambda stream: calls.append(stream))
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT\n")
    assert main(["run", str(bad), "-o", str(tmp_path / "a.npz")]) == 2
    assert calls == []  # a bad input fails at once, before a 40 s compile
    assert main(["run", str(clip), "-o", str(tmp_path / "b.npz"), "--json"]) == 0
    assert len(calls) == 1
    capsys.readouterr()
