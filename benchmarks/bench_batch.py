"""Batch throughput: files per second for 1, 2 and all cores on a folder of synthetic clips,
and the scaling efficiency (rate with n workers / (n × rate with one)).

Run:  python benchmarks/bench_batch.py [--files 60]
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mkmquad_cli.core.vocabulary import GAIT_NAMES  # noqa: E402
from mkmquad_cli.gait.synth import SynthSpec, write_synth  # noqa: E402
from mkmquad_cli.pipelines.batch import BatchOptions, expand, run_batch  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", type=int, default=60)
    ap.add_argument("--do", default="classify")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="mkmquad-batch-"))
    clips = tmp / "clips"
    clips.mkdir()
    for i in range(args.files):
        write_synth(SynthSpec(gait=GAIT_NAMES[i % len(GAIT_NAMES)], fps=120, strides=20, seed=i),
                    clips / f"{i:03d}.bvh")
    files = expand([str(clips / "*.bvh")])
    cores = os.cpu_count() or 1
    from dask.distributed import Client, LocalCluster

    rates, starts = {}, {}
    for n in sorted({1, 2, cores}):
        t0 = time.perf_counter()
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                          dashboard_address=None, host="127.0.0.1") as cluster, \
                Client(cluster) as client:
            client.run(lambda: __import__("mkmquad_cli.pipelines.classify"))  # workers warm
            starts[n] = time.perf_counter() - t0
            out = tmp / f"run{n}" / "r.parquet"
            t1 = time.perf_counter()
            run_batch(files, BatchOptions(task=args.do), out, scheduler=cluster.scheduler_address)
            rates[n] = len(files) / (time.perf_counter() - t1)
    print(f"{len(files)} synthetic clips (120 fps, 20 strides), --do {args.do}, Dask LocalCluster "
          "(processes, one thread each); cluster start and worker imports timed apart")
    for n, r in rates.items():
        eff = r / (n * rates[1])
        print(f"  {n} worker(s): {r:6.2f} files/s   scaling efficiency {eff:.0%}   "
              f"(cluster start {starts[n]:.1f} s)")
    shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
