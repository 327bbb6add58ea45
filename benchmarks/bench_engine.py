"""The engine's runtime step on the FULL path (issue 19): mixed quadrupeds (the dog, horse and
bear bodies of sample_data/bodies) on a bumpy height map, playing walk, trot and gallop loops,
each changing gait once during the timed window (through the planned transitions of
`pipelines.animate`), a quarter of them with a concurrent action, and the foot-contact metrics
(`engine.quality.quality`, as `animate --metrics` computes them: per character and per
transition) on the recorded feet. One core.

Run:  python benchmarks/bench_engine.py [--rounds 3] [--sizes 1,100,1000,10000]
      python benchmarks/bench_engine.py --profile 1000 [--steps 40] [--numpy]
      python benchmarks/bench_engine.py --against /work/main [--sizes 1,1000] [--rounds 3]
      python benchmarks/bench_engine.py --animate [--against /work/main] [--sizes 100,1000]

Two peers in the same run: the compiled step (`Crowd.kernel`, the extension `_mkmquad_engine`)
and the numpy reference step (``crowd.kernel = None``), on the same scene with the same seeds,
their order alternated from round to round (and the sizes' order too). Times are CPU time (what
one core does: the step runs on one thread, and CPU time counts none of the other processes
of a shared machine), the step's wall time beside it. Per size, the median
and the spread (min–max) over rounds of: the step alone (ms per step), the full path (the step
plus the metrics on the recorded feet, per step: µs per character-step and the characters one
core steps at 60 Hz, N × budget / time), the metrics alone, the gait commands (planned between
steps, per change and spread over the character-steps), the memory per character (the step's
workspace plus the crowd's state arrays); then numpy's time over the compiled one and the
largest difference of their recorded feet (an exact twin prints 0 or rounding). Targets: the
full path at 10,000 characters <= 1.6 us per character-step (>= 10,000 per core at 60 Hz),
one character <= 0.2 ms per step. It ends with the ``SUMMARY`` line `run_all.py` copies.

``--profile N`` runs N characters (the compiled step unless ``--numpy``) and prints cProfile's
top entries of the steps alone (their own time, then cumulative), then of the metrics.

``--against CHECKOUT`` times this tree against another checkout (its `mkmquad_cli` imported
under another name in the same process, with its own compiled stages: its built
`_mkmquad_engine*.so` loaded from its file): the same scene in both, the two crowds stepped in
turn, each step's order alternated, ``--rounds`` runs per size; it prints the ratio of their
median step times per round (median and range), each compiled stage's median time per
character for both trees, the ratio of their metrics on their recorded feet (this tree's
compiled twin and numpy pass against the other's `quality`, alternated, 5 times each), the
characters one core runs at 60 Hz on each tree's full path (its median step plus its metrics
over the run's steps) and how far apart their feet are. Stepped in one process, the two
trees meet the same load: the ratios of a run spread ~1%, where separate processes
alternated spread 10-40% on this shared machine.
"""

from __future__ import annotations

import argparse
import cProfile
import importlib
import inspect
import json
import os
import pstats
import shutil
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

# One thread for OpenBLAS (before numpy loads it): CPU time counts every thread of the
# process, and the step and the metrics run on one; an OpenBLAS worker woken by a matrix
# product spin-waits after it, and its CPU would be counted as theirs (seen once while this
# benchmark ran on the shared machine). The animate runs' processes inherit it.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

FPS = 60.0
BUDGET = 1.0 / FPS
SCENES = ROOT / "sample_data" / "scenarios"
BODIES = ROOT / "sample_data" / "bodies"
NAMES = ("walk", "trot", "gallop")
PEERS = ("compiled", "numpy")


def kit(package: str = "mkmquad_cli") -> SimpleNamespace:
    """What the benchmark uses of a package (this tree's, or another checkout's)."""
    def mod(name):
        return importlib.import_module(f"{package}.{name}")

    rt, animate = mod("engine.runtime"), mod("pipelines.animate")
    return SimpleNamespace(Crowd=rt.Crowd, MotionBank=rt.MotionBank, read_s4d=mod("io.s4d").read_s4d,
                           read_morphology=mod("encode.morphology").read_morphology,
                           HeightMap=mod("engine.terrain").HeightMap, apply=animate._apply,
                           motion_gait=animate.motion_gait, Command=mod("engine.scenario").Command,
                           quality=getattr(mod("engine.quality"), "quality", None))


