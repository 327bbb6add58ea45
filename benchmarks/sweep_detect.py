"""Support detection scored on random synthetic motions, beyond the test grid.

Run:  python benchmarks/sweep_detect.py [--cases 200] [--seed 0]

Each case draws a gait, posture, frame rate, unit, animal size, joint-angle noise, heading,
slope, floor height, stride count and seed, synthesizes the motion with its known footfalls
(`mkmquad_cli.gait.synth`), detects its supports and scores them as the tests do (touchdown and
lift-off errors in frames, stance-frame F1, the posture pattern). Prints the worst cases and a
summary per noise level: the tests hold detection to its bars at mild noise (0.1 degrees); this
shows where it stands around them. The test suite's own grid is tests/unit/detect/test_support.py.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))  # the tests' helpers (tiers, testdata)
sys.path.insert(0, str(ROOT / "tests" / "unit" / "detect"))

from test_support import boundary_errors, detect, f1  # noqa: E402  (the tests' own scoring)

from mkmquad_cli.core.limbs import LIMBS  # noqa: E402
from mkmquad_cli.core.vocabulary import GAIT_NAMES  # noqa: E402
from mkmquad_cli.gait.synth import POSTURES, SynthSpec, synthesize  # noqa: E402

NOISES_DEG = (0.0, 0.003, 0.1, 0.3, 0.6)


def random_spec(rng: np.random.Generator) -> SynthSpec:
    return SynthSpec(gait=str(rng.choice(GAIT_NAMES)), posture=str(rng.choice(POSTURES)),
                     fps=float(rng.choice([30, 60, 120, 240])),
                     units=str(rng.choice(["m", "cm", "mm"])),
                     leg_length_m=float(rng.choice([0.15, 0.5, 1.0])),
                     noise_deg=float(rng.choice(NOISES_DEG)),
                     heading_deg=float(rng.uniform(-180, 180)),
                     slope_deg=float(rng.choice([0, 0, 3, -6])), floor=float(rng.uniform(-100, 100)),
                     strides=int(rng.integers(3, 10)), seed=int(rng.integers(0, 1000)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    rows = []
    for _ in range(args.cases):
        spec = random_spec(rng)
        motion, truth = synthesize(spec)
        sup = detect(motion)
        err = np.abs(np.concatenate(boundary_errors(truth, sup)))
        rows.append({"spec": spec, "max": int(err.max()), "p90": float(np.percentile(err, 90)),
                     "f1": min(f1(truth, sup, k) for k in LIMBS),
                     "tilt_error": sup.ground.tilt_deg - abs(spec.slope_deg),
                     "pattern_ok": sup.pattern == truth.posture})
    print("worst cases (max / p90 boundary error in frames, lowest stance F1, tilt error):")
    for r in sorted(rows, key=lambda r: (-r["max"], r["f1"]))[:10]:
        s = r["spec"]
        print(f"  {r['max']:4d} {r['p90']:6.1f}  F1 {r['f1']:.3f}  tilt {r['tilt_error']:+.2f}  "
              f"{s.gait} {s.posture} {s.fps:g} fps {s.units} leg {s.leg_length_m} m "
              f"noise {s.noise_deg} deg slope {s.slope_deg} strides {s.strides} seed {s.seed}")
    by_noise = defaultdict(list)
    for r in rows:
        by_noise[r["spec"].noise_deg].append(r)
    print("per joint-angle noise level:")
    for noise in sorted(by_noise):
        rs = by_noise[noise]
        print(f"  {noise:5.3f} deg: {len(rs):3d} cases; max error > 2 frames in "
              f"{sum(r['max'] > 2 for r in rs)}, p90 > 2 in {sum(r['p90'] > 2 for r in rs)}; "
              f"median lowest F1 {np.median([r['f1'] for r in rs]):.3f}; pattern wrong in "
              f"{sum(not r['pattern_ok'] for r in rs)}")


if __name__ == "__main__":
    main()
