"""The placement and leg stages alone (`Adaptation._place` and `_legs` without the foot contacts
they call), compiled (engine/kernel_c/legs.c) against numpy, on bench_engine's full-path scene.

Two crowds of the same scene, one stepping with the compiled stages and one with numpy's,
stepped in turn (the order alternated every step); each step's time in `_place` plus `_legs`
less the time in `contacts.update` is recorded, in CPU time (`time.process_time`, its own cost
taken off, as bench_engine does). Prints, per size, the median (and min–max over
rounds of the per-round medians) of both, per step and per character-step, and their ratio.

Run:  python benchmarks/bench_kernel_legs.py [--rounds 3] [--sizes 1,100,1000,10000] [--steps 40]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench_engine import Run, clock_s, kit, scene

CLOCK = [0.0]


def timed(crowd, record: list) -> None:
    """Record into ``record`` each step's time in the two stages less the contacts'."""
    place, legs, update = crowd._place, crowd._legs, crowd.contacts.update
    clock = time.process_time  # CPU time: the machine is shared
    inside = [0.0]

    def place_t(*a):
        t0 = clock()
        out = place(*a)
        inside[0] += clock() - t0
        return out

    def legs_t(*a):
        t0 = clock()
        out = legs(*a)
        inside[0] += clock() - t0
        record.append(inside[0] - CLOCK[0])  # (three brackets: about one clock's cost)
        inside[0] = 0.0
        return out

    def update_t(*a):
        t0 = clock()
        out = update(*a)
        inside[0] -= clock() - t0
        return out

    crowd._place, crowd._legs, crowd.contacts.update = place_t, legs_t, update_t


def one_round(n: int, steps: int, sc, seed: int) -> dict:
    runs, records = {}, {}
    for name in ("c", "numpy"):
        run = runs[name] = Run(sc, n, seed, steps, compiled=name == "c")
        if name == "c" and run.crowd.kernel is None:
            raise SystemExit("the compiled engine kernel _mkmquad_engine is not built")
        timed(run.crowd, records.setdefault(name, []))
    for f in range(steps):
        for name in list(runs) if f % 2 else list(runs)[::-1]:
            runs[name].step()
    return {name: float(np.median(r)) for name, r in records.items()}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--sizes", default="1,100,1000,10000")
    ap.add_argument("--steps", type=int, default=40)
    a = ap.parse_args()
    sizes = [int(s) for s in a.sizes.split(",")]
    sc = scene(kit())
    CLOCK[0] = clock_s()
    res = {n: [] for n in sizes}
    for r in range(a.rounds):
        for n in sizes if r % 2 == 0 else sizes[::-1]:  # alternated
            res[n].append(one_round(n, a.steps, sc, seed=r))
    print(f"{'chars':>6} {'C us/step med (min-max)':>26} {'numpy us/step med (min-max)':>30} "
          f"{'C ns/char':>9} {'numpy ns/char':>13} {'speed-up':>8}")
    for n in sizes:
        c = np.array([x["c"] for x in res[n]]) * 1e6
        p = np.array([x["numpy"] for x in res[n]]) * 1e6
        print(f"{n:6d} {np.median(c):12.1f} ({c.min():.1f}-{c.max():.1f})"
              f" {np.median(p):14.1f} ({p.min():.1f}-{p.max():.1f})"
              f" {np.median(c) / n * 1e3:9.1f} {np.median(p) / n * 1e3:13.1f}"
              f" {np.median(p) / np.median(c):8.1f}")


if __name__ == "__main__":
    main()