def scene(k: SimpleNamespace):
    bank = k.MotionBank.of({n: k.read_s4d(SCENES / f) for n, f in zip(NAMES, (
        "walk_loop.s4d", "trot_loop.s4d", "rotary_gallop_loop.s4d"), strict=True)})
    gaits = {n: k.motion_gait(bank, i) for i, n in enumerate(NAMES)}
    targets = [k.read_morphology(BODIES / f"{b}.toml").target for b in ("dog", "horse", "bear")]
    terrain = k.HeightMap(np.random.default_rng(0).normal(0, 0.03, (200, 200)), cell=0.5)
    return SimpleNamespace(k=k, bank=bank, gaits=gaits, targets=targets, terrain=terrain)


class Run:
    """One crowd of the scene: ``count`` characters, seeded; its gait commands apply between
    steps (`commands`), its feet and clamped legs are recorded step by step (`step`)."""

    def __init__(self, sc, count: int, seed: int, steps: int, compiled: bool = True):
        k = sc.k
        rng = np.random.default_rng(seed)
        self.sc, self.count = sc, count
        crowd = self.crowd = k.Crowd.of(
            sc.bank, [sc.targets[i % 3] for i in range(count)], sc.terrain,
            position=np.stack([rng.uniform(0, 50, count), np.zeros(count),
                               rng.uniform(0, 50, count)]))
        self.compiled = compiled
        if not compiled:
            crowd.kernel = None
        crowd.pattern[:] = [(2, 3, 1)[i % 3] for i in range(count)]
        self.started = np.ones(count, bool)
        first = rng.integers(0, 3, count)
        crowd.motion[:], crowd.phase[:] = first, rng.uniform(0, 60, count)
        # each changes gait once inside the timed window; a quarter play a second motion along
        self.switch_at = rng.uniform(0.1, 0.6, count)
        self.order = np.argsort(self.switch_at, kind="stable")
        self.target = (first + rng.integers(1, 3, count)) % 3
        for i in range(0, count, 4):
            crowd.add_action(i, int((first[i] + 1) % 3), 0.0)
        self.transitions: list = []
        self.done = 0
        self.feet = np.empty((steps, 3, 4, count))
        self.ground = np.empty((steps, 4, count))  # the terrain under each tip (the contacts')
        self.clamped = np.empty((steps, 4, count), bool)
        self.f = 0
        self.step_s: list = []  # wall
        self.step_cpu: list = []
        self.command_s = 0.0  # CPU
        crowd.step(0.0)  # warm-up: the workspace is allocated by the first steps

    def commands(self, t: float) -> None:
        k, sc = self.sc.k, self.sc
        t0 = time.process_time()
        while self.done < self.count and self.switch_at[self.order[self.done]] <= t:
            i = int(self.order[self.done])
            k.apply(k.Command(t, str(i), "gait", NAMES[self.target[i]]), i, t, self.crowd,
                    sc.bank, NAMES, sc.gaits, self.started, self.transitions)
            self.done += 1
        self.command_s += time.process_time() - t0

    def step(self) -> None:
        self.f += 1
        t = self.f / FPS
        self.commands(t)
        c0 = time.process_time()
        t0 = time.perf_counter()
        pose = self.crowd.step(t)
        t1 = time.perf_counter()
        self.step_cpu.append(time.process_time() - c0 - CLOCK_S)
        self.step_s.append(t1 - t0)
        self.feet[self.f - 1], self.clamped[self.f - 1] = pose.extremity, pose.clamped
        self.ground[self.f - 1] = self.crowd.contacts.tip_ground

    def metrics(self, compiled: bool | None = None, heights: bool = True) -> dict:
        """`animate --metrics`'s foot figures of the recorded feet (per character and per
        transition): by the compiled twin with the compiled step, else numpy's pass (a
        checkout whose `quality` has no choice: its own); with ``heights``, from the terrain
        under the tips as the step found it (where `quality` takes it)."""
        crowd, quality = self.crowd, self.sc.k.quality
        compiled = self.compiled if compiled is None else compiled
        params = inspect.signature(quality).parameters
        kw = {} if "kernel" not in params else ({} if compiled else {"kernel": None})
        if heights and "heights" in params:  # the terrain under the tips, as the step found it
            kw["heights"] = self.ground[:self.f]
        return quality(self.feet[:self.f], crowd.upper + crowd.distal, self.sc.terrain, BUDGET,
                       self.clamped[:self.f], [str(i) for i in range(self.count)],
                       self.transitions, **kw)

    @property
    def bytes_per_char(self) -> float:
        crowd = self.crowd
        state = sum(v.nbytes for v in vars(crowd).values() if isinstance(v, np.ndarray))
        state += sum(v.nbytes for v in vars(crowd.contacts).values()
                     if isinstance(v, np.ndarray))
        return (crowd.workspace_bytes + state) / self.count


