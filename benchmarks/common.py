"""What every benchmark here shares: alternated rounds, robust statistics, peak RSS in a child
process, the hour-long test files in the formats exporters write, and the summary line that
`run_all.py` collects into README.md.

Rules (benchmarks/README.md): contenders run in alternated rounds (A B C A B C …) so that a drift
of the machine hits all of them alike; each reports min, median and spread ((max - min) /
median) of CPU time (this process and its threads) and of wall time; ratios are taken of the
minima, measured in the same run. Nothing here asserts an absolute time.
"""

from __future__ import annotations

import gc
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

SAMPLE = ROOT / "sample_data" / "dog_D1_009_pace_trot.bvh"


def alternate(contenders: dict, rounds: int) -> dict[str, dict]:
    """Run each ``name -> fn()`` once per round, in turn; per name: cpu and wall lists, stats."""
    times = {name: {"cpu": [], "wall": []} for name in contenders}
    for _ in range(rounds):
        for name, fn in contenders.items():
            gc.collect()
            c0, w0 = time.process_time(), time.perf_counter()
            fn()
            times[name]["wall"].append(time.perf_counter() - w0)
            times[name]["cpu"].append(time.process_time() - c0)
    for t in times.values():
        for kind in ("cpu", "wall"):
            v = np.array(t[kind])
            t[kind + "_min"], t[kind + "_median"] = float(v.min()), float(np.median(v))
            t[kind + "_spread"] = float((v.max() - v.min()) / np.median(v))
    return times


def stat_line(name: str, t: dict, unit_per_s: float | None = None, unit: str = "") -> str:
    """One aligned line: min / median / spread of CPU and wall (and a rate of the CPU min)."""
    rate = f"  {unit_per_s / t['cpu_min']:9.1f} {unit}" if unit_per_s else ""
    return (f"  {name:44s} cpu {t['cpu_min']:7.3f} / {t['cpu_median']:7.3f} s "
            f"±{t['cpu_spread']:4.0%}   wall {t['wall_min']:7.3f} / {t['wall_median']:7.3f} s "
            f"±{t['wall_spread']:4.0%}{rate}")


_RSS_CHILD = """
import json, sys
sys.path.insert(0, sys.argv[1])
def hwm():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024
def rss():
    return int(open("/proc/self/statm").read().split()[1]) * 4096
exec(sys.argv[2])                      # imports and definitions
warm()                                 # the code pages of the libraries, a small input
open("/proc/self/clear_refs", "w").write("5")  # the peak restarts from the resident set now
base = rss()
result = run()
print(json.dumps({"growth": hwm() - base, "base": base}))
"""


def peak_rss_growth(setup: str) -> dict:
    """Peak RSS growth (bytes) of ``run()`` in a fresh process: the kernel's peak resident set
    (VmHWM, reset by /proc/self/clear_refs after ``warm()`` has loaded the libraries' code) less
    the resident set before. ``setup`` is Python source defining ``warm`` and ``run``."""
    out = subprocess.run([sys.executable, "-c", _RSS_CHILD, str(ROOT), setup],
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def rss_now() -> int:
    """The resident set of this process now, in bytes."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def peak_rss() -> int:
    """The peak resident set of this process so far, in bytes."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


# --------------------------------------------------------------------------- test files

#: The layouts exporters write (name -> (separator, row end)): the sample dog file itself has
#: CRLF and a blank at each row's end.
FORMATS = {
    "clean": (" ", "\n"),
    "crlf+trailing blank": (" ", " \r\n"),
    "tabs": ("\t", "\n"),
}


def big_values(frames: int) -> tuple:
    """The sample dog's skeleton and ``frames`` real frames tiled with a little noise (seeded)."""
    from mkmquad_cli import read_bvh

    src = read_bvh(SAMPLE)
    rng = np.random.default_rng(0)
    vals = np.tile(src.values, (-(-frames // src.n_frames), 1))[:frames]
    return src, vals + rng.normal(0, 0.01, vals.shape)


def write_big_bvh(path: Path, frames: int, fmt: str = "clean") -> None:
    """An hour-long (by default) dog BVH in one of `FORMATS`, numbers as ``%.6f``."""
    from mkmquad_cli.io.bvh import bvh_text_header

    src, vals = big_values(frames)
    sep, end = FORMATS[fmt]
    head = bvh_text_header(src.skeleton) + (
        f"MOTION\nFrames: {frames}\nFrame Time: {src.frame_time!r}\n")
    with open(path, "w", newline="") as f:
        f.write(head.replace("\n", "\r\n") if "\r" in end else head)
        np.savetxt(f, vals, fmt="%.6f", delimiter=sep, newline=end)


def tiled_sample(path: Path, frames: int) -> None:
    """The sample file's own bytes (its number format, CRLF, trailing blanks), rows repeated."""
    data = SAMPLE.read_bytes()
    k = data.index(b"\n", data.index(b"Frame Time")) + 1
    head, rows = data[:k], data[k:].splitlines(keepends=True)
    rows = [r for r in rows if r.strip()]
    n0 = head.index(b"Frames:")
    head = head[:n0] + f"Frames:\t{frames}".encode() + head[head.index(b"\r\n", n0):]
    with open(path, "wb") as f:
        f.write(head)
        for start in range(0, frames, len(rows)):
            f.write(b"".join(rows[: min(len(rows), frames - start)]))


def summary(name: str, **figures) -> None:
    """The line `run_all.py` reads: ``SUMMARY <json>``."""
    print("SUMMARY " + json.dumps({"bench": name, **figures}))


class PeakRSS:
    """``with PeakRSS() as p: ...`` then ``p.growth``: the peak resident set during the block
    (the kernel's VmHWM, reset at its start) less the resident set at its start, in bytes."""

    def __enter__(self):
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        self.base = rss_now()
        return self

    def __exit__(self, *exc):
        with open("/proc/self/status") as f:
            hwm = next(int(ln.split()[1]) * 1024 for ln in f if ln.startswith("VmHWM:"))
        self.growth = hwm - self.base
        return False
