"""Batch throughput: files per second for 1, 2 and all cores on a folder of synthetic clips,
and the scaling efficiency (rate with n workers / (n × rate with one)).

Run:  python benchmarks/bench_batch.py [--files 60] [--rounds 3]

Worker counts run in alternated rounds (1, 2, … cores, then again): a drift of the machine hits
each alike; each run starts its own Dask LocalCluster (timed apart, workers warmed), and the
rates are of the best run of each count (min / median / spread printed).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from common import summary  # noqa: E402

from mkmquad_cli.core.vocabulary import GAIT_NAMES  # noqa: E402
from mkmquad_cli.gait.synth import SynthSpec, write_synth  # noqa: E402
from mkmquad_cli.pipelines.batch import BatchOptions, expand, run_batch  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", type=int, default=60)
    ap.add_argument("--do", default="classify")
    ap.add_argument("--rounds", type=int, default=3)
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

    counts = sorted({1, 2, cores})
    runs = {n: [] for n in counts}  # seconds of each run_batch
    starts = {n: [] for n in counts}
    for r in range(args.rounds):
        for n in counts:  # alternated: 1, 2, … then again
            t0 = time.perf_counter()
            with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                              dashboard_address=None, host="127.0.0.1") as cluster, \
                    Client(cluster) as client:
                client.run(lambda: __import__("mkmquad_cli.pipelines.classify"))  # workers warm
                starts[n].append(time.perf_counter() - t0)
                out = tmp / f"run{r}_{n}" / "r.parquet"
                t1 = time.perf_counter()
                run_batch(files, BatchOptions(task=args.do), out,
                          scheduler=cluster.scheduler_address)
                runs[n].append(time.perf_counter() - t1)
    rates = {n: len(files) / min(v) for n, v in runs.items()}
    print(f"{len(files)} synthetic clips (120 fps, 20 strides), --do {args.do}, Dask LocalCluster "
          f"(processes, one thread each); {args.rounds} alternated rounds; cluster start and "
          "worker imports timed apart")
    for n, r in rates.items():
        v = np.array(runs[n])
        eff = r / (n * rates[1])
        print(f"  {n} worker(s): {r:6.2f} files/s (best run {v.min():.1f} s, median "
              f"{np.median(v):.1f} s, ±{(v.max() - v.min()) / np.median(v):.0%})   scaling "
              f"efficiency {eff:.0%}   (cluster start {min(starts[n]):.1f} s)")
    summary("bench_batch", files=len(files), rounds=args.rounds,
            files_per_s={str(n): round(r, 2) for n, r in rates.items()},
            efficiency={str(n): round(r / (n * rates[1]), 2) for n, r in rates.items()})
    shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
