"""BVH parse and forward-kinematics speed, against the peers a user would otherwise pick.

Run:  pip install .[bench] && python benchmarks/bench_io.py [--frames 200000]

Generates a large BVH (the MANN dog skeleton, 27 points, real frames tiled with a little noise:
by default 200,000 frames, about an hour at 60 fps), then prints, measured in this one run:
  * parse rate (MB/s of MOTION text) for mkmquad, pandas' C tokenizer on the same text (the
    limit), the ``bvh`` package, ``bvhio`` and ``upc-pymotion``; slow peers are timed on a slice
    and scaled, which the table says;
  * FK rate (joint-frames/s, end sites included) for mkmquad and pymotion (euler -> quaternion
    -> fk, its own fastest path);
  * peak memory of our parse relative to the size of the value table.
Ratios, not absolute times, are the point: every figure comes from the same machine and run.
"""

from __future__ import annotations

import argparse
import gc
import io
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mkmquad_cli.core.kinematics import forward_kinematics  # noqa: E402
from mkmquad_cli.io.bvh import bvh_text_header, read_bvh  # noqa: E402

SAMPLE = ROOT / "sample_data" / "dog_D1_009_pace_trot.bvh"


def make_big_bvh(path: Path, frames: int) -> None:
    src = read_bvh(SAMPLE)
    rng = np.random.default_rng(0)
    reps = -(-frames // src.n_frames)
    vals = np.tile(src.values, (reps, 1))[:frames]
    vals = vals + rng.normal(0, 0.01, vals.shape)
    with open(path, "w") as f:
        f.write(bvh_text_header(src.skeleton))
        f.write(f"MOTION\nFrames: {frames}\nFrame Time: {src.frame_time!r}\n")
        np.savetxt(f, vals, fmt="%.6f", delimiter=" ")


def best_of(fn, repeat: int = 3):
    best, result = float("inf"), None
    for _ in range(repeat):
        gc.collect()
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return best, result


def motion_text(path: Path) -> bytes:
    data = path.read_bytes()
    k = data.index(b"Frame Time")
    return data[data.index(b"\n", k) + 1 :]


def slice_file(path: Path, frames: int, out: Path) -> None:
    """The same file cut to its first ``frames`` frames."""
    text = path.read_bytes()
    head_end = text.index(b"\n", text.index(b"Frame Time")) + 1
    head = text[:head_end].replace(
        text[text.index(b"Frames:") : text.index(b"\n", text.index(b"Frames:"))],
        f"Frames: {frames}".encode(),
    )
    body = text[head_end:].split(b"\n", frames)[:frames]
    out.write_bytes(head + b"\n".join(body) + b"\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200_000)
    ap.add_argument("--peer-frames", type=int, default=5_000, help="slice for slow peers")
    args = ap.parse_args()

    tmp = Path(tempfile.mkdtemp(prefix="mkmquad-bench-"))
    big = tmp / "big.bvh"
    make_big_bvh(big, args.frames)
    small = tmp / "slice.bvh"
    slice_file(big, args.peer_frames, small)
    text = motion_text(big)
    mb = len(text) / 1e6
    small_mb = len(motion_text(small)) / 1e6
    print(f"file: {args.frames} frames, MOTION text {mb:.1f} MB ({big.stat().st_size / 1e6:.1f} MB)")

    rows = []
    t_ours, motion = best_of(lambda: read_bvh(big))
    rows.append(("mkmquad read_bvh", mb / t_ours, "full file"))
    t_pd, _ = best_of(
        lambda: pd.read_csv(io.BytesIO(text), sep=" ", header=None, dtype=np.float64).to_numpy()
    )
    rows.append(("pandas read_csv(sep=' ') [limit]", mb / t_pd, "MOTION text only"))

    def peer(name, fn, file, size_mb, note):
        try:
            t, _ = best_of(lambda: fn(file), repeat=1 if file is small else 2)
            rows.append((name, size_mb / t, note))
        except Exception as e:  # a peer that cannot read the file is reported, not fatal
            rows.append((name, float("nan"), f"failed: {type(e).__name__}: {e}"[:60]))

    try:
        import bvh as bvh_pkg

        def read_bvh_pkg(p):
            m = bvh_pkg.Bvh(Path(p).read_text())
            return np.array(m.frames, dtype=float)

        peer("bvh (Bvh + frames to array)", read_bvh_pkg, small, small_mb,
             f"{args.peer_frames}-frame slice, scaled")
    except ImportError:
        rows.append(("bvh", float("nan"), "not installed"))
    try:
        import bvhio

        peer("bvhio readAsBvh", lambda p: bvhio.readAsBvh(str(p)), small, small_mb,
             f"{args.peer_frames}-frame slice, scaled")
    except ImportError:
        rows.append(("bvhio", float("nan"), "not installed"))
    try:
        from pymotion.io.bvh import BVH

        def pm_load(p):
            b = BVH()
            b.load(str(p))
            return b

        peer("pymotion BVH.load", pm_load, big, mb, "full file")
    except ImportError:
        BVH = None
        rows.append(("pymotion", float("nan"), "not installed"))

    print("\nParse (MB/s of MOTION text)")
    for name, rate, note in rows:
        print(f"  {name:36s} {rate:8.1f}   {note}")
    print(f"  ratio mkmquad / pandas limit: {t_pd / t_ours:.2f}  (target >= 0.80)")
    for name, rate, _ in rows[2:]:
        if np.isfinite(rate):
            print(f"  ratio mkmquad / {name.split()[0]}: {mb / t_ours / rate:.1f}x")

    # ---- FK
    sk, vals = motion.skeleton, motion.values
    jf = vals.shape[0] * len(sk)
    t_fk, pos = best_of(lambda: forward_kinematics(sk, vals))
    print("\nFK (joint-frames/s, end sites included)")
    print(f"  mkmquad forward_kinematics           {jf / t_fk / 1e6:8.1f} M")
    if BVH is not None:
        from pymotion.ops import skeleton as pm_skel

        b = BVH()
        b.load(str(big))

        def pm_fk():
            rots, p, parents, offsets, _, _ = b.get_data()
            return pm_skel.fk(rots, p[:, 0, :], offsets, parents)

        t_pm, (pm_pos, _) = best_of(pm_fk, repeat=2)
        pm_jf = vals.shape[0] * pm_pos.shape[1]
        rots, p, parents, offsets, _, _ = b.get_data()
        t_kernel, _ = best_of(lambda: pm_skel.fk_quat(rots, p[:, 0, :], offsets, parents), repeat=2)
        print(f"  pymotion get_data + fk               {pm_jf / t_pm / 1e6:8.1f} M"
              f"   (channels -> positions, like ours; {pm_pos.shape[1]} joints, no end sites)")
        print(f"  pymotion fk_quat alone               {pm_jf / t_kernel / 1e6:8.1f} M"
              "   (bare kernel, handed ready quaternions: less work than ours)")
        print(f"  ratio mkmquad / pymotion, same work: {(jf / t_fk) / (pm_jf / t_pm):.1f}x"
              "  (target >= 5)")
        print(f"  ratio mkmquad / pymotion bare kernel: {(jf / t_fk) / (pm_jf / t_kernel):.1f}x")
    print(f"  per joint-frame: {t_fk / jf * 1e9:.0f} ns")

    # ---- memory
    gc.collect()
    tracemalloc.start()
    m2 = read_bvh(big)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    print("\nPeak memory")
    print(f"  parse: {peak / 1e6:.0f} MB for a {m2.values.nbytes / 1e6:.0f} MB value table "
          f"-> {peak / m2.values.nbytes:.2f}x  (target < 3)")
    del m2
    gc.collect()
    tracemalloc.start()
    p2 = forward_kinematics(sk, vals)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    print(f"  FK:    {peak / 1e6:.0f} MB for a {p2.nbytes / 1e6:.0f} MB position array "
          f"-> {peak / p2.nbytes:.2f}x")
    del pos, p2
    for f in tmp.iterdir():
        f.unlink()
    tmp.rmdir()


if __name__ == "__main__":
    main()