def clock_s(n: int = 2000) -> float:
    """What `Run.step`'s CPU bracket costs by itself (process_time is a system call, ~1 us:
    subtracted from each step's CPU time)."""
    spent = []
    for _ in range(n):
        c0 = time.process_time()
        time.perf_counter()
        time.perf_counter()
        spent.append(time.process_time() - c0)
    return float(np.median(spent))


CLOCK_S = 0.0


def measure(sc, count: int, steps: int, seed: int, compiled: bool) -> dict:
    """One timed run, seconds per step: the step alone (CPU, and wall), the metrics (CPU and
    wall) and the commands (CPU)."""
    run = Run(sc, count, seed, steps, compiled)
    for _ in range(steps):
        run.step()
    c0, t0 = time.process_time(), time.perf_counter()
    run.metrics()
    metrics_wall = (time.perf_counter() - t0) / steps
    metrics_s = (time.process_time() - c0) / steps
    return {"step": float(np.mean(run.step_cpu)), "wall": float(np.mean(run.step_s)),
            "median_wall": float(np.median(run.step_s)), "metrics": metrics_s,
            "metrics_wall": metrics_wall,
            "commands": run.command_s / steps, "changes": len(run.transitions),
            "per_change": run.command_s / max(len(run.transitions), 1),
            "bytes": run.bytes_per_char, "feet": run.feet}


def stats(values) -> tuple[float, float, float]:
    v = np.asarray(values, float)
    return float(np.median(v)), float(v.min()), float(v.max())


def fmt(s: tuple, scale: float, digits: int) -> str:
    return f"{s[0] * scale:.{digits}f} ({s[1] * scale:.{digits}f}-{s[2] * scale:.{digits}f})"


