"""Video propagation throughput (frames/s) on the full-resolution Bob walk video, single core,
with every other frame's confident samples hidden (the accuracy figures are in the tests);
the peer, measured in the same run, is decoding the same video to grey frames and nothing else.

Run:  OMP_NUM_THREADS=1 python benchmarks/bench_track.py   (needs the shared test data)
"""

from __future__ import annotations

import os
import sys
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import cv2  # noqa: E402

from mkmquad_cli import TrackOptions, find_limb_map, load  # noqa: E402
from mkmquad_cli.detect.track import fill_from_video  # noqa: E402

DATA = Path(os.environ.get("MKMQUAD_TEST_DATA", ROOT.parent / "shared" / "data"))
BOB = DATA / "horse_dlc" / "20210201 Bob walk_28_1612213393134"


def main() -> None:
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
    t0 = time.perf_counter()
    cap = cv2.VideoCapture(str(video))
    decoded = 0
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        decoded += 1
    cap.release()
    decode_fps = decoded / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    _, report = fill_from_video(video, replace(pts, positions=pos), withers)
    dt = time.perf_counter() - t0
    print(f"{pts.n_frames} frames of 2208x1242 video, {len(pts.names)} points, "
          f"{report.filled} samples filled ({report.by_flow} by flow)")
    print(f"  propagation: {pts.n_frames / dt:.1f} frames/s, {report.filled / dt:.0f} samples/s "
          "(single thread, decoding included)")
    print(f"  decoding alone: {decode_fps:.1f} frames/s -> propagation runs at "
          f"{pts.n_frames / dt / decode_fps:.2f}x the decoder's pace")


if __name__ == "__main__":
    main()
