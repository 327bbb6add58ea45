"""The crowd driven by speed against the same crowd driven by named gaits (issue 27: "the crowd
benchmark with speed commands instead of named gaits keeps its characters per core").

Run:  python benchmarks/bench_drive.py [--rounds 3] [--sizes 1,100,1000,10000] [--steps 60]
      python benchmarks/bench_drive.py --against /work/main [--rounds 3] [--stages]

The scene is bench_engine.py's (the dog, horse and bear bodies on a bumpy height map, walk,
trot and gallop loops, a quarter of them with a concurrent action). Two peers in the same run,
alternated round by round: **named** — each character changes gait once inside the timed window
by a `gait` command (bench_engine's full path); **driven** — each moves at a speed inside its
gait's band and, at the same moment, is asked for a speed in the neighbouring gait's band, so
that the locomotion model changes its gait itself (`engine.drive`: the model's gait choice,
rates, each leg's stance timing and sweep, every step). CPU time of the step (one core), the
compiled stages in both; the gait changes are planned in Python (`engine.changes.gait_change`)
by the named peer's commands between steps and by the driven peer's `Drive._change_gaits` inside
its step: both are timed apart (the "commands" column) and the ratio is printed without and
with them. Prints per size the step's ms, µs per character-step, characters per core at 60 Hz,
and driven over named; the ``SUMMARY`` line is for run_all.py. With ``--stages``, each
stage's CPU time too (µs per character-step, median over the rounds; each stage's call timed
apart, ~1 µs of clock a call: at one character that is most of it): the drive's `before`
(without the gait changes' planning), the posture (with a driven crowd's `after`, which runs in
its pass), place, legs (with the contacts) and the joint rotations.

``--against CHECKOUT`` runs the same crowds of another checkout in the same process (its
`mkmquad_cli` imported under another name with its own built `_mkmquad_engine`, as
bench_engine.py's ``--against``): per size and round the four crowds (each tree's named and
driven) are stepped in turn, the order rotated step by step so that each crowd takes each place
in it alike (a crowd stepped right after another pays for the other's cache: with the order
only reversed, two identical trees' named crowds differed by ~5%); it prints both trees' rows
and their driven / named ratios side by side.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_engine as be  # noqa: E402

PATTERNS = ("digitigrade", "unguligrade", "plantigrade")  # bench_engine's pattern codes 2, 3, 1


def drive_kit(package: str = "mkmquad_cli") -> SimpleNamespace:
    """What the driven crowd uses of a package (this tree's, or another checkout's)."""
    def mod(name):
        return importlib.import_module(f"{package}.{name}")

    loco = mod("gait.locomotion")
    return SimpleNamespace(Drive=mod("engine.drive").Drive, body_class=loco.body_class,
                           speed_at=loco.speed_at,
                           standing_hip_height=mod("pipelines.repertoire").standing_hip_height)


def scene(package: str = "mkmquad_cli"):
    """bench_engine's scene of a package, with its drive's parts (``sc.d``)."""
    sc = be.scene(be.kit(package))
    sc.d = drive_kit(package)
    return sc


class DrivenRun(be.Run):
    """bench_engine's crowd, driven by speed: each character at a speed inside the band of the
    role its loop plays (walk, trot, gallop: motions 0, 1, 2), asked at its switch time for a
    speed in a neighbouring role's band."""

    def __init__(self, sc, count: int, seed: int, steps: int, compiled: bool = True):
        super().__init__(sc, count, seed, steps, compiled)
        crowd, d = self.crowd, sc.d
        rng = np.random.default_rng(seed + 1000)
        pattern = [PATTERNS[i % 3] for i in range(count)]
        classes = [d.body_class("ungulate" if p == "unguligrade" else "mammal") for p in pattern]
        hip = np.array([d.standing_hip_height(sc.targets[i % 3], pattern[i])
                        for i in range(count)])
        rep = np.tile(np.array([[0], [1], [2]]), (1, count))
        gaits = [sc.gaits[n] for n in be.NAMES]
        self.drive = d.Drive(crowd, hip, np.ones(count), classes, rep, gaits)
        crowd.drive = self.drive
        # in each role's band (Froude numbers), and the one it is asked for at its switch
        bands = np.array([[0.15, 0.35], [0.8, 1.6], [3.0, 5.0]])
        role = crowd.motion.copy()
        fr_now = rng.uniform(bands[role, 0], bands[role, 1])
        nxt = np.where(role == 2, 1, np.where(role == 0, 1, rng.choice([0, 2], count)))
        fr_then = rng.uniform(bands[nxt, 0], bands[nxt, 1])
        self.drive.cruise(slice(None), d.speed_at(fr_now, hip))
        self.speed_then = d.speed_at(fr_then, hip)
        self.asked = np.zeros(count, bool)
        # the gait changes the model asks for are planned in Python inside the step (the
        # compiled drive calls `_change_gaits` only in a step with changes): timed apart, as
        # the named peer's gait commands are
        self.planning_s = 0.0
        plan = self.drive._change_gaits

        def timed(t):
            c0 = time.process_time()
            plan(t)
            self.planning_s += time.process_time() - c0 + be.CLOCK_S

        self.drive._change_gaits = timed
        # warm-up, as bench_engine's for the named peer: the drive's first use packs its
        # tables (`engine.kernel.DriveKernel`, ~0.2 ms: 3 us a step of one character over 60)
        crowd.step(0.0)

    def step(self) -> None:
        before = self.planning_s
        super().step()
        spent = self.planning_s - before
        self.step_cpu[-1] -= spent
        self.command_s += spent

    def commands(self, t: float) -> None:
        t0 = time.process_time()
        due = np.flatnonzero(~self.asked & (self.switch_at <= t))
        for i in due:
            self.drive.set_speed(int(i), float(self.speed_then[i]))
        self.asked[due] = True
        self.command_s += time.process_time() - t0


