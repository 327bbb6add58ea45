"""Issue 18's fuzz harness at scale: >= 10,000 hostile files over every reader and every class of
attack (`tests/fuzzcases.py`: truncation, flipped bytes, junk, hostile numbers and names, ragged
rows, pickle payloads, size bombs), each read by mkmquad's own `open_input`.

Every case runs in a worker process forked from this one, so a native crash is recorded against
the case that caused it (and a new worker takes over) instead of ending the run. A case passes
when it ends in a correct read (printable names, no infinite position) or a one-line
`MkmquadError`, within the time bound, with no payload run.

    python benchmarks/fuzz.py                 # 10,000 cases, seed 18
    python benchmarks/fuzz.py --cases 20000 --seed 7 --seconds 10

Prints the outcome per reader and class and every failure; exits 1 if any case failed.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tests")]

from fuzzcases import new_tmp, run, seeds, summary  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=18)
    ap.add_argument("--seconds", type=float, default=10.0, help="bound per case")
    args = ap.parse_args()
    tmp = new_tmp()
    t0 = time.perf_counter()

    def progress(i):
        if (i + 1) % 1000 == 0:
            print(f"{i + 1} cases, {time.perf_counter() - t0:.0f} s", file=sys.stderr)

    results = run(seeds(tmp), args.cases, args.seed, tmp, args.seconds, progress)
    print(summary(results))
    fails = [r for r in results if r[2] == "FAIL"]
    counts = {o: sum(r[2] == o for r in results) for o in ("ok", "error", "FAIL")}
    print(f"\n{len(results)} cases in {time.perf_counter() - t0:.0f} s: {counts['ok']} read, "
          f"{counts['error']} clean errors, {counts['FAIL']} failures (seed {args.seed})")
    for r in fails[:50]:
        print("FAIL", *r)
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())