def bench(sizes, rounds: int, steps: int) -> None:
    global CLOCK_S
    CLOCK_S = clock_s()
    sc = scene(kit())
    kernel = sc.k.Crowd.of(sc.bank, sc.targets[:1], sc.terrain).kernel
    peers = PEERS if kernel is not None else ("numpy",)
    print(f"compiled step: {'_mkmquad_engine ' + kernel.__file__ if kernel else 'NOT BUILT'}"
          f"; {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at start")
    for p in peers:  # warm-up: the transition plans' caches, the first workspaces
        measure(sc, 12, 40, seed=rounds, compiled=p == "compiled")
    res = {(n, p): [] for n in sizes for p in peers}
    apart = dict.fromkeys(sizes, 0.0)
    for r in range(rounds):
        for n in sizes if r % 2 == 0 else sizes[::-1]:  # alternated
            feet = {}
            for p in peers if r % 2 == 0 else peers[::-1]:
                m = measure(sc, n, steps, seed=r, compiled=p == "compiled")
                feet[p] = m.pop("feet")
                res[n, p].append(m)
            if len(feet) == 2:
                apart[n] = max(apart[n], float(np.abs(feet["compiled"] - feet["numpy"]).max()))
    print(f"load average {os.getloadavg()[0]:.1f} at the end; {rounds} rounds, median "
          f"(min-max) over rounds; CPU time (one core's work: the step is one thread; "
          f"{CLOCK_S * 1e6:.2f} us of clock per step taken off) but the wall columns")
    summary: dict = {"rounds": rounds, "compiled": kernel is not None}
    for p in peers:
        print(f"\n{p} step:")
        print(f"{'chars':>6} {'step ms':>22} {'wall: mean':>10} {'median':>7} "
              f"{'step us/char-step':>22} {'full us/char-step':>24} {'chars/core@60Hz':>15} "
              f"{'metrics us/c-s':>14} {'commands us/c-s':>15} {'ms/change':>9} "
              f"{'kB/char':>7}")
        for n in sizes:
            rs = res[n, p]
            step = stats([x["step"] for x in rs])
            full = stats([x["step"] + x["metrics"] for x in rs])
            met = stats([x["metrics"] for x in rs])
            com = stats([x["commands"] for x in rs])
            print(f"{n:6d} {fmt(step, 1e3, 3):>22} "
                  f"{np.median([x['wall'] for x in rs]) * 1e3:10.3f} "
                  f"{np.median([x['median_wall'] for x in rs]) * 1e3:7.3f} "
                  f"{fmt(step, 1e6 / n, 2):>22} "
                  f"{fmt(full, 1e6 / n, 2):>24} {n * BUDGET / full[0]:15.0f} "
                  f"{met[0] * 1e6 / n:14.3f} {com[0] * 1e6 / n:15.3f} "
                  f"{np.median([x['per_change'] for x in rs]) * 1e3:9.3f} "
                  f"{rs[0]['bytes'] / 1e3:7.1f}")
            if p == peers[0]:
                summary[str(n)] = {"ms_step": round(step[0] * 1e3, 3),
                                   "ms_step_wall": round(float(np.median(
                                       [x["wall"] for x in rs])) * 1e3, 3),
                                   "ms_full": round(full[0] * 1e3, 3),
                                   "us_char_step": round(full[0] / n * 1e6, 2),
                                   "us_char_step_alone": round(step[0] / n * 1e6, 2),
                                   "metrics_us_char_step": round(met[0] / n * 1e6, 3),
                                   "chars_core_60hz": round(n * BUDGET / full[0]),
                                   "kb_char": round(rs[0]["bytes"] / 1e3, 1)}
    if len(peers) == 2:
        print("\nnumpy step / compiled step (per round, median (min-max)), and the feet of the "
              "two (max |difference|, m):")
        for n in sizes:
            ratio = stats([a["step"] / b["step"] for a, b in zip(res[n, "numpy"],
                                                                 res[n, "compiled"], strict=True)])
            print(f"{n:6d} {fmt(ratio, 1, 2)}x   feet apart {apart[n]:.3g}")
            summary[str(n)].update(numpy_over_compiled=round(ratio[0], 2),
                                   feet_apart=float(f"{apart[n]:.3g}"))
    one = summary.get("1", {}).get("ms_full")
    big = summary.get("10000", {}).get("us_char_step")
    print("\ntargets (full path: the step plus the metrics): 1 character <= 0.2 ms per step "
          f"({'met' if one is not None and one <= 0.2 else 'missed'}: {one} ms); 10,000 "
          f"characters <= 1.6 us per character-step, >= 10,000 per core at 60 Hz "
          f"({'met' if big is not None and big <= 1.6 else 'missed'}: {big} us)")
    summary["targets"] = {"us_char_step": 1.6, "one_char_ms": 0.2}
    print("SUMMARY " + json.dumps(summary))


