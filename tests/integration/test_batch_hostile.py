"""Issue 18, points 3 and 11: a file that crashes (SIGSEGV) or hangs its worker is retried once,
then recorded in the errors table, and the batch goes on; on Dask too; a Dask batch without a
worker says what it waits for."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time

import pandas as pd
import pytest
from testdata import DOG_SAMPLE, REPO, shared_file

import mkmquad_cli.pipelines.batch as batch
import mkmquad_cli.pipelines.batch_run as batch_run
from mkmquad_cli.pipelines.batch import BatchOptions, expand, run_batch

JONES = ("horse_dlc/20210201 JONES WALK_12_1612185743461DLC_resnet101_Main_Model_Full"
         "ResNov1shuffle1_1030000.h5")


class KilledWorker(Exception):
    """What the Dask scheduler raises when a task killed the workers it ran on (this one raised
    by the task itself, as an in-process cluster cannot lose a worker process)."""


@pytest.fixture
def hostile(tmp_path, monkeypatch):
    """Three files: one crashes its process, one hangs it, one is fine; attempts are counted."""
    folder = tmp_path / "in"
    folder.mkdir()
    for name in ("crash.bvh", "good.bvh", "hang.bvh"):
        shutil.copy(DOG_SAMPLE, folder / name)
    tries = tmp_path / "tries"
    tries.mkdir()
    real = batch.process_file

    def process_file(path, options, outdir):
        name = os.path.basename(path)
        with open(tries / f"{name}.{time.monotonic_ns()}", "w"):
            pass
        if name == "crash.bvh":
            os.kill(os.getpid(), signal.SIGSEGV)
        if name == "hang.bvh":
            time.sleep(120)
        if name == "killed.bvh":
            raise KilledWorker("attempted to run task mkmquad-0-killed.bvh on 2 workers")
        return real(path, options, outdir)

    monkeypatch.setattr(batch, "process_file", process_file)
    return folder, tries


def attempts(tries, name):
    return len(list(tries.glob(f"{name}.*")))


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_crash_and_hang_cost_only_their_file(hostile, tmp_path, workers):
    folder, tries = hostile
    out = tmp_path / f"out{workers}.csv"
    t0 = time.monotonic()
    s = run_batch(expand([str(folder)]), BatchOptions(task="detect"), out, workers=workers,
                  file_timeout=20)
    assert time.monotonic() - t0 < 90
    assert (s.files, s.ok, s.failed) == (3, 1, 2)
    errors = pd.read_csv(tmp_path / f"out{workers}_errors.csv").set_index("file")
    crash = errors.loc[str(folder / "crash.bvh")]
    assert crash["error"] == "WorkerDied"
    assert crash["message"] == "worker died reading this file (SIGSEGV), twice"
    assert errors.loc[str(folder / "hang.bvh"), "message"] == "timed out after 20 s, twice"
    assert attempts(tries, "crash.bvh") == 2 and attempts(tries, "hang.bvh") == 2
    rows = pd.read_csv(out)
    assert set(rows["file"]) == {str(folder / "good.bvh")} and len(rows) > 10
    # started again: everything is done, the crash is not retried
    again = run_batch(expand([str(folder)]), BatchOptions(task="detect"), out, workers=workers)
    assert again.skipped == 3 and attempts(tries, "crash.bvh") == 2


@pytest.mark.slow
def test_corrupted_jones_h5_no_longer_kills_the_process(tmp_path):
    """Byte 81616 of the JONES walk .h5 XOR 0xA6 made PyTables segfault (rc 139): read with
    h5py now, it is read, in a process of its own so that a crash would show as a signal."""
    raw = bytearray(shared_file(JONES).read_bytes())
    raw[81616] ^= 0xA6
    bad = tmp_path / "jonesDLC_bad.h5"
    bad.write_bytes(raw)
    res = subprocess.run([sys.executable, "-m", "mkmquad_cli", "info", str(bad), "--json"],
                         capture_output=True, text=True, cwd=REPO, timeout=120,
                         env=dict(os.environ, PYTHONPATH=str(REPO)))
    assert res.returncode in (0, 1), (res.returncode, res.stderr)
    assert res.returncode == 0 and '"frames": 128' in res.stdout.replace(" ", "").replace(
        '"frames":128', '"frames": 128')


@pytest.mark.slow
def test_dask_without_workers_warns_then_runs_and_records_killed_workers(hostile, tmp_path,
                                                                         monkeypatch):
    from dask.distributed import LocalCluster

    folder, _ = hostile
    (folder / "crash.bvh").unlink()
    (folder / "hang.bvh").rename(folder / "killed.bvh")
    monkeypatch.setattr(batch_run, "DASK_WARN_AFTER_S", 1.0)
    real = batch_run.isolated_task

    def isolated_task(task, path, args, file_timeout, warm):  # a worker lost for another reason
        if path.endswith("killed.bvh"):
            raise KilledWorker("attempted to run task mkmquad-0-killed.bvh on 2 workers")
        return real(task, path, args, file_timeout, warm)

    monkeypatch.setattr(batch_run, "isolated_task", isolated_task)
    warnings: list[str] = []
    with LocalCluster(n_workers=0, processes=False, dashboard_address=None,
                      protocol="tcp") as cluster:
        result: dict = {}

        def go():
            result["s"] = run_batch(expand([str(folder)]), BatchOptions(task="detect"),
                                    tmp_path / "d.csv", scheduler=cluster.scheduler_address,
                                    warn=warnings.append)

        t = threading.Thread(target=go)
        t.start()
        deadline = time.monotonic() + 30
        while not warnings and time.monotonic() < deadline:
            time.sleep(0.2)
        assert warnings and "no Dask worker is connected to the scheduler at" in warnings[0]
        assert "2 remaining file(s)" in warnings[0]
        cluster.scale(1)
        t.join(120)
    s = result["s"]
    assert (s.files, s.ok, s.failed) == (2, 1, 1)
    errors = pd.read_csv(tmp_path / "d_errors.csv")
    assert errors["message"][0].startswith("worker died reading this file (KilledWorker")


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_dask_retries_a_crash_or_a_hang_exactly_once_and_keeps_its_workers(hostile, tmp_path,
                                                                           workers):
    """On Dask each file runs in a process forked from its worker: a SIGSEGV or a file past
    --file-timeout costs that process, is tried exactly once more (whatever the scheduler's
    allowed-failures, set here to 5), then recorded; the workers stay the same ones."""
    import dask
    from dask.distributed import Client, LocalCluster

    from mkmquad_cli.gait.synth import SynthSpec, write_synth

    folder, tries = hostile
    write_synth(SynthSpec(gait="trot", fps=30, strides=3), folder / "good.bvh")  # a quick one
    with dask.config.set({"distributed.scheduler.allowed-failures": 5}), \
            LocalCluster(n_workers=workers, threads_per_worker=1, processes=False,
                         dashboard_address=None, protocol="tcp") as cluster, \
            Client(cluster.scheduler_address) as client:
        before = set(client.scheduler_info()["workers"])
        t0 = time.monotonic()
        s = run_batch(expand([str(folder)]), BatchOptions(task="detect"), tmp_path / "d.csv",
                      scheduler=cluster.scheduler_address, file_timeout=6)
        took = time.monotonic() - t0
        after = set(client.scheduler_info()["workers"])
    assert before == after and len(after) == workers  # no worker died or was restarted
    assert (s.files, s.ok, s.failed) == (3, 1, 2)
    assert took < 100  # the hang cost its two deadlines, not its 120 s sleep
    errors = pd.read_csv(tmp_path / "d_errors.csv").set_index("file")
    crash = errors.loc[str(folder / "crash.bvh")]
    assert (crash["error"], crash["message"]) == (
        "WorkerDied", "worker died reading this file (SIGSEGV), twice")
    hang = errors.loc[str(folder / "hang.bvh")]
    assert (hang["error"], hang["message"]) == ("Timeout", "timed out after 6 s, twice")
    assert attempts(tries, "crash.bvh") == 2 and attempts(tries, "hang.bvh") == 2
    assert attempts(tries, "good.bvh") == 1
    rows = pd.read_csv(tmp_path / "d.csv")
    assert set(rows["file"]) == {str(folder / "good.bvh")} and len(rows) > 10
