"""classify against detect on the hour-long file: stride analysis must cost at most 2x detection
(issue 20), and be linear in the number of strides.

Run:  python benchmarks/bench_classify.py [--frames 216000] [--rounds 3]

The same hour-long BVH as bench_detect.py (the MANN dog tiled: 216,000 frames = 1 h at 60 fps).
Rounds alternate detection and classification (strides, parameters, gaits, bouts, automata,
speed and spatial parameters from the positions); the best of each is compared, CPU time.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from common import write_big_bvh  # noqa: E402

from mkmquad_cli import find_limb_map, read_bvh  # noqa: E402
from mkmquad_cli.core.source import Source  # noqa: E402
from mkmquad_cli.pipelines.classify import classify_detection  # noqa: E402
from mkmquad_cli.pipelines.detect import run_detect  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=216_000)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="mkmquad-bench-") as tmp:
        big = Path(tmp) / "big.bvh"
        write_big_bvh(big, args.frames)
        motion = read_bvh(big)
    src = Source(points=motion.points(), motion=motion)
    lm = find_limb_map(src.points)
    det_t = cls_t = float("inf")
    for _ in range(args.rounds):
        t0 = time.process_time()
        det = run_detect(src, lm)
        t1 = time.process_time()
        ga = classify_detection(det)
        t2 = time.process_time()
        det_t, cls_t = min(det_t, t1 - t0), min(cls_t, t2 - t1)
    print(f"{args.frames} frames, {len(ga.strides)} strides, {len(ga.bouts)} bouts")
    print(f"  detect    {det_t:6.2f} s CPU")
    print(f"  classify  {cls_t:6.2f} s CPU  ({1e3 * cls_t / max(len(ga.strides), 1):.2f} ms per stride)")
    print(f"  classify / detect = {cls_t / det_t:.2f} (target <= 2)")
    print("SUMMARY " + json.dumps({"frames": args.frames, "rounds": args.rounds,
                                   "strides": len(ga.strides),
                                   "detect_cpu_s": round(det_t, 2),
                                   "classify_cpu_s": round(cls_t, 2),
                                   "classify_over_detect": round(cls_t / det_t, 2),
                                   "target": 2.0}))


if __name__ == "__main__":
    main()
