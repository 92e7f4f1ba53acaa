"""The garbage collector in the `retarget` command's own process (retarget_cli/collector.py):
off while the command's modules are imported, then what the imports and the solver's warm-up
left frozen and the collector on again; untouched when another program calls `main`; frozen
imports in a batch worker."""

from __future__ import annotations

import gc
import json
import subprocess
import sys

from batch_clips import CMU_SAMPLE, collector_work, cut_bvh
from retarget_cli.main import main

from retarget.batch import ClipJob, WorkerPool

#: Runs `retarget_cli.main.entry` (what the console script runs) on the arguments after -c, and
#: prints the collector's state as the command reached each step.
PROBE = """
import gc, json, sys
from retarget_cli import collector, main
seen = []
def observed(step, done):
    def wrapper():
        before = gc.isenabled()
        done()
        seen.append({"step": step, "enabled_before": before, "enabled": gc.isenabled(),
                     "frozen": gc.get_freeze_count(), "unfrozen": len(gc.get_objects())})
    return wrapper
collector.imports_done = observed("imports", collector.imports_done)
collector.warmed_up = observed("warm-up", collector.warmed_up)
code = main.entry()
print(json.dumps({"code": code, "seen": seen, "enabled_at_end": gc.isenabled()}))
"""

#: Objects left unfrozen right after a freeze: those the probe's wrapper made since (its record
#: dict and list), far below the tens of thousands the imports leave.
FEW_OBJECTS = 100


def test_run_as_its_own_process_imports_without_collecting_then_freezes_imports_and_warm_up(tmp_path):
    clip = cut_bvh(CMU_SAMPLE, tmp_path / "clip.bvh", 30)
    argv = ["run", str(clip), "-o", str(tmp_path / "out.npz"), "--json"]
    done = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout.splitlines()[-1])
    assert report["code"] == 0 and (tmp_path / "out.npz").is_file()
    imports, warm_up = report["seen"]
    assert (imports["step"], warm_up["step"]) == ("imports", "warm-up")
    assert not imports["enabled_before"]  # the modules were imported with the collector off
    assert imports["enabled"] and warm_up["enabled"] and report["enabled_at_end"]
    assert imports["frozen"] > 0 and imports["unfrozen"] < FEW_OBJECTS
    assert warm_up["frozen"] > imports["frozen"] and warm_up["unfrozen"] < FEW_OBJECTS


def test_main_called_in_a_process_leaves_its_collector_alone(tmp_path, capsys):
    clip = cut_bvh(CMU_SAMPLE, tmp_path / "clip.bvh", 30)
    frozen = gc.get_freeze_count()
    assert main(["run", str(clip), "-o", str(tmp_path / "out.npz"), "--json"]) == 0
    capsys.readouterr()
    assert gc.isenabled() and gc.get_freeze_count() == frozen


def test_a_batch_worker_freezes_what_its_imports_left(tmp_path):
    job = ClipJob(name="c", source=str(tmp_path / "c.bvh"), outputs=(), out_dir=str(tmp_path), staging=str(tmp_path))
    records: list[dict] = []
    WorkerPool(1, collector_work).run([job], lambda job, record: records.append(record))
    assert len(records) == 1 and records[0]["gc_enabled"] and records[0]["frozen"] > 0
