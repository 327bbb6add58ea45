"""Two identical crowds, one stepped by the compiled stages (`engine.kernel`) and one by the
numpy reference, for the agreement tests of tests/unit/engine/test_kernel_*.py.

The scene is the benchmark's full path (benchmarks/bench_engine.py): the dog, horse and bear
bodies on a bumpy height map (or flat ground, or a slope), walk, trot and gallop loops, each
character changing gait once through `animate`'s own planned transitions, a quarter of them
with a concurrent action; plantigrade, digitigrade and unguligrade feet.
"""

from __future__ import annotations

import numpy as np
import pytest
from testdata import SAMPLES

from mkmquad_cli.encode.morphology import read_morphology
from mkmquad_cli.engine import kernel
from mkmquad_cli.engine.runtime import Crowd, MotionBank
from mkmquad_cli.engine.scenario import Command
from mkmquad_cli.engine.terrain import Flat, HeightMap, Slope
from mkmquad_cli.io.s4d import read_s4d
from mkmquad_cli.pipelines.animate import _apply, motion_gait

NAMES = ("walk", "trot", "gallop")
FILES = ("walk_loop.s4d", "trot_loop.s4d", "rotary_gallop_loop.s4d")
FPS = 60.0

needs_kernel = pytest.mark.skipif(kernel.load() is None, reason="the compiled engine kernel "
                                  "_mkmquad_engine is not built (pip install -e . builds it)")


def terrains():
    return {"flat": Flat(0.1), "slope": Slope(6.0, 30.0, 0.05),
            "heightmap": HeightMap(np.random.default_rng(0).normal(0, 0.03, (60, 60)), cell=0.5)}


class Twins:
    """The same scene in two crowds: ``c`` (compiled) and ``n`` (numpy)."""

    def __init__(self, count: int = 24, terrain="heightmap", seed: int = 0, actions=True):
        scenes, bodies = SAMPLES / "scenarios", SAMPLES / "bodies"
        self.bank = MotionBank.of({n: read_s4d(scenes / f) for n, f in zip(NAMES, FILES,
                                                                             strict=True)})
        self.gaits = {n: motion_gait(self.bank, i) for i, n in enumerate(NAMES)}
        targets = [read_morphology(bodies / f"{b}.toml").target for b in ("dog", "horse", "bear")]
        ground = terrains()[terrain] if isinstance(terrain, str) else terrain
        rng = np.random.default_rng(seed)
        pos = np.stack([rng.uniform(0, 20, count), np.zeros(count), rng.uniform(0, 20, count)])
        first = rng.integers(0, 3, count)
        phase = rng.uniform(0, 60, count)
        self.switch_at = rng.uniform(0.1, 0.6, count)
        self.target = (first + rng.integers(1, 3, count)) % 3
        self.crowds = {}
        for name in ("c", "n"):
            crowd = Crowd.of(self.bank, [targets[i % 3] for i in range(count)], ground,
                             position=pos.copy(), heading_deg=rng.uniform(-30, 30, count)
                             if name == "c" else None)
            crowd.pattern[:] = [(2, 3, 1, 0)[i % 4] for i in range(count)]
            crowd.motion[:] = first
            crowd.phase[:] = phase
            if actions:
                for i in range(0, count, 4):
                    crowd.add_action(i, int((first[i] + 1) % 3), 0.0)
            self.crowds[name] = crowd
        # the same headings on both sides
        self.crowds["n"].heading[...] = self.crowds["c"].heading
        self.crowds["n"].kernel = None
        self.started = {k: np.ones(count, bool) for k in self.crowds}
        self.transitions = {k: [] for k in self.crowds}
        self.done = {k: 0 for k in self.crowds}
        self.f = 0

    @property
    def c(self) -> Crowd:
        return self.crowds["c"]

    @property
    def n(self) -> Crowd:
        return self.crowds["n"]

    def step(self):
        """One step of both crowds (their gait commands first); the two poses (copies)."""
        self.f += 1
        t = self.f / FPS
        order = np.argsort(self.switch_at, kind="stable")
        poses = {}
        for k, crowd in self.crowds.items():
            i = self.done[k]
            while i < len(order) and self.switch_at[order[i]] <= t:
                c = int(order[i])
                _apply(Command(t, str(c), "gait", NAMES[self.target[c]]), c, t, crowd,
                       self.bank, NAMES, self.gaits, self.started[k], self.transitions[k])
                i += 1
            self.done[k] = i
            poses[k] = crowd.step(t).copy()
        return poses["c"], poses["n"]
