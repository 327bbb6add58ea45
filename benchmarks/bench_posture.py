"""The posture stage alone (`Crowd._posture`: sampling, the gait change's and the actions'
blends), compiled (engine/kernel_c/posture.c) against numpy, on the benchmark's full scene
(tests/engine_twins.py: mixed bodies on a height map, each character changing gait once, a
quarter acting), timed over 30 steps of the changes (the same steps every round).

Run:  python benchmarks/bench_posture.py [--sizes 1,100,1000,10000] [--rounds 5]

Rounds alternate the two (which goes first too); it prints the median and the spread
(min–max) over rounds of the time per call and per character, and numpy's time over C's.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from engine_twins import FPS, Twins  # noqa: E402

STATE = ("phase", "next_phase", "extra_phase", "motion", "next_motion", "blend_from",
         "blend_to")
WINDOW = 30  # steps timed (0.5 s of the scene, from 0.33 s: the changes under way)


def _time(crowd, t0: float, saved: dict, reps: int) -> float:
    """Seconds per `_posture` call, over ``reps`` runs of the window from scene time ``t0``
    (the crowd's state put back before each)."""
    dt, total = 1.0 / FPS, 0.0
    for _ in range(reps):
        for k, v in saved.items():
            np.copyto(getattr(crowd, k), v)
        start = time.perf_counter()
        for i in range(WINDOW):
            crowd._posture(t0 + i * dt, dt)
        total += time.perf_counter() - start
    return total / (reps * WINDOW)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="1,100,1000,10000")
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    scenes = {}
    for n in sizes:
        tw = Twins(n, "heightmap", seed=0, actions=True)
        for _ in range(20):  # into the gait changes (they start from 0.1 s to 0.6 s)
            tw.step()
        assert tw.c.kernel is not None, "the compiled kernel is not built"
        tw.saved = {k: {a: getattr(c, a).copy() for a in STATE} for k, c in tw.crowds.items()}
        scenes[n] = tw
    times = {(n, k): [] for n in sizes for k in "cn"}
    for r in range(args.rounds):
        for n in sizes:
            tw = scenes[n]
            reps = max(1, 3_000 // (WINDOW * n))
            for k in ("cn" if r % 2 == 0 else "nc"):
                crowd = tw.crowds[k]
                saved = tw.saved[k]
                times[n, k].append(_time(crowd, (tw.f + 1) / FPS, saved, reps))
    print(f"{'characters':>10}  {'C (us/call)':>22}  {'numpy (us/call)':>22}  "
          f"{'C ns/char':>9}  {'numpy/C':>7}")
    for n in sizes:
        c, p = (np.array(times[n, k]) * 1e6 for k in "cn")
        print(f"{n:>10}  {np.median(c):10.1f} ({c.min():.1f}-{c.max():.1f})"
              f"  {np.median(p):10.1f} ({p.min():.1f}-{p.max():.1f})"
              f"  {np.median(c) * 1e3 / n:9.1f}  {np.median(p) / np.median(c):7.1f}")


if __name__ == "__main__":
    main()
