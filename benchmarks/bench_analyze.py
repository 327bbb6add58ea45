"""What `analyze` costs on the bundled sample, in CPU time, step by step, against the bare imports
of numpy + pandas + pyplot (target <= 1.5x) and `detect` on the same file, in the same run
(rounds alternated: detect, analyze, the imports, ...).

Run:  python benchmarks/bench_analyze.py [--rounds 3] [--against CHECKOUT]

Each command runs in a fresh interpreter (imports included, as a user meets them); CPU time is
user + system of the child (resource.getrusage). Beside them, in the same alternated rounds:
``python -c "import numpy, pandas, matplotlib.pyplot"`` (the bare imports the target is set
against) and the imports alone of what analyze imports (the CLI, matplotlib, the detection and
report pipelines: the floor under any analyze); with --against, the same analyze run from
another checkout (e.g. /work/main) for a ratio. Then one in-process run prints where analyze's own time
goes (detect, classify, each figure, the report pages), its imports excluded.
Each checkout's modules are compiled to bytecode first, as an install does (numpy, pandas and
matplotlib are): with PYTHONDONTWRITEBYTECODE set, a worktree's ~90 modules would otherwise be
compiled again in every process (~0.17 s of CPU that no user pays).
Figures: each is laid out once (fixed margins, no tight_layout, no bbox_inches="tight") and
written as a palette PNG (plot/common.py).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = ROOT / "sample_data" / "dog_D1_009_pace_trot.bvh"


BARE = "import numpy, pandas, matplotlib.pyplot"
NO_PANDAS = "import numpy, matplotlib.pyplot"
IMPORTS = ("import mkmquad_cli.cli.app, mkmquad_cli.pipelines.analyze, "
           "mkmquad_cli.pipelines.report, mkmquad_cli.pipelines.viewer, mkmquad_cli.plot")


def compile_bytecode(root: Path) -> None:
    """``root``'s package compiled to ``__pycache__`` (what ``pip install`` does)."""
    import compileall

    compileall.compile_dir(root / "mkmquad_cli", quiet=1)


