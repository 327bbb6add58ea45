"""Video propagation throughput (frames/s) on the full-resolution Bob walk video, single core,
with every other frame's confident samples hidden (the accuracy figures are in the tests);
the peer, measured in the same run, is decoding the same video to grey frames and nothing else.

Run:  OMP_NUM_THREADS=1 python benchmarks/bench_track.py [--rounds 3]   (needs the shared data)

Decoding and propagation run in alternated rounds (decode, propagate, decode, propagate, …;
`common.alternate`: min / median / spread of CPU and wall); the ratio is of the wall minima
(the decoder's pace is what a user waits for) and of the CPU minima.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import cv2  # noqa: E402
from common import alternate, stat_line, summary  # noqa: E402

from mkmquad_cli import TrackOptions, find_limb_map, load  # noqa: E402
from mkmquad_cli.detect.track import fill_from_video  # noqa: E402

DATA = Path(os.environ.get("MKMQUAD_TEST_DATA", ROOT.parent / "shared" / "data"))
BOB = DATA / "horse_dlc" / "20210201 Bob walk_28_1612213393134"


def decode(video: Path) -> int:
    """The peer: the same video decoded to grey frames, nothing else."""
    cap = cv2.VideoCapture(str(video))
    decoded = 0
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        decoded += 1
    cap.release()
    return decoded


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    h5 = Path(str(BOB) + "DLC_resnet101_Main_Model_FullResNov1shuffle1_1030000.h5")
    video = Path(str(BOB) + ".avi")
    if not h5.exists():
        sys.exit(f"test data not found under {DATA} (set MKMQUAD_TEST_DATA)")
    pts = load(h5, TrackOptions(min_likelihood=0.9)).points
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        withers = find_limb_map(pts).limbs["LF"].length
    known = np.isfinite(pts.positions).all(axis=2)
    pos = pts.positions.copy()
    pos[1:-1:2][known[1:-1:2]] = np.nan  # every other frame hidden: one-frame gaps everywhere
    hidden = replace(pts, positions=pos)
    last = {}
    t = alternate({"decode to grey (peer)": lambda: last.update(decoded=decode(video)),
                   "propagate (decoding included)": lambda: last.update(
                       report=fill_from_video(video, hidden, withers)[1])}, args.rounds)
    report, decoded = last["report"], last["decoded"]
    peer, prop = t["decode to grey (peer)"], t["propagate (decoding included)"]
    print(f"{pts.n_frames} frames of 2208x1242 video ({decoded} decoded), {len(pts.names)} "
          f"points, {report.filled} samples filled ({report.by_flow} by flow); {args.rounds} "
          "alternated rounds, min / median s")
    for name, v in t.items():
        print(stat_line(name, v, pts.n_frames, "frames/s"))
    wall = peer["wall_min"] / prop["wall_min"]
    cpu = peer["cpu_min"] / prop["cpu_min"]
    print(f"  propagation runs at {wall:.2f}x the decoder's pace (wall), {cpu:.2f}x by CPU; "
          f"{report.filled / prop['cpu_min']:.0f} samples per CPU second (single thread); the "
          "only real video at hand has 46 frames")
    summary("bench_track", frames=pts.n_frames, rounds=args.rounds,
            pace_of_decoder_wall=round(wall, 2), pace_of_decoder_cpu=round(cpu, 2),
            propagate_frames_per_cpu_s=round(pts.n_frames / prop["cpu_min"], 1))


if __name__ == "__main__":
    main()