def profile(n: int, steps: int, compiled: bool, top: int = 25) -> None:
    """cProfile of the steps alone at ``n`` characters, then of the metrics."""
    sc = scene(kit())
    run = Run(sc, n, 0, steps, compiled)
    print(f"{n} characters, {steps} steps, the "
          f"{'compiled' if run.crowd.kernel is not None else 'numpy'} step")
    prof = cProfile.Profile()
    for _ in range(steps):
        run.f += 1
        t = run.f / FPS
        run.commands(t)
        prof.enable()
        pose = run.crowd.step(t)
        prof.disable()
        run.feet[run.f - 1], run.clamped[run.f - 1] = pose.extremity, pose.clamped
        run.ground[run.f - 1] = run.crowd.contacts.tip_ground
    st = pstats.Stats(prof)
    total = sum(v[2] for v in st.stats.values())
    print(f"the step: {total / steps * 1e3:.3f} ms per step under the profiler; own time, "
          "share of the step:")
    for (file, line, func), v in sorted(st.stats.items(), key=lambda kv: -kv[1][2])[:12]:
        where = func if file == "~" else f"{Path(file).name}:{line}({func})"
        print(f"  {v[2] / total:6.1%}  {v[2] / steps * 1e3:8.3f} ms  {where}")
    for key in ("tottime", "cumulative"):
        print(f"\n== the step, by {key}")
        pstats.Stats(prof).sort_stats(key).print_stats(top)
    prof = cProfile.Profile()
    prof.runcall(run.metrics)
    print("\n== the metrics, by tottime")
    pstats.Stats(prof).sort_stats("tottime").print_stats(12)


def other_kernel(checkout: Path):
    """``checkout``'s own compiled step (its built `_mkmquad_engine*.so`, loaded from its file:
    a module of the same name from another file is another module), or None if it has none."""
    import importlib.util

    built = sorted(Path(checkout).glob("_mkmquad_engine*.so"))
    if not built:
        return None
    import _mkmquad_engine as ours  # (loading theirs puts it in sys.modules: put ours back)

    spec = importlib.util.spec_from_file_location("_mkmquad_engine", built[0])
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sys.modules["_mkmquad_engine"] = ours
    return module


class StageTimes:
    """A compiled module whose stages are timed (CPU, per call), for a crowd's ``kernel``."""

    def __init__(self, module):
        self._module, self.spent = module, {}

    def __getattr__(self, name):
        f = getattr(self._module, name)
        if name == "binding" or not callable(f):
            return f
        spent = self.spent.setdefault(name, [])

        def timed(*args):
            c0 = time.process_time()
            out = f(*args)
            spent.append(time.process_time() - c0 - CLOCK_S / 2)
            return out
        return timed


