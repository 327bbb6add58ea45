"""Encode, S4D write/read and reconstruction speed, against parsing the source BVH, in
alternated rounds; the peak memory of encode.

Run:  python benchmarks/bench_encode.py [--frames 200000] [--rounds 3]

Builds the same hour-long dog file as bench_io.py (the MANN dog skeleton, real frames tiled with
a little noise; 200,000 frames ≈ 55 min at 60 fps), then times, round after round (A B C … A B
C …, min / median / spread of CPU and wall, `common.alternate`):
  * parse (read_bvh) and FK of the BVH — the peer every figure is divided by;
  * encode (after detect: the normalized encoding), S4D write, S4D read;
  * reconstruction on the original skeleton: the posture alone (every joint's position, with
    the rotations that positions need: what a runtime or a retarget uses), the same on two
    threads, and with the BVH Euler channels (every joint's rotation turned into angles);
  * a retarget onto a horse-proportioned synth body (feet planted), on a long synthetic trot
    (the tiled dog jumps back every 548 frames, so its feet are not planted across the seams);
checks the round trip on the long file (max joint error / body size), and measures encode's
memory against the position table: the peak RSS growth in a fresh process (VmHWM, with glibc's
mmap threshold fixed so that memory freed before is not silently reused) and the tracemalloc
peak; the output arrays alone are printed beside them (the target is <= 2x the table).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import tracemalloc
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from common import SAMPLE, alternate, peak_rss_growth, stat_line, summary  # noqa: E402
from common import write_big_bvh as make_big_bvh  # noqa: E402

from mkmquad_cli.core.kinematics import forward_kinematics  # noqa: E402
from mkmquad_cli.core.source import Source  # noqa: E402
from mkmquad_cli.detect.limb_map import find_limb_map  # noqa: E402
from mkmquad_cli.encode.reconstruct import reconstruct  # noqa: E402
from mkmquad_cli.encode.retarget import retarget  # noqa: E402
from mkmquad_cli.encode.targets import original_target, skeleton_target  # noqa: E402
from mkmquad_cli.gait.synth import SynthSpec, synthesize  # noqa: E402
from mkmquad_cli.io.bvh import read_bvh  # noqa: E402
from mkmquad_cli.io.s4d import read_s4d, write_s4d  # noqa: E402
from mkmquad_cli.pipelines.detect import run_detect  # noqa: E402
from mkmquad_cli.pipelines.encode import encode_source  # noqa: E402

_MEMORY = """
from pathlib import Path
from mkmquad_cli import find_limb_map, read_bvh
from mkmquad_cli.core.source import Source
from mkmquad_cli.pipelines.detect import run_detect
from mkmquad_cli.pipelines.encode import encode_source
def warm():
    global src, det
    motion = read_bvh({path!r})
    src = Source(points=motion.points(units="cm"), motion=motion)
    det = run_detect(src, find_limb_map(src.points))
    small = read_bvh({sample!r})
    small = Source(points=small.points(units="cm"), motion=small)
    encode_source(small, run_detect(small, find_limb_map(small.points)))
