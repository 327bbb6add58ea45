"""The engine's runtime step on the FULL path (issue 19): mixed quadrupeds (the dog, horse and
bear bodies of sample_data/bodies) on a bumpy height map, playing walk, trot and gallop loops,
each changing gait once during the timed window (through the planned transitions of
`pipelines.animate`), a quarter of them with a concurrent action, and the foot-contact metrics
(`engine.quality`) computed on the recorded feet. One core. A gait command is planned between
steps (per character, as `animate` does); its cost is printed per change, apart from the step.

Run:  python benchmarks/bench_engine.py [--rounds 3] [--sizes 1,100,1000,10000]
      python benchmarks/bench_engine.py --against /work/main [--sizes 1,1000] [--steps 60]

``--against CHECKOUT`` times this tree's step against another checkout's (its `mkmquad_cli`
imported under another name in the same process): the same scene in both, the two crowds
stepped in turn, each step's order alternated, and it prints the ratio of their median step
times and how far apart their feet end up (a speed change that is not supposed to change the
output must print 0 or rounding).

Rounds are alternated (every size once per round); the table prints the median and the spread
(min–max) over rounds of the time per step and per character-step, the characters one core
steps at 60 Hz (N × budget / step time), the metrics' cost per character-step, and the memory per
character (the step's workspace plus the crowd's state), against the targets: >= 10,000 mixed
quadrupeds per core (<= 1.6 us per character-step) and one character <= 0.2 ms per step.
"""

from __future__ import annotations

import argparse
import importlib
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mkmquad_cli.engine.quality import foot_figures  # noqa: E402
from mkmquad_cli.engine.runtime import Crowd  # noqa: E402
from mkmquad_cli.engine.scenario import Command  # noqa: E402
from mkmquad_cli.pipelines.animate import _apply  # noqa: E402

FPS = 60.0
BUDGET = 1.0 / FPS
SCENES = ROOT / "sample_data" / "scenarios"
BODIES = ROOT / "sample_data" / "bodies"
NAMES = ("walk", "trot", "gallop")


def setup(count: int, bank, gaits, targets, terrain, seed: int, k=None):
    rng = np.random.default_rng(seed)
    crowd = (Crowd if k is None else k.Crowd).of(bank, [targets[i % 3] for i in range(count)], terrain,
                     position=np.stack([rng.uniform(0, 50, count), np.zeros(count),
                                        rng.uniform(0, 50, count)]))
    crowd.pattern[:] = [(2, 3, 1)[i % 3] for i in range(count)]
    started = np.ones(count, bool)
    first = rng.integers(0, 3, count)
    for i in range(count):
        crowd.motion[i], crowd.phase[i] = first[i], rng.uniform(0, 60)
    # each changes gait once inside the timed window; a quarter play a second motion along
    switch_at = rng.uniform(0.1, 0.6, count)
    target = (first + rng.integers(1, 3, count)) % 3
    for i in range(0, count, 4):
        crowd.add_action(i, int((first[i] + 1) % 3), 0.0)
    return crowd, started, switch_at, target


def run(count, steps, bank, gaits, targets, terrain, seed):
    crowd, started, switch_at, target = setup(count, bank, gaits, targets, terrain, seed)
    order = np.argsort(switch_at)
    feet = np.empty((steps, 3, 4, count))
    transitions: list = []
    k = 0
    crowd.step(0.0)  # warm-up: the workspace is allocated by the first steps
    step_s = command_s = 0.0
    for f in range(1, steps + 1):
        t = f / FPS
        t0 = time.perf_counter()
        while k < count and switch_at[order[k]] <= t:  # the commands, between steps
            i = int(order[k])
            _apply(Command(t, str(i), "gait", NAMES[target[i]]), i, t, crowd, bank, NAMES,
                   gaits, started, transitions)
            k += 1
        t1 = time.perf_counter()
        pose = crowd.step(t)
        feet[f - 1] = pose.extremity
        command_s += t1 - t0
        step_s += time.perf_counter() - t1
    step_s /= steps
    legs = (crowd.upper + crowd.distal)
    t1 = time.perf_counter()
    for c in range(count):
        foot_figures(np.ascontiguousarray(feet[:, :, :, c].transpose(0, 2, 1)), legs[:, c],
                     terrain, 1.0 / FPS)
    metrics_s = (time.perf_counter() - t1) / steps
    state = sum(v.nbytes for v in vars(crowd).values() if isinstance(v, np.ndarray))
    state += sum(v.nbytes for v in vars(crowd.contacts).values() if isinstance(v, np.ndarray))
    return (step_s, metrics_s, (crowd.workspace_bytes + state) / count, len(transitions),
            command_s / max(len(transitions), 1))


def kit(package: str = "mkmquad_cli") -> SimpleNamespace:
    """What the benchmark uses of a package (this tree's, or another checkout's)."""
    def mod(name):
        return importlib.import_module(f"{package}.{name}")

    rt, animate = mod("engine.runtime"), mod("pipelines.animate")
    return SimpleNamespace(Crowd=rt.Crowd, MotionBank=rt.MotionBank, read_s4d=mod("io.s4d").read_s4d,
                           read_morphology=mod("encode.morphology").read_morphology,
                           HeightMap=mod("engine.terrain").HeightMap, apply=animate._apply,
                           motion_gait=animate.motion_gait, Command=mod("engine.scenario").Command)