def against(checkout: Path, sizes, steps: int, compiled: bool, rounds: int = 1) -> None:
    """This tree's step and metrics against ``checkout``'s, in one process, alternated (CPU
    times): each tree's Python with its own compiled stages (``checkout``'s built module
    loaded from its file), ``rounds`` runs per size (seeds 0, 1, ...), the sizes' order and
    each step's order alternated; the stages timed one by one."""
    global CLOCK_S
    CLOCK_S = clock_s()
    tmp = Path(tempfile.mkdtemp())
    shutil.copytree(Path(checkout) / "mkmquad_cli", tmp / "mkmquad_against")
    sys.path.insert(0, str(tmp))
    theirs = other_kernel(checkout) if compiled else None
    k_other = kit("mkmquad_against")
    if theirs is not None:  # the other tree's crowds and metrics use its own C stages
        importlib.import_module("mkmquad_against.engine.kernel").load = lambda: theirs
    scenes = {"this": scene(kit()), "other": scene(k_other)}
    # both trees' metrics get the same inputs: the step's terrain heights only if both take them
    same_inputs = all("heights" in inspect.signature(sc.k.quality).parameters
                      for sc in scenes.values())
    where = theirs.__file__ if theirs is not None else "this tree's (it has none built)"
    mine = scenes["this"].k.Crowd.of(scenes["this"].bank, scenes["this"].targets[:1],
                                     scenes["this"].terrain).kernel
    print(f"load average {os.getloadavg()[0]:.1f}; CPU times; compiled stages: this tree's "
          f"{mine.__file__ if mine is not None else None}, the other's {where}")
    res: dict = {}
    for r in range(rounds):
        for n in sizes if r % 2 == 0 else sizes[::-1]:
            runs = {name: Run(sc, n, r, steps, compiled) for name, sc in scenes.items()}
            for run in runs.values():
                if run.crowd.kernel is not None:
                    run.crowd.kernel = StageTimes(run.crowd.kernel)
            for f in range(steps):
                for name in list(runs) if (f + r) % 2 else list(runs)[::-1]:
                    runs[name].step()
            res.setdefault(n, []).append(runs)
    print(f"load average {os.getloadavg()[0]:.1f} at the end; {rounds} round(s): median "
          "(min-max) over rounds of each run's median step; the speed-up per round")
    print(f"{'chars':>6} {'this ms/step':>22} {'other ms/step':>22} {'speed-up':>18} "
          f"{'metrics ms: this compiled':>25} {'this numpy':>10} {'other':>9} "
          f"{'speed-ups':>13} {'chars/core@60Hz: this':>21} {'other':>6} "
          f"{'feet apart (max)':>16}")
    for n in sizes:
        a = [np.median(runs["this"].step_cpu) for runs in res[n]]
        b = [np.median(runs["other"].step_cpu) for runs in res[n]]
        ratio = stats([y / x for x, y in zip(a, b, strict=True)])
        runs = res[n][-1]
        # the metrics of each tree on its own recorded feet, alternated: this tree's compiled
        # twin and numpy pass, the other's quality()
        met = {("this", True): [], ("this", False): [], ("other", None): []}
        for r in range(5):
            for who, comp in list(met) if r % 2 else list(met)[::-1]:
                t0 = time.process_time()
                runs[who].metrics(comp, heights=same_inputs)
                met[who, comp].append(time.process_time() - t0)
        mc, mn, mo = (float(np.median(v)) for v in met.values())
        apart = max(float(np.abs(rs["this"].feet - rs["other"].feet).max()) for rs in res[n])
        # the full path (the median step plus the metrics spread over the run's steps), as
        # `bench`'s column
        core = [n * BUDGET / (stats(x)[0] + m / steps) for x, m in ((a, mc), (b, mo))]
        print(f"{n:6d} {fmt(stats(a), 1e3, 3):>22} {fmt(stats(b), 1e3, 3):>22} "
              f"{fmt(ratio, 1, 3):>18} {mc * 1e3:25.2f} {mn * 1e3:10.2f} {mo * 1e3:9.2f} "
              f"{mo / mc:6.1f} {mo / mn:6.1f} {core[0]:21.0f} {core[1]:6.0f} {apart:16.3g}")
        for who in ("this", "other"):  # each stage's median call, us per character
            spent = [rs[who].crowd.kernel.spent for rs in res[n]
                     if isinstance(rs[who].crowd.kernel, StageTimes)]
            if spent:
                names = sorted(spent[0])
                print(f"{'':6} {who:>5} stages, us per character: " + ", ".join(
                    f"{k} {np.median([np.median(s[k]) for s in spent]) / n * 1e6:.3f}"
                    for k in names))
    shutil.rmtree(tmp, ignore_errors=True)


