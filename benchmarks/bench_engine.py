"""The engine's runtime step: characters × steps per second, one core, for crowds of 1, 100,
1,000 and 10,000 quadrupeds on a bumpy height map (mixed bodies: a dog, a horse, a bear).

Run:  python benchmarks/bench_engine.py

The target (issue 6): a step for 1,000 characters under 16.7 ms (real time at 60 Hz), scaling
linearly beyond. The peer in the same run is the real-time budget itself: the table prints the
real-time factor (budget / step time) and the cost per character, so the scaling shows; and,
measured after the timing with tracemalloc, the memory a step allocates (its peak: the step
works in the crowd's reused workspace, shown beside it).
"""

from __future__ import annotations

import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mkmquad_cli.core.source import Source  # noqa: E402
from mkmquad_cli.detect.limb_map import find_limb_map  # noqa: E402
from mkmquad_cli.encode.targets import skeleton_target  # noqa: E402
from mkmquad_cli.engine.runtime import Crowd, MotionBank  # noqa: E402
from mkmquad_cli.engine.terrain import HeightMap  # noqa: E402
from mkmquad_cli.gait.synth import SynthSpec, synthesize  # noqa: E402
from mkmquad_cli.pipelines.cut import source_loop  # noqa: E402

FPS = 60.0


def main() -> None:
    m, _ = synthesize(SynthSpec(gait="trot", posture="digitigrade", strides=4, fps=FPS))
    bank = MotionBank.of({"trot": source_loop(Source(points=m.points(units="m"), motion=m))})
    bodies = []
    for posture, leg in (("digitigrade", 0.5), ("unguligrade", 1.4), ("plantigrade", 0.9)):
        mm, _ = synthesize(SynthSpec(gait="walk", posture=posture, leg_length_m=leg, strides=1))
        bodies.append(skeleton_target(mm, find_limb_map(mm.points())))
    terrain = HeightMap(np.random.default_rng(0).normal(0, 0.03, (200, 200)), cell=0.5)
    budget = 1.0 / FPS
    print(f"{'characters':>10} {'ms/step':>9} {'us/char':>8} {'char-steps/s':>13} "
          f"{'real-time x':>11} {'kB alloc/step':>13} {'workspace MB':>12}")
    for count in (1, 100, 1000, 10000):
        rng = np.random.default_rng(count)
        crowd = Crowd.of(bank, [bodies[i % 3] for i in range(count)], terrain,
                         start_s=rng.uniform(0, 1, count),
                         position=np.stack([rng.uniform(0, 50, count), np.zeros(count),
                                            rng.uniform(0, 50, count)]))
        steps = max(20, min(600, 200_000 // count))
        crowd.step(0.0)  # warm-up
        t0 = time.perf_counter()
        for k in range(1, steps + 1):
            crowd.step(k / FPS)
        per_step = (time.perf_counter() - t0) / steps
        tracemalloc.start()
        before, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        crowd.step((steps + 1) / FPS)
        peak = tracemalloc.get_traced_memory()[1] - before
        tracemalloc.stop()
        print(f"{count:10d} {per_step * 1e3:9.3f} {per_step / count * 1e6:8.2f} "
              f"{count / per_step:13.0f} {budget / per_step:11.1f} {peak / 1e3:13.1f} "
              f"{crowd.workspace_bytes / 1e6:12.1f}")


if __name__ == "__main__":
    main()