def scene(k: SimpleNamespace):
    bank = k.MotionBank.of({n: k.read_s4d(SCENES / f) for n, f in zip(NAMES, (
        "walk_loop.s4d", "trot_loop.s4d", "rotary_gallop_loop.s4d"), strict=True)})
    gaits = {n: k.motion_gait(bank, i) for i, n in enumerate(NAMES)}
    targets = [k.read_morphology(BODIES / f"{b}.toml").target for b in ("dog", "horse", "bear")]
    terrain = k.HeightMap(np.random.default_rng(0).normal(0, 0.03, (200, 200)), cell=0.5)
    return bank, gaits, targets, terrain


def against(checkout: Path, sizes, steps: int) -> None:
    """This tree's step against ``checkout``'s, in one process, alternated step by step."""
    tmp = Path(tempfile.mkdtemp())
    shutil.copytree(Path(checkout) / "mkmquad_cli", tmp / "mkmquad_against")
    sys.path.insert(0, str(tmp))
    kits = {"this": kit(), "other": kit("mkmquad_against")}
    print(f"{'chars':>6} {'this ms/step':>12} {'other ms/step':>13} {'speed-up':>8} "
          f"{'feet apart (max)':>16}")
    for n in sizes:
        runs = {}
        for name, k in kits.items():
            bank, gaits, targets, terrain = scene(k)
            crowd, started, switch_at, target = setup(n, bank, gaits, targets, terrain, 0, k)
            crowd.step(0.0)
            runs[name] = [k, bank, gaits, crowd, started, switch_at, target, [], 0, []]
        for f in range(1, steps + 1):
            t = f / FPS
            names = list(runs) if f % 2 else list(runs)[::-1]
            for name in names:
                k, bank, gaits, crowd, started, switch_at, target, trs, i, times = runs[name]
                order = np.argsort(switch_at, kind="stable")
                while i < n and switch_at[order[i]] <= t:
                    c = int(order[i])
                    k.apply(k.Command(t, str(c), "gait", NAMES[target[c]]), c, t, crowd, bank,
                            NAMES, gaits, started, trs)
                    i += 1
                runs[name][8] = i
                t0 = time.perf_counter()
                crowd.step(t)
                times.append(time.perf_counter() - t0)
        a, b = (np.median(runs[x][9]) for x in ("this", "other"))
        apart = float(np.abs(runs["this"][3].contacts.footprint
                             - runs["other"][3].contacts.footprint).max())
        print(f"{n:6d} {a * 1e3:12.3f} {b * 1e3:13.3f} {b / a:8.2f} {apart:16.3g}")
    shutil.rmtree(tmp, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--sizes", default="1,100,1000,10000")
    ap.add_argument("--against", type=Path, help="another checkout to time this one against")
    ap.add_argument("--steps", type=int, default=60, help="steps per size with --against")
    a = ap.parse_args()
    sizes = [int(s) for s in a.sizes.split(",")]
    if a.against is not None:
        return against(a.against, sizes, a.steps)
    bank, gaits, targets, terrain = scene(kit())
    res = {n: [] for n in sizes}
    for r in range(a.rounds):
        for n in sizes if r % 2 == 0 else sizes[::-1]:  # alternated
            steps = max(40, min(60, 400_000 // n))
            res[n].append(run(n, steps, bank, gaits, targets, terrain, seed=r))
    print(f"{'chars':>6} {'ms/step med (min-max)':>24} {'us/char-step med (min-max)':>28} "
          f"{'chars/core@60Hz':>15} {'metrics us/char-step':>20} {'kB/char':>8} {'changes':>7} "
          f"{'ms/change':>9}")
    for n in sizes:
        st = np.array([x[0] for x in res[n]])
        me = np.median([x[1] for x in res[n]]) / n * 1e6
        per = st / n * 1e6
        print(f"{n:6d} {np.median(st) * 1e3:9.3f} ({st.min() * 1e3:.3f}-{st.max() * 1e3:.3f})"
              f" {np.median(per):11.2f} ({per.min():.2f}-{per.max():.2f})"
              f" {n * BUDGET / np.median(st):15.0f} {me:20.2f} {res[n][0][2] / 1e3:8.1f}"
              f" {res[n][0][3]:7d} {np.median([x[4] for x in res[n]]) * 1e3:9.3f}")
    print("targets: >= 10,000 characters per core at 60 Hz (<= 1.6 us per character-step); "
          "1 character <= 0.2 ms per step")
    summary = {"rounds": a.rounds}
    for n in sizes:
        st = float(np.median([x[0] for x in res[n]]))
        summary[str(n)] = {"ms_step": round(st * 1e3, 3), "us_char_step": round(st / n * 1e6, 2),
                           "chars_core_60hz": round(n * BUDGET / st), "kb_char":
                           round(res[n][0][2] / 1e3, 1)}
    summary["targets"] = {"us_char_step": 1.6, "one_char_ms": 0.2}
    print("SUMMARY " + json.dumps(summary))


if __name__ == "__main__":
    main()