def child_cpu(args: list[str], root: Path = ROOT, module: bool = True) -> float:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    env = dict(os.environ, PYTHONPATH=str(root))
    cmd = [sys.executable, "-m", "mkmquad_cli", *args] if module else [sys.executable, *args]
    subprocess.run(cmd, check=True, env=env, cwd=root,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def steps(out: Path) -> tuple[list[tuple[str, float]], list]:
    """CPU seconds of analyze's steps in this process, and the layout (size, axes' grid
    positions) of every PNG figure it drew."""
    sys.path.insert(0, str(ROOT))
    from mkmquad_cli import plot  # noqa: F401  (imports apart)
    from mkmquad_cli.detect.limb_map import find_limb_map
    from mkmquad_cli.io.tracks import TrackOptions
    from mkmquad_cli.pipelines.analyze import run_analyze
    from mkmquad_cli.pipelines.load import load
    from mkmquad_cli.plot import common

    layouts, write_png = [], common._write_png

    def recorded(fig, path, dpi):
        layouts.append((tuple(fig.get_size_inches()), [ax.get_position().bounds
                                                       for ax in fig.axes]))
        write_png(fig, path, dpi)

    common._write_png = recorded
    t0 = time.process_time()
    src = load(SAMPLE, TrackOptions(), None)
    lm = find_limb_map(src.points)
    marks = [("reading", t0)]
    try:
        run_analyze(src, lm, out, progress=lambda s: marks.append((s, time.process_time())),
                    formats=("html", "md", "pdf"))
    finally:
        common._write_png = write_png
    marks.append(("end", time.process_time()))
    return [(a[0], b[1] - a[1]) for a, b in zip(marks, marks[1:], strict=False)], layouts


def empty_figures(layouts: list, rounds: int = 3) -> float:
    """CPU seconds to create and draw (Agg, the report's dpi) figures of these sizes with their
    axes where they were, and nothing in them: matplotlib's floor under analyze's figures."""
    import matplotlib.pyplot as plt

    from mkmquad_cli.plot.common import DPI

    best = float("inf")
    for _ in range(rounds):
        t0 = time.process_time()
        for size, boxes in layouts:
            fig = plt.figure(figsize=size, dpi=DPI)
            for box in boxes:
                fig.add_axes(box)
            fig.canvas.draw()
            plt.close(fig)
        best = min(best, time.process_time() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--against", type=Path, help="another checkout: its analyze, alternated")
    args = ap.parse_args()
    for root in (ROOT, args.against):
        if root is not None:
            compile_bytecode(root)
    with tempfile.TemporaryDirectory() as tmp:
        det, ana, imp, bare, nopd, other = [], [], [], [], [], []
        for r in range(args.rounds):
            det.append(child_cpu(["detect", str(SAMPLE), "--json"]))
            ana.append(child_cpu(["analyze", str(SAMPLE), "-o", f"{tmp}/a{r}"]))
            bare.append(child_cpu(["-c", BARE], module=False))
            nopd.append(child_cpu(["-c", NO_PANDAS], module=False))
            imp.append(child_cpu(["-c", IMPORTS], module=False))
            if args.against:
                other.append(child_cpu(["analyze", str(SAMPLE), "-o", f"{tmp}/b{r}"],
                                       root=args.against))
        print(f"CPU time over {args.rounds} alternated rounds (fresh interpreter each):")
        rows = [("detect --json", det), ("analyze (html+md)", ana),
                ("numpy+pandas+pyplot", bare), ("numpy+pyplot", nopd),
                ("analyze's imports", imp)]
        if other:
            rows.append((f"analyze ({args.against.name})", other))
        for name, v in rows:
            print(f"  {name:20s} min {min(v):6.2f} s  median {statistics.median(v):6.2f} s  "
                  f"spread {max(v) - min(v):5.2f} s")
        per_round = [a / b for a, b in zip(ana, bare, strict=True)]
        print(f"  analyze / bare imports of numpy, pandas, pyplot: {min(ana) / min(bare):.2f}x "
              f"min over min, {statistics.median(per_round):.2f}x the median of the rounds' "
              f"ratios ({min(per_round):.2f}-{max(per_round):.2f}; target <= 1.5); its own "
              "imports alone "
              f"{min(imp) / min(bare):.2f}x; pandas' import {min(bare) - min(nopd):.2f} s "
              "(in the peer only: analyze writes its tables without pandas)")
        print(f"  analyze / detect: {min(ana) / min(det):.2f}x; analyze's own work "
              f"past its imports: {min(ana) - min(imp):.2f} s")
        if other:
            theirs = [a / b for a, b in zip(other, bare, strict=True)]
            print(f"  analyze / analyze at {args.against}: {min(ana) / min(other):.2f}x; "
                  f"theirs / the bare imports: {statistics.median(theirs):.2f}x the median of "
                  f"the rounds' ratios ({min(theirs):.2f}-{max(theirs):.2f})")
        print("\nanalyze in process, by step (CPU s; imports excluded; html+md+pdf):")
        parts, layouts = steps(Path(tmp) / "steps")
        for name, t in parts:
            print(f"  {name:28s} {t:6.2f}")
        figs = sum(t for n, t in parts if n.startswith("figure"))
        total = sum(t for _, t in parts)
        print(f"  {'total':28s} {total:6.2f}   (figures {figs / total:.0%})")
        floor = empty_figures(layouts)
        n_axes = sum(len(b) for _, b in layouts)
        print(f"  the same {len(layouts)} figures empty ({n_axes} axes where they are, nothing in "
              f"them), created and drawn: {floor:.2f} s = {floor / min(bare):.2f}x the bare "
              "imports: matplotlib's floor under analyze's figures")
        print("SUMMARY " + json.dumps({
            "bench": "analyze", "analyze_cpu_s": round(min(ana), 2),
            "bare_imports_cpu_s": round(min(bare), 2),
            "pandas_import_cpu_s": round(min(bare) - min(nopd), 2),
            "analyze_over_bare_imports": round(min(ana) / min(bare), 2),
            "analyze_over_bare_median": round(statistics.median(per_round), 2),
            "analyze_over_bare_range": [round(min(per_round), 2), round(max(per_round), 2)],
            "own_imports_over_bare": round(min(imp) / min(bare), 2),
            "detect_cpu_s": round(min(det), 2), "analyze_over_detect": round(min(ana) / min(det), 2),
            "figures_share": round(figs / total, 2),
            "empty_figures_over_bare": round(floor / min(bare), 2), "target": 1.5,
            **({"against_over_bare_median": round(statistics.median(
                [a / b for a, b in zip(other, bare, strict=True)]), 2)} if other else {})}))


if __name__ == "__main__":
    main()