STAGES = ("before", "posture", "after", "place", "legs", "rotations")


def _timed_stages(run) -> dict:
    """Each stage's CPU time over the run (seconds), by wrapping its call."""
    spent = dict.fromkeys(STAGES, 0.0)
    crowd, drive = run.crowd, getattr(run, "drive", None)
    calls = [(crowd, "_posture", "posture"), (crowd, "_place", "place"),
             (crowd, "_legs", "legs"), (crowd.joint_rotations, "update", "rotations")]
    if drive is not None:
        calls += [(drive, "before", "before"), (drive, "after", "after")]
    for obj, name, stage in calls:
        if obj is None:
            continue
        f = getattr(obj, name)

        def timed(*a, _f=f, _stage=stage, **k):
            c0 = time.process_time()
            out = _f(*a, **k)
            spent[_stage] += time.process_time() - c0 - be.CLOCK_S
            return out

        setattr(obj, name, timed)
    return spent


def measure(sc, cls, count, steps, seed, stages: bool = False) -> dict:
    run = cls(sc, count, seed, steps, True)
    spent = _timed_stages(run) if stages else {}
    for _ in range(steps):
        run.step()
    return _result(run, steps, spent, stages)


def measure_together(crowds: dict, count, steps, seed, stages: bool = False) -> dict:
    """`measure` of each of ``crowds`` ({key: (scene, Run class)}), stepped in turn: the
    order rotated by one each step (each crowd in each place alike)."""
    runs = {key: cls(sc, count, seed, steps, True) for key, (sc, cls) in crowds.items()}
    spent = {key: _timed_stages(run) if stages else {} for key, run in runs.items()}
    keys = list(runs)
    for f in range(steps):
        i = (f + seed) % len(keys)
        for key in keys[i:] + keys[:i]:
            runs[key].step()
    return {key: _result(run, steps, spent[key], stages) for key, run in runs.items()}


def _result(run, steps, spent, stages) -> dict:
    if stages:
        spent["before"] -= getattr(run, "planning_s", 0.0)  # (timed apart: "commands")
    changes = len(run.transitions) + len(getattr(run, "drive", None).transitions
                                         if hasattr(run, "drive") else [])
    step = float(np.mean(run.step_cpu))
    return {"step": step, "commands": run.command_s / steps,
            "full": step + run.command_s / steps, "changes": changes,
            **{k: v / steps for k, v in spent.items()}}


