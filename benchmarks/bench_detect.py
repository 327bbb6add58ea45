"""Support detection cost against reading the file: detection must cost far less than parse + FK.

Run:  python benchmarks/bench_detect.py [--frames 200000]

Uses the same hour-long BVH as bench_io.py (the MANN dog skeleton, real frames tiled with noise)
and prints parse, FK and detection times measured in this run, and detection as a fraction of
parse + FK (target < 20%).
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_io import make_big_bvh  # noqa: E402

from mkmquad_cli import find_limb_map, forward_kinematics, read_bvh  # noqa: E402
from mkmquad_cli.points import Points  # noqa: E402
from mkmquad_cli.support import detect_support  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200_000)
    ap.add_argument("--profile", action="store_true", help="print where detection spends time")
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
    detect = float("inf")
    for _ in range(1 if args.profile else 3):  # best of three: this machine is noisy
        t_a = time.perf_counter()
        sup = detect_support(pts, lm)
        detect = min(detect, time.perf_counter() - t_a)
    if args.profile:
        prof.disable()
        pstats.Stats(prof).sort_stats("cumulative").print_stats(15)
    parse, fk, limbs = t1 - t0, t2 - t1, t4 - t3
    # parse and FK again, best of three as well
    for _ in range(2):
        t_a = time.perf_counter()
        motion = read_bvh(big_copy)
        t_b = time.perf_counter()
        forward_kinematics(motion.skeleton, motion.values)
        t_c = time.perf_counter()
        parse, fk = min(parse, t_b - t_a), min(fk, t_c - t_b)
    print(f"{args.frames} frames, {len(pts.names)} points")
    print(f"  parse            {parse:7.2f} s")
    print(f"  FK               {fk:7.2f} s")
    print(f"  limb mapping     {limbs:7.2f} s")
    print(f"  detect           {detect:7.2f} s  ({sum(len(v.stance) for v in sup.limbs.values())}"
          " supports)")
    print(f"  detection / (parse + FK) = {detect / (parse + fk):.1%}  (target < 20%)")
    tmp.cleanup()


if __name__ == "__main__":
    main()
