"""Issue 19 item 1 on the benchmark's scene: per character, the largest girdle drop (leg
lengths) and the largest change of any leg joint's velocity between frames against its body's
bound (2 x the most any joint shows when the scene's motions are played alone by the same body,
with the same foot pattern, on flat ground: the bound tests/integration/test_engine_quality.py
puts on the sample scenarios).

The scene is tests/engine_twins.py's `Twins` (bench_engine's full path: the dog, horse and bear
bodies, walk/trot/gallop loops from random phases, each changing gait once through `animate`'s
own planned transitions, a quarter with an action, four foot patterns), its compiled crowd
only. Joints are read from the step's pose arrays (girdle, elbow, wrist, phalanx, tip of each
leg, in the world): velocity change = |x[f+1] − 2 x[f] + x[f−1]| · fps / leg length.

Run:  python benchmarks/joint_bounds.py [--seeds 0,1,2] [--count 24] [--terrain flat]
      [--seconds 3] [--numpy] [--list]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from engine_twins import FPS, NAMES, Twins  # noqa: E402

from mkmquad_cli.encode.morphology import read_morphology  # noqa: E402
from mkmquad_cli.engine.runtime import Crowd  # noqa: E402
from mkmquad_cli.engine.scenario import Command  # noqa: E402
from mkmquad_cli.engine.terrain import Flat  # noqa: E402
from mkmquad_cli.pipelines.animate import _apply  # noqa: E402

BODIES = ("dog", "horse", "bear")
ROLES = ("girdle", "elbow", "wrist", "phalanx", "tip")


def joints(pose) -> np.ndarray:
    """The leg joints of one step (5 roles, 3, 4 legs, C)."""
    return np.stack([pose.shoulder, pose.elbow, pose.wrist, pose.phalanx, pose.extremity])


def jumps(points: np.ndarray, legs: np.ndarray) -> np.ndarray:
    """Velocity change between frames (F − 2, 5, 4, C) in leg lengths per second."""
    acc = points[2:] - 2.0 * points[1:-1] + points[:-2]
    return np.linalg.norm(acc, axis=2) * FPS / legs


def alone_bound(bank, target, pattern: int, seconds: float, numpy_only: bool) -> float:
    """2 x the largest leg joint velocity change of each motion played alone (one character
    per motion) by ``target`` with foot ``pattern`` on flat ground."""
    n = len(NAMES)
    crowd = Crowd.of(bank, [target] * n, Flat(0.1), motion=np.arange(n))
    crowd.pattern[:] = pattern
    if numpy_only:
        crowd.kernel = None
    frames = [joints(crowd.step((k + 1) / FPS).copy()) for k in range(int(seconds * FPS))]
    legs = (crowd.upper + crowd.distal)[None, None]
    return 2.0 * float(jumps(np.array(frames), legs)[2:].max())


def run(seed: int, count: int, terrain: str, seconds: float, numpy_only: bool,
        bounds: dict) -> list[dict]:
    """Per character of one seed's scene: its figures (a dict)."""
    tw = Twins(count, terrain, seed=seed)
    crowd = tw.c
    if numpy_only:
        crowd.kernel = None
    del tw.crowds["n"]
    frames, drops = [], []
    first = crowd.motion.copy()
    for _ in range(int(seconds * FPS)):
        tw.f += 1
        t = tw.f / FPS
        order = np.argsort(tw.switch_at, kind="stable")
        i = tw.done["c"]
        while i < len(order) and tw.switch_at[order[i]] <= t:
            c = int(order[i])
            _apply(Command(t, str(c), "gait", NAMES[tw.target[c]]), c, t, crowd, tw.bank,
                   NAMES, tw.gaits, tw.started["c"], tw.transitions["c"])
            i += 1
        tw.done["c"] = i
        frames.append(joints(crowd.step(t).copy()))
        drops.append(crowd._drop.copy())
    legs = crowd.upper + crowd.distal  # (4, C)
    j = jumps(np.array(frames), legs[None, None])  # (F − 2, 5, 4, C)
    girdle_leg = np.stack([legs[:2].mean(axis=0), legs[2:].mean(axis=0)])  # (2, C)
    d = np.array(drops) / girdle_leg  # (F, 2, C)
    out = []
    for c in range(count):
        body, pattern = c % 3, int(crowd.pattern[c])
        key = (body, pattern)
        if key not in bounds:
            target = read_morphology(ROOT / "sample_data" / "bodies"
                                     / f"{BODIES[body]}.toml").target
            bounds[key] = alone_bound(tw.bank, target, pattern, 3.0, numpy_only)
        f, r, leg = np.unravel_index(j[..., c].argmax(), j[..., c].shape)
        fd, g = np.unravel_index(d[:, :, c].argmax(), d[:, :, c].shape)
        out.append(dict(seed=seed, char=c, body=BODIES[body], pattern=pattern,
                        change=f"{NAMES[first[c]]}->{NAMES[tw.target[c]]}@{tw.switch_at[c]:.2f}",
                        jump=float(j[..., c].max()), joint=f"{ROLES[r]}{leg}",
                        at=(f + 2) / FPS, bound=bounds[key],
                        drop=float(d[:, :, c].max()), girdle=("fore", "hind")[g],
                        drop_at=(fd + 1) / FPS))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--count", type=int, default=24)
    ap.add_argument("--terrain", default="heightmap", choices=("flat", "slope", "heightmap"))
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--numpy", action="store_true", help="step with the numpy reference")
    ap.add_argument("--list", action="store_true", help="print every character")
    a = ap.parse_args()
    bounds: dict = {}
    rows = []
    for seed in (int(s) for s in a.seeds.split(",")):
        rows += run(seed, a.count, a.terrain, a.seconds, a.numpy, bounds)
    over = [r for r in rows if r["jump"] > r["bound"]]
    for r in rows if a.list else sorted(rows, key=lambda r: -r["jump"] / r["bound"])[:10]:
        print(f"seed {r['seed']} char {r['char']:3d} {r['body']:5s} pattern {r['pattern']} "
              f"{r['change']:12s} jump {r['jump']:6.1f} ({r['joint']} @ {r['at']:.2f}s) bound "
              f"{r['bound']:5.1f} ratio {r['jump'] / r['bound']:4.2f} | drop {r['drop']:.3f} "
              f"leg ({r['girdle']} @ {r['drop_at']:.2f}s)")
    for b in BODIES:
        mine = [r for r in rows if r["body"] == b]
        print(f"{b:5s}: largest drop {max(r['drop'] for r in mine):.3f} leg lengths, largest "
              f"jump/bound {max(r['jump'] / r['bound'] for r in mine):.2f}, over the bound "
              f"{sum(r['jump'] > r['bound'] for r in mine)} of {len(mine)}")
    print(f"SUMMARY over {len(over)} of {len(rows)}  worst ratio "
          f"{max(r['jump'] / r['bound'] for r in rows):.2f}  worst jump "
          f"{max(r['jump'] for r in rows):.1f}  largest drop "
          f"{max(r['drop'] for r in rows):.3f} leg")


if __name__ == "__main__":
    main()