def against_scene(checkout: Path):
    """``checkout``'s scene: its package copied under another name, its own compiled stages
    (bench_engine's `other_kernel`; None: its numpy step)."""
    tmp = Path(tempfile.mkdtemp())
    shutil.copytree(Path(checkout) / "mkmquad_cli", tmp / "mkmquad_against")
    sys.path.insert(0, str(tmp))
    theirs = be.other_kernel(checkout)
    if theirs is not None:
        importlib.import_module("mkmquad_against.engine.kernel").load = lambda: theirs
    return scene("mkmquad_against"), tmp


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--sizes", default="1,100,1000,10000")
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--stages", action="store_true", help="each stage's CPU time too")
    ap.add_argument("--against", type=Path, help="another checkout, in the same process")
    a = ap.parse_args()
    sizes = [int(s) for s in a.sizes.split(",")]
    be.CLOCK_S = be.clock_s()
    sc = scene()
    if a.against is not None:
        against(sc, a, sizes)
        return
    peers = {"named": be.Run, "driven": DrivenRun}
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at start; CPU time "
          "of the step, the compiled stages")
    for cls in peers.values():  # warm-up
        measure(sc, cls, 12, 40, 0)
    res = {(n, p): [] for n in sizes for p in peers}
    for r in range(a.rounds):
        for n in sizes if r % 2 == 0 else sizes[::-1]:
            for p in list(peers) if r % 2 == 0 else list(peers)[::-1]:
                res[n, p].append(measure(sc, peers[p], n, a.steps, r, a.stages))
    print(f"load average {os.getloadavg()[0]:.1f} at the end; {a.rounds} rounds, median "
          "(min-max)")
    print(f"{'chars':>6} {'peer':>7} {'step ms':>22} {'us/char-step':>22} "
          f"{'chars/core@60Hz':>15} {'gait changes':>12} {'commands us/c-s':>15}")
    summary = {"rounds": a.rounds}
    for n in sizes:
        for p in peers:
            rs = res[n, p]
            step = be.stats([x["step"] for x in rs])
            print(f"{n:6d} {p:>7} {be.fmt(step, 1e3, 3):>22} {be.fmt(step, 1e6 / n, 2):>22} "
                  f"{n * be.BUDGET / step[0]:15.0f} {np.median([x['changes'] for x in rs]):12.0f} "
                  f"{np.median([x['commands'] for x in rs]) * 1e6 / n:15.3f}")
        ratio, full = (be.stats([d[k] / m[k] for d, m in zip(res[n, "driven"], res[n, "named"],
                                                             strict=True)])
                       for k in ("step", "full"))
        print(f"{n:6d} driven / named: {be.fmt(ratio, 1, 2)}x the step, "
              f"{be.fmt(full, 1, 2)}x with the gait changes' planning")
        summary[str(n)] = {"driven_over_named": round(ratio[0], 2),
                           "with_planning": round(full[0], 2),
                           "driven_chars_core_60hz": round(n * be.BUDGET / be.stats(
                               [x["step"] for x in res[n, "driven"]])[0])}
    if a.stages:
        print("each stage, us per character-step (median over the rounds):")
        for n in sizes:
            for p in peers:
                print(f"{n:6d} {p:>7} " + "  ".join(
                    f"{k} {np.median([x[k] for x in res[n, p]]) * 1e6 / n:.3f}"
                    for k in STAGES))
    print("SUMMARY " + json.dumps(summary))



def against(sc, a, sizes) -> None:
    """`main` with ``a.against``'s crowds in the same rounds (`measure_together`)."""
    other, tmp = against_scene(a.against)
    trees = {"this": sc, "other": other}
    crowds = {(t, p): (s, cls) for t, s in trees.items()
              for p, cls in (("named", be.Run), ("driven", DrivenRun))}
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at start; this tree "
          f"against {a.against}, the four crowds stepped in turn")
    measure_together(crowds, 12, 40, 0)  # warm-up
    res = {n: [] for n in sizes}
    for r in range(a.rounds):
        for n in sizes if r % 2 == 0 else sizes[::-1]:
            res[n].append(measure_together(crowds, n, a.steps, r, a.stages))
    print(f"load average {os.getloadavg()[0]:.1f} at the end; {a.rounds} rounds, median "
          "(min-max)")
    summary = {"rounds": a.rounds, "against": str(a.against)}
    for n in sizes:
        for t in trees:
            rs = res[n]
            for p in ("named", "driven"):
                step = be.stats([x[t, p]["step"] for x in rs])
                print(f"{n:6d} {t:>5} {p:>7} {be.fmt(step, 1e6 / n, 3):>24} us/char-step "
                      f"{n * be.BUDGET / step[0]:8.0f} chars/core@60Hz")
            ratio, full = (be.stats([x[t, "driven"][k] / x[t, "named"][k] for x in rs])
                           for k in ("step", "full"))
            print(f"{n:6d} {t:>5} driven / named: {be.fmt(ratio, 1, 3)}x the step, "
                  f"{be.fmt(full, 1, 3)}x with the gait changes' planning")
            summary.setdefault(str(n), {})[t] = {"driven_over_named": round(ratio[0], 3),
                                                 "with_planning": round(full[0], 3)}
        if a.stages:
            for t in trees:
                for p in ("named", "driven"):
                    print(f"{n:6d} {t:>5} {p:>7} " + "  ".join(
                        f"{k} {np.median([x[t, p][k] for x in res[n]]) * 1e6 / n:.3f}"
                        for k in STAGES))
    shutil.rmtree(tmp, ignore_errors=True)
    print("SUMMARY " + json.dumps(summary))


if __name__ == "__main__":
    main()
