"""The offline jobs on a Dask cluster (a LocalCluster over loopback): the same shards as the
local pool, failed and lost tasks retried, a resumed run skipping finished shards."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import cloudpickle
import numpy as np
import pytest

from lgrhp_offline.datagen import main as datagen_main
from lgrhp_offline.executors import DaskExecutor

cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers do not import the tests


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=40) as local:
        yield local.scheduler_address


def test_a_tiny_datagen_gives_the_same_shards_on_dask_and_on_the_local_pool(tmp_path, cluster):
    args = ["--cs1", "2", "--cs2", "0", "--max-cycles", "1"]  # one ground-truth cycle per terrain: the test is about the engines
    assert datagen_main([*args, "--workers", "1", "--out", str(tmp_path / "local")]) == 0
    assert datagen_main([*args, "--scheduler", cluster, "--out", str(tmp_path / "dask")]) == 0
    local = sorted((tmp_path / "local" / "CS1").glob("shard_*.npz"))
    dask = sorted((tmp_path / "dask" / "CS1").glob("shard_*.npz"))
    assert [p.name for p in local] == [p.name for p in dask] == ["shard_00000.npz", "shard_00001.npz"]
    for a, b in zip(local, dask):
        da, db = np.load(a), np.load(b)
        assert da.files == db.files
        for key in da.files:
            if key != "solve_time_s":  # a timing
                np.testing.assert_array_equal(da[key], db[key], err_msg=key)
    # resumed on the cluster: the finished shards are not recomputed
    mtime = dask[0].stat().st_mtime_ns
    assert datagen_main([*args, "--scheduler", cluster, "--out", str(tmp_path / "dask")]) == 0
    assert dask[0].stat().st_mtime_ns == mtime


def _fails_once(task: tuple) -> int:
    marker, value = Path(task[0]), task[1]
    if not marker.exists():
        marker.write_text("failed once")
        raise RuntimeError("a transient failure")
    return value * 2


def _kills_its_worker_once(task: tuple) -> int:
    marker, value = Path(task[0]), task[1]
    if not marker.exists():
        marker.write_text("lost once")
        os._exit(1)  # the worker process dies mid-task
    return value * 3


def test_a_failed_task_and_a_lost_worker_are_retried(tmp_path, cluster):
    failed = DaskExecutor(cluster).map_unordered(_fails_once, [(str(tmp_path / "f"), 5)])
    assert list(failed) == [10]
    lost = DaskExecutor(cluster).map_unordered(_kills_its_worker_once, [(str(tmp_path / "k"), 5), (str(tmp_path / "k2"), 1)])
    assert sorted(lost) == [3, 15]


def test_an_unreachable_scheduler_is_a_clear_error_and_loses_no_shard(tmp_path):
    (tmp_path / "CS1").mkdir(parents=True)
    from lgrhp_offline.datagen import SAMPLE_SHAPES, write_shard

    shard = tmp_path / "CS1" / "shard_00000.npz"
    write_shard(shard, {k: np.zeros((1, *shape)) for k, shape in SAMPLE_SHAPES.items()})  # a finished one
    with pytest.raises(RuntimeError, match="no Dask scheduler answers at tcp://127.0.0.1:9"):
        datagen_main(["--cs1", "2", "--cs2", "0", "--max-cycles", "2", "--scheduler", "tcp://127.0.0.1:9",
                      "--out", str(tmp_path)])
    assert shard.exists()  # the finished shard is kept
