"""Start-up: `mkmquad --help` and `mkmquad info sample.bvh` against `python -c "import numpy,
pandas"` (the floor any command pays), each a fresh process, in alternated rounds.

Run:  python benchmarks/bench_startup.py [--rounds 7] [--quick]

CPU time of each child (user + system, from the OS) and wall time; the ratios are of the minima
(target <= 1.5). The commands run this checkout's code (``python -m mkmquad_cli``).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import ROOT, SAMPLE, summary  # noqa: E402

COMMANDS = {
    "python -c 'import numpy, pandas'": [sys.executable, "-c", "import numpy, pandas"],
    "mkmquad --help": [sys.executable, "-m", "mkmquad_cli", "--help"],
    "mkmquad info sample.bvh": [sys.executable, "-m", "mkmquad_cli", "info", str(SAMPLE)],
}


def child_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="3 rounds")
    args = ap.parse_args()
    rounds = 3 if args.quick else args.rounds
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cpu = {k: [] for k in COMMANDS}
    wall = {k: [] for k in COMMANDS}
    for _ in range(rounds):
        for name, cmd in COMMANDS.items():
            c0, w0 = child_cpu(), time.perf_counter()
            subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, check=True, cwd=ROOT)
            wall[name].append(time.perf_counter() - w0)
            cpu[name].append(child_cpu() - c0)
    print(f"Start-up, {rounds} alternated rounds (min / median s, spread)")
    for name in COMMANDS:
        c, w = np.array(cpu[name]), np.array(wall[name])
        print(f"  {name:34s} cpu {c.min():6.2f} / {np.median(c):6.2f} s "
              f"±{(c.max() - c.min()) / np.median(c):4.0%}   wall {w.min():6.2f} / "
              f"{np.median(w):6.2f} s")
    base = list(COMMANDS)[0]
    ratios = {}
    for name in list(COMMANDS)[1:]:
        ratios[name] = {"cpu": round(min(cpu[name]) / min(cpu[base]), 2),
                        "wall": round(min(wall[name]) / min(wall[base]), 2)}
        print(f"  {name} / import numpy, pandas: {ratios[name]['cpu']:.2f}x CPU, "
              f"{ratios[name]['wall']:.2f}x wall  (target <= 1.5)")
    summary("bench_startup", rounds=rounds, ratios=ratios)


if __name__ == "__main__":
    main()
