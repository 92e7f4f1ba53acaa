"""`--scheduler`: the same work on a Dask cluster gives the same results as a local run."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from batch_clips import CMU_SAMPLE, copy, cut_bvh, npz_qpos

from retarget.batch import BatchOptions, run_batch
from retarget.errors import RetargetError

VOLATILE = ("time_s", "frames_per_s")


def stable(records) -> list[dict]:
    return [{k: (sorted(v) if k == "outputs" else v) for k, v in r.items() if k not in VOLATILE} for r in records]


def test_local_cluster_equals_local_run(tmp_path):
    distributed = pytest.importorskip("distributed")
    lib = tmp_path / "lib"
    copy("mixamo_free_lf.bvh", lib / "mixamo" / "free.bvh")
    cut_bvh(CMU_SAMPLE, lib / "cmu" / "walk120.bvh", 120)
    copy("chain_no_endsite.bvh", lib / "chain.bvh")
    local = run_batch([lib], BatchOptions(out_dir=tmp_path / "local", workers=0))
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cluster:
        remote = run_batch([lib], BatchOptions(out_dir=tmp_path / "dask", scheduler=cluster.scheduler_address))
    assert stable(remote.records) == stable(local.records)
    assert [r["status"] for r in remote.records] == ["error", "ok", "ok"] and remote.exit_code == 2
    for name in ("mixamo/free", "cmu/walk120"):
        np.testing.assert_array_equal(
            npz_qpos(tmp_path / "dask" / f"{name}.npz"), npz_qpos(tmp_path / "local" / f"{name}.npz")
        )
    assert not list((tmp_path / "dask").glob(".retarget-partial*"))


def test_missing_dask_names_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    copy("cmu_rest_1frame.bvh", tmp_path / "lib" / "rest.bvh")
    with pytest.raises(RetargetError, match=r"pip install retarget\[distributed\]"):
        run_batch([tmp_path / "lib"], BatchOptions(out_dir=tmp_path / "out", scheduler="tcp://127.0.0.1:8786"))
