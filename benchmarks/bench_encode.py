"""Encode, S4D write/read and reconstruction speed, against parsing the source BVH.

Run:  python benchmarks/bench_encode.py [--frames 200000]

Builds the same hour-long dog file as bench_io.py (the MANN dog skeleton, real frames tiled with
a little noise; 200,000 frames ≈ 55 min at 60 fps), then times, in this one run:
  * parse (read_bvh) and FK of the BVH — the peer every figure is divided by;
  * encode (detect + normalized encoding), S4D write, S4D read;
  * reconstruction on the original skeleton: the posture alone (every joint's position, with
    the rotations that positions need: what a runtime or a retarget uses) and with the BVH
    Euler channels (every joint's rotation turned into angles by scipy);
  * a retarget onto a horse-proportioned synth body (feet planted), on a long synthetic trot
    (the tiled dog jumps back every 548 frames, so its feet are not planted across the seams);
and checks the round trip on the long file (max joint error / body size).
The issue's bars: reading an S4D is much faster than parsing the BVH; reconstructing costs less
than parsing.
"""

from __future__ import annotations

import argparse
import gc
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from common import PeakRSS  # noqa: E402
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


def timed(fn, repeat: int = 1):
    """Best of ``repeat`` runs (the machine is noisy; the fast steps are run three times)."""
    best, out = float("inf"), None
    for _ in range(repeat):
        gc.collect()
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=200_000)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        bvh = Path(tmp) / "long.bvh"
        make_big_bvh(bvh, args.frames)
        t_parse, motion = timed(lambda: read_bvh(bvh), 3)
        t_fk, pos = timed(lambda: forward_kinematics(motion.skeleton, motion.values))
        pts = motion.points(units="cm")
        src = Source(points=pts, motion=motion)
        lm = find_limb_map(pts)
        t_det, det = timed(lambda: run_detect(src, lm))
        t_enc, nm = timed(lambda: encode_source(src, det))
        with PeakRSS() as mem:
            encode_source(src, det)
        s4d = Path(tmp) / "long.s4d"
        t_write, _ = timed(lambda: write_s4d(nm, s4d))
        t_read, back = timed(lambda: read_s4d(s4d), 3)
        target = original_target(back)
        t_pose, pose = timed(lambda: reconstruct(back, target, channels=False), 3)
        t_pose2, _ = timed(lambda: reconstruct(back, target, channels=False, threads=2), 3)
        t_rec, rec = timed(lambda: reconstruct(back, target), 3)
        err = float(np.abs(rec.positions - pos).max() / nm.body_size)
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
        t_ret, ret = timed(lambda: retarget(trot_nm, horse_target, "unguligrade"))
        stance = int((trot_nm.support == 1).sum())
        size_bvh, size_s4d = bvh.stat().st_size, s4d.stat().st_size

    def row(name, t, note=""):
        print(f"{name:34} {t:8.2f} s   {t / t_parse:6.2f}x parse   {note}")

    print(f"{args.frames} frames, {len(motion.skeleton)} points "
          f"(BVH {size_bvh / 1e6:.0f} MB, S4D {size_s4d / 1e6:.0f} MB)")
    row("parse BVH (peer)", t_parse)
    row("FK", t_fk)
    row("detect", t_det)
    row("encode (after detect)", t_enc)
    row("write S4D", t_write)
    row("read S4D", t_read, f"parse is {t_parse / t_read:.0f}x slower")
    row("reconstruct: posture only", t_pose, "every joint's position, 1 thread")
    row("reconstruct: posture, 2 threads", t_pose2, "blocks of frames in parallel")
    row("reconstruct: + BVH channels", t_rec, f"round trip max error {err:.1e} body sizes")
    table = pts.positions.nbytes
    print(f"peak RSS growth of encode: {mem.growth / 1e6:.0f} MB for a {table / 1e6:.0f} MB "
          f"position table -> {mem.growth / table:.2f}x (target <= 2)")
    print(f"{'retarget onto a horse (feet planted)':34} {t_ret:8.2f} s   on {trot_nm.n_frames} "
          f"frames of a synthetic trot: {t_ret / trot_nm.n_frames * 1e6:.1f} us/frame, clamped "
          f"{sum(ret.clamped.values())} of {stance} stance leg-frames")


if __name__ == "__main__":
    main()