def animate_bench(sizes, rounds: int, seconds: float, against: Path | None) -> None:
    """`mkmquad animate` end to end on the benchmark's crowd as a scenario file
    (benchmarks/crowd_scene.py): read, load and step it, write one BVH per character (and,
    for this tree, one .glb of the crowd), each run in a fresh process (benchmarks/
    animate_once.py, imports not counted), this tree's and ``against``'s alternated; CPU
    time (user + system) per character-frame and the characters one core animates at 60 Hz
    (1e6 / (60 × µs per character-frame)), the wall time beside it (it counts the files'
    fsync)."""
    import subprocess

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from crowd_scene import write_crowd

    tmp = Path(tempfile.mkdtemp())
    trees = {"this": ROOT} | ({"other": Path(against).resolve()} if against else {})
    peers = [("this", ".bvh"), ("this", ".glb")] + ([("other", ".bvh")] if against else [])
    res: dict = {}
    print(f"load average {os.getloadavg()[0]:.1f} at start; {rounds} rounds, {seconds:g} s "
          f"of frames at 60 Hz; this tree {ROOT}" + (f", other {trees['other']}" if against
                                                      else ""))
    for r in range(rounds):
        for n in sizes if r % 2 == 0 else sizes[::-1]:
            scene = write_crowd(tmp / f"scene_{n}", n, seconds, seed=r)
            for tree, suffix in peers if r % 2 == 0 else peers[::-1]:
                folder = tmp / f"out_{tree}_{n}_{suffix[1:]}"
                shutil.rmtree(folder, ignore_errors=True)
                folder.mkdir()
                env = dict(os.environ, PYTHONPATH=str(trees[tree]))
                env.pop("MKMQUAD_ENGINE", None)
                run = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "animate_once.py"),
                                      str(scene), str(folder / f"crowd{suffix}")], env=env,
                                     capture_output=True, text=True, check=True)
                res.setdefault((n, tree, suffix), []).append(json.loads(
                    run.stdout.strip().splitlines()[-1]))
                shutil.rmtree(folder, ignore_errors=True)
    print(f"load average {os.getloadavg()[0]:.1f} at the end; median (min-max) over rounds, "
          "us per character-frame")
    print(f"{'chars':>6} {'tree':>6} {'out':>4} {'animate (load+step)':>22} {'write':>22} "
          f"{'total':>22} {'chars/core@60Hz':>15} {'wall total':>10} {'MB out':>7}")
    summary: dict = {"seconds": seconds, "rounds": rounds}
    for n in sizes:
        for tree, suffix in peers:
            rs = res[n, tree, suffix]
            cf = rs[0]["characters"] * rs[0]["frames"]
            an = stats([x["animate_cpu"] for x in rs])
            wr = stats([x["write_cpu"] for x in rs])
            tot = stats([x["animate_cpu"] + x["write_cpu"] for x in rs])
            wall = np.median([x["animate_wall"] + x["write_wall"] for x in rs])
            per_core = 1e6 / (60.0 * tot[0] / cf * 1e6)
            print(f"{n:6d} {tree:>6} {suffix[1:]:>4} {fmt(an, 1e6 / cf, 2):>22} "
                  f"{fmt(wr, 1e6 / cf, 2):>22} {fmt(tot, 1e6 / cf, 2):>22} {per_core:15.0f} "
                  f"{wall / cf * 1e6:10.2f} {rs[0]['bytes'] / 1e6:7.1f}")
            summary[f"{n}_{tree}_{suffix[1:]}"] = {
                "us_char_frame": round(tot[0] / cf * 1e6, 2),
                "animate_us": round(an[0] / cf * 1e6, 2), "write_us": round(wr[0] / cf * 1e6, 2),
                "chars_core_60hz": round(per_core)}
        if against:
            ratio = stats([(b["animate_cpu"] + b["write_cpu"]) / (a["animate_cpu"] + a["write_cpu"])
                           for a, b in zip(res[n, "this", ".bvh"], res[n, "other", ".bvh"],
                                           strict=True)])
            print(f"{n:6d} other / this (BVH, per round): {fmt(ratio, 1, 1)}x")
            summary[f"{n}_other_over_this"] = round(ratio[0], 1)
    print("target: animate end to end >= 2,000 characters per core at 60 Hz")
    print("ANIMATE " + json.dumps(summary))
    shutil.rmtree(tmp, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--sizes", default="1,100,1000,10000")
    ap.add_argument("--against", type=Path, help="another checkout to time this one against")
    ap.add_argument("--steps", type=int, default=60, help="steps timed per run (1 s at 60 Hz)")
    ap.add_argument("--profile", type=int, metavar="N", help="cProfile the step at N characters")
    ap.add_argument("--numpy", action="store_true",
                    help="--profile and --against: the numpy step (crowd.kernel = None)")
    ap.add_argument("--animate", action="store_true",
                    help="mkmquad animate end to end (scenario to BVH and glb files) on the "
                         "crowd; with --against, that checkout's animate (BVH) alternated")
    ap.add_argument("--seconds", type=float, default=1.0, help="--animate: the run's length")
    a = ap.parse_args()
    sizes = [int(s) for s in a.sizes.split(",")]
    if a.animate:
        return animate_bench(sizes, a.rounds, a.seconds, a.against)
    if a.profile is not None:
        return profile(a.profile, a.steps, not a.numpy)
    if a.against is not None:
        return against(a.against, sizes, a.steps, not a.numpy, a.rounds)
    bench(sizes, a.rounds, a.steps)


if __name__ == "__main__":
    main()
