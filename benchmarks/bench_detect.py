"""Support detection cost against reading the file: detection must cost far less than parse + FK.

Run:  python benchmarks/bench_detect.py [--frames 200000]

Uses the same hour-long BVH as bench_io.py (the MANN dog skeleton, real frames tiled with noise)
and prints parse, FK and detection times measured in this run, and detection as a fraction of
parse + FK (target < 20%).
"""

from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from common import peak_rss_growth  # noqa: E402
from common import write_big_bvh as make_big_bvh  # noqa: E402

from mkmquad_cli import find_limb_map, forward_kinematics, read_bvh  # noqa: E402
from mkmquad_cli.core.points import Points  # noqa: E402
from mkmquad_cli.detect.support import detect_support  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200_000)
    ap.add_argument("--profile", action="store_true", help="print where detection spends time")
    ap.add_argument("--rounds", type=int, default=5, help="rounds of parse, FK and detection")
    args = ap.parse_args()
    tmp = tempfile.TemporaryDirectory(prefix="mkmquad-bench-")
    big_copy = big = Path(tmp.name) / "big.bvh"
    make_big_bvh(big, args.frames)
    t0 = time.perf_counter()
    motion = read_bvh(big)
    t1 = time.perf_counter()
    pos = forward_kinematics(motion.skeleton, motion.values)
    t2 = time.perf_counter()
    pts = Points(motion.skeleton.names, pos, motion.fps, parents=motion.skeleton.parents,
                 source="big.bvh", format="bvh")
    t3 = time.perf_counter()
    lm = find_limb_map(pts)
    t4 = time.perf_counter()
    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        sup = detect_support(pts, lm)
        prof.disable()
        pstats.Stats(prof).sort_stats("cumulative").print_stats(15)
    # Rounds of parse, FK and detection in turn, the best of each: this machine's speed drifts
    # by tens of percent over a minute, so the peer is measured beside the detector each time.
    parse, fk, limbs = t1 - t0, t2 - t1, t4 - t3
    detect, ratios = float("inf"), []
    for _ in range(args.rounds):
        t_a = time.perf_counter()
        motion = read_bvh(big_copy)
        t_b = time.perf_counter()
        forward_kinematics(motion.skeleton, motion.values)
        t_c = time.perf_counter()
        sup = detect_support(pts, lm)
        t_d = time.perf_counter()
        parse, fk, detect = min(parse, t_b - t_a), min(fk, t_c - t_b), min(detect, t_d - t_c)
        ratios.append((t_d - t_c) / (t_c - t_a))
    # Peak RSS of one detection in a fresh process: the file read, FK and the limb map first
    # (their results stay), then the high-water mark is reset and detection runs once.
    mem = peak_rss_growth(f"""
from mkmquad_cli import find_limb_map, read_bvh
from mkmquad_cli.detect.support import detect_support
def warm():
    global pts, lm
    pts = read_bvh({str(big_copy)!r}).points()
    lm = find_limb_map(pts)
def run(): return detect_support(pts, lm)
""")
    hwm, before = mem["growth"], 0
    table = pts.positions.nbytes
    print(f"{args.frames} frames, {len(pts.names)} points")
    print(f"  parse            {parse:7.2f} s")
    print(f"  FK               {fk:7.2f} s")
    print(f"  limb mapping     {limbs:7.2f} s")
    print(f"  detect           {detect:7.2f} s  ({sum(len(v.stance) for v in sup.limbs.values())}"
          " supports)")
    print(f"  detection / (parse + FK) = {detect / (parse + fk):.1%} of the best times "
          f"(target < 20%); round by round {min(ratios):.1%}-{max(ratios):.1%}, "
          f"median {float(np.median(ratios)):.1%}")
    print(f"  peak RSS growth of detection: {(hwm - before) / 1e6:.0f} MB for a "
          f"{table / 1e6:.0f} MB position table -> {(hwm - before) / table:.2f}x (target <= 2)")
    print("SUMMARY " + json.dumps({"bench": "bench_detect", "frames": args.frames,
                                   "detect_over_parse_fk": round(detect / (parse + fk), 3),
                                   "rss_over_table": round((hwm - before) / table, 2)}))
    tmp.cleanup()


if __name__ == "__main__":
    main()