def run(): return encode_source(src, det)
"""


def memory(bvh: Path, src: Source, det) -> dict:
    """Encode's peak memory: RSS growth in a fresh process and the tracemalloc peak here."""
    import os

    os.environ["MALLOC_MMAP_THRESHOLD_"] = str(1 << 17)  # large arrays mmap'd, freed to the OS
    try:
        rss = peak_rss_growth(_MEMORY.format(path=str(bvh), sample=str(SAMPLE)))
    finally:
        del os.environ["MALLOC_MMAP_THRESHOLD_"]
    tracemalloc.start()
    try:
        nm = encode_source(src, det)
        traced = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return {"rss": rss["growth"], "traced": traced,
            "output": sum(a.nbytes for a in nm.arrays.values())}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=200_000)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        bvh = Path(tmp) / "long.bvh"
        make_big_bvh(bvh, args.frames)
        motion = read_bvh(bvh)
        pts = motion.points(units="cm")
        src = Source(points=pts, motion=motion)
        det = run_detect(src, find_limb_map(pts))
        nm = encode_source(src, det)
        s4d = Path(tmp) / "long.s4d"
        write_s4d(nm, s4d)
        back = read_s4d(s4d)
        target = original_target(back)
        # Retargeting needs a motion whose feet are really planted (the tiled file jumps back
        # every 548 frames): a long synthetic dog trot, onto a horse-proportioned body.
        trot, _ = synthesize(SynthSpec(gait="trot", posture="digitigrade", fps=60.0,
                                       leg_length_m=0.45, units="cm",
                                       strides=max(1, args.frames // 30)))
        trot_src = Source(points=trot.points(units="cm"), motion=trot)
        trot_nm = encode_source(trot_src, run_detect(trot_src, find_limb_map(trot_src.points)))
        horse, _ = synthesize(SynthSpec(gait="walk", posture="unguligrade", leg_length_m=1.5,
                                        strides=1))
        horse_target = skeleton_target(horse, find_limb_map(horse.points()))
        last = {}
        contenders = {
            "parse BVH (peer)": lambda: read_bvh(bvh),
            "FK": lambda: forward_kinematics(motion.skeleton, motion.values),
            "encode (after detect)": lambda: encode_source(src, det),
            "write S4D": lambda: write_s4d(nm, s4d),
            "read S4D": lambda: read_s4d(s4d),
            "reconstruct: posture only": lambda: reconstruct(back, target, channels=False),
            "reconstruct: posture, 2 threads": lambda: reconstruct(back, target, channels=False,
                                                                   threads=2),
            "reconstruct: + BVH channels": lambda: last.update(rec=reconstruct(back, target)),
            "retarget onto a horse": lambda: last.update(
                ret=retarget(trot_nm, horse_target, "unguligrade")),
        }
        t = alternate(contenders, args.rounds)
        rec, ret = last["rec"], last["ret"]
        err = float(np.abs(rec.positions - pts.positions).max() / nm.body_size)
        mem = memory(bvh, src, det)
        stance = int((trot_nm.support == 1).sum())
        size_bvh, size_s4d = bvh.stat().st_size, s4d.stat().st_size

    base = t["parse BVH (peer)"]["cpu_min"]
    print(f"{args.frames} frames, {len(motion.skeleton)} points (BVH {size_bvh / 1e6:.0f} MB, "
          f"S4D {size_s4d / 1e6:.0f} MB); {args.rounds} alternated rounds, min / median s")
    for name, v in t.items():
        print(stat_line(name, v) + f"   {v['cpu_min'] / base:5.2f}x parse")
    read = t["read S4D"]["cpu_min"]
    print(f"  parsing the BVH is {base / read:.0f}x slower than reading the S4D; round trip max "
          f"error {err:.1e} body sizes")
    table = pts.positions.nbytes
    print(f"  encode's memory for a {table / 1e6:.0f} MB position table: peak RSS growth "
          f"{mem['rss'] / 1e6:.0f} MB = {mem['rss'] / table:.2f}x (target <= 2), tracemalloc "
          f"peak {mem['traced'] / table:.2f}x, its output arrays alone "
          f"{mem['output'] / table:.2f}x")
    t_ret = t["retarget onto a horse"]["cpu_min"]
    print(f"  retarget: {trot_nm.n_frames} frames of a synthetic trot, "
          f"{t_ret / trot_nm.n_frames * 1e6:.1f} us/frame, clamped {sum(ret.clamped.values())} "
          f"of {stance} stance leg-frames")
    summary("bench_encode", frames=args.frames, rounds=args.rounds,
            over_parse={k: round(v["cpu_min"] / base, 2) for k, v in t.items()
                        if k != "parse BVH (peer)"},
            encode_rss_over_table=round(mem["rss"] / table, 2),
            encode_traced_over_table=round(mem["traced"] / table, 2),
            output_over_table=round(mem["output"] / table, 2), round_trip_error=float(f"{err:.1e}"))


if __name__ == "__main__":
    main()
