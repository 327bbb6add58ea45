"""BVH parse and forward kinematics against their peers, like for like, in alternated rounds.

Run:  python benchmarks/bench_io.py [--frames 200000] [--rounds 5] [--quick]
      (peers: numpy, pandas and pyarrow come with the project; `pip install ".[bench]"` adds
      bvh, bvhio and upc-pymotion, timed on a slice where they are slow)

Parse. The same numbers in the layouts exporters write: clean (``np.savetxt``), CRLF with a
blank at each row's end (as the sample dog file), tab-separated, and the sample file's own bytes
tiled to the same length. Each peer reads the value table of the same file as its docs say, told
what it needs (rows to skip, the separator, the columns to keep); mkmquad reads the whole file
(hierarchy, checks and all):
  * pandas ``read_csv(engine="c", na_filter=False, dtype=float64)``, the options the project's
    old parser used, the separator given, ``usecols`` for the value columns;
  * ``np.loadtxt`` (whitespace-separated, its default);
  * ``pyarrow.csv.read_csv`` on one thread (``use_threads=False``), then one 2-D array.
The ratio is mkmquad's minimum against the fastest peer's, by CPU time (all threads of the
process) and by wall time: mkmquad's reader runs Arrow's parser on its threads (2 cores here),
the peers as given. Peak RSS growth of a parse is measured in a fresh process.

FK. The compiled kernel against the numpy path, which is today's FK unchanged (so "today's rate"
is measured in the same run), and against pymotion (``euler -> quaternions -> fk``).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import (  # noqa: E402
    FORMATS,
    alternate,
    peak_rss_growth,
    stat_line,
    summary,
    tiled_sample,
    write_big_bvh,
)

from mkmquad_cli import read_bvh  # noqa: E402
from mkmquad_cli.core.kinematics import _compiled, forward_kinematics  # noqa: E402


def header_lines(path: Path) -> int:
    with open(path, "rb") as f:
        head = f.read(1 << 20)
    k = head.index(b"\n", head.index(b"Frame Time")) + 1
    return head[:k].count(b"\n")


def peers(path: Path, n_channels: int, sep: str) -> dict:
    import pandas as pd
    import pyarrow as pa
    import pyarrow.csv as pacsv

    skip = header_lines(path)

    def pandas_c():
        return pd.read_csv(path, skiprows=skip, header=None, sep=sep, engine="c",
                           dtype=np.float64, na_filter=False,
                           usecols=range(n_channels)).to_numpy()

    def loadtxt():
        return np.loadtxt(path, skiprows=skip, dtype=np.float64)

    def arrow_one_thread():
        names = [f"f{k}" for k in range(n_channels)]
        table = pacsv.read_csv(
            path,
            read_options=pacsv.ReadOptions(skip_rows=skip, autogenerate_column_names=True,
                                           use_threads=False),
            parse_options=pacsv.ParseOptions(delimiter=sep),
            convert_options=pacsv.ConvertOptions(
                include_columns=names, column_types={c: pa.float64() for c in names}),
        )
        return np.column_stack([c.to_numpy() for c in table.columns])

    return {"pandas read_csv (C, na_filter=False)": pandas_c, "np.loadtxt": loadtxt,
            "pyarrow.csv one thread": arrow_one_thread}


def bench_parse(tmp: Path, frames: int, rounds: int) -> dict:
    files = {}
    for fmt in FORMATS:
        files[fmt] = tmp / f"{fmt.replace('+', '_').replace(' ', '_')}.bvh"
        write_big_bvh(files[fmt], frames, fmt)
    files["sample file tiled"] = tmp / "sample_tiled.bvh"
    tiled_sample(files["sample file tiled"], frames)
    out = {}
    for fmt, path in files.items():
        m = read_bvh(path)
        sep = "\t" if fmt == "tabs" else " "
        contenders = {"mkmquad read_bvh (whole file)": lambda p=path: read_bvh(p)}
        contenders.update(peers(path, m.skeleton.n_channels, sep))
        for name, fn in list(contenders.items())[1:]:  # every peer reads the same numbers
            got = fn()
            if not np.allclose(got, m.values, rtol=0, atol=1e-9):
                raise SystemExit(f"{name} read other numbers from {fmt}")
        mb = path.stat().st_size / 1e6
        print(f"\nParse, {fmt}: {frames} frames x {m.skeleton.n_channels} channels, "
              f"{mb:.0f} MB  (min / median s, spread; MB/s of the CPU min)")
        t = alternate(contenders, rounds)
        for name, v in t.items():
            print(stat_line(name, v, mb, "MB/s"))
        ours = t["mkmquad read_bvh (whole file)"]
        fastest_cpu = min(list(t.items())[1:], key=lambda kv: kv[1]["cpu_min"])
        fastest_wall = min(list(t.items())[1:], key=lambda kv: kv[1]["wall_min"])
        r_cpu = fastest_cpu[1]["cpu_min"] / ours["cpu_min"]
        r_wall = fastest_wall[1]["wall_min"] / ours["wall_min"]
        print(f"  mkmquad / fastest peer: {r_cpu:.2f}x by CPU ({fastest_cpu[0]}), "
              f"{r_wall:.2f}x by wall ({fastest_wall[0]})  (target >= 1.0)")
        out[fmt] = {"cpu": round(r_cpu, 2), "wall": round(r_wall, 2),
                    "mb_s": round(mb / ours["cpu_min"], 1)}
    # Memory at the size of an hour (at least 200,000 frames, ~100 MB of table), where a fixed
    # cost of the libraries no longer counts: a smaller file would mostly measure that.
    rss_frames = max(frames, 200_000)
    for fmt in ("clean", "crlf+trailing blank"):
        path = files[fmt]
        if rss_frames != frames:
            path = tmp / f"rss_{fmt.replace('+', '_').replace(' ', '_')}.bvh"
            write_big_bvh(path, rss_frames, fmt)
        g = peak_rss_growth(_warm_setup(path))
        table = rss_frames * read_bvh(path).skeleton.n_channels * 8
        print(f"  peak RSS growth of a parse, {fmt}, {rss_frames} frames: {g['growth'] / 1e6:.0f} MB "
              f"for a {table / 1e6:.0f} MB float64 table -> {g['growth'] / table:.2f}x  "
              "(target <= 1.3)")
        out[f"rss_{fmt}"] = round(g["growth"] / table, 2)
        if path != files[fmt]:
            path.unlink()
    return out


def _warm_setup(path: Path) -> str:
    from common import SAMPLE

    return f"""
from mkmquad_cli import read_bvh
def warm(): read_bvh({str(SAMPLE)!r})
def run(): return read_bvh({str(path)!r})
"""


def bench_slow_peers(tmp: Path, frames: int, rounds: int) -> None:
    """bvh and bvhio (pure Python) on a slice, where installed; their rate against ours."""
    path = tmp / "slice.bvh"
    write_big_bvh(path, frames, "clean")
    mb = path.stat().st_size / 1e6
    contenders = {"mkmquad read_bvh": lambda: read_bvh(path)}
    try:
        import bvh as bvh_pkg

        contenders["bvh (Bvh + frames to array)"] = lambda: np.array(
            bvh_pkg.Bvh(path.read_text()).frames, dtype=float)
    except ImportError:
        print("  bvh: not installed")
    try:
        import bvhio

        contenders["bvhio readAsBvh"] = lambda: bvhio.readAsBvh(str(path))
    except ImportError:
        print("  bvhio: not installed")
    if len(contenders) == 1:
        return
    print(f"\nParse, slow peers: a {frames}-frame slice, {mb:.1f} MB")
    t = alternate(contenders, rounds)
    for name, v in t.items():
        print(stat_line(name, v, mb, "MB/s"))
    ours = t["mkmquad read_bvh"]["cpu_min"]
    for name, v in list(t.items())[1:]:
        print(f"  mkmquad / {name.split()[0]}: {v['cpu_min'] / ours:.0f}x by CPU")


def bench_fk(tmp: Path, frames: int, rounds: int) -> dict:
    from common import big_values

    src, vals = big_values(frames)
    sk = src.skeleton
    jf = frames * len(sk)
    contenders = {"numpy path (today's FK, unchanged)":
                  lambda: forward_kinematics(sk, vals, kernel="numpy")}
    if _compiled() is not None:
        contenders["compiled kernel (_mkmquad_fk)"] = lambda: forward_kinematics(sk, vals,
                                                                                  kernel="c")
    else:
        print("  compiled kernel: not built (no C compiler at install?)")
    try:
        from pymotion.io.bvh import BVH
        from pymotion.ops import skeleton as pm_skel

        pm_frames = max(1, frames // 20)  # pymotion is slow: a slice, rated per joint-frame
        path = tmp / "fk.bvh"
        write_big_bvh(path, pm_frames, "clean")
        b = BVH()
        b.load(str(path))

        def pymotion_fk():
            rots, p, parents, offsets, _, _ = b.get_data()
            return pm_skel.fk(rots, p[:, 0, :], offsets, parents)

        pm_points = pymotion_fk()[0].shape[1]
        contenders[f"pymotion get_data + fk ({pm_points} joints, {pm_frames} frames)"] = pymotion_fk
    except ImportError:
        pm_points = None
        print("  pymotion: not installed")
    print(f"\nFK: {frames} frames x {len(sk)} points (end sites included); "
          "M joint-frames/s of the CPU min")
    t = alternate(contenders, rounds)
    for name, v in t.items():
        n = jf if "pymotion" not in name else pm_frames * pm_points
        print(stat_line(name, v, n / 1e6, "M jf/s"))
    base = t["numpy path (today's FK, unchanged)"]
    out = {}
    if "compiled kernel (_mkmquad_fk)" in t:
        c = t["compiled kernel (_mkmquad_fk)"]
        out = {"cpu": round(base["cpu_min"] / c["cpu_min"], 2),
               "wall": round(base["wall_min"] / c["wall_min"], 2),
               "m_jf_s": round(jf / c["cpu_min"] / 1e6, 1)}
        print(f"  compiled / today's FK: {out['cpu']:.2f}x by CPU, {out['wall']:.2f}x by wall "
              "(target >= 4)")
        for name, v in t.items():
            if "pymotion" in name:
                r = (jf / c["cpu_min"]) / (pm_frames * pm_points / v["cpu_min"])
                print(f"  compiled / pymotion, per joint-frame: {r:.1f}x")
                out["pymotion"] = round(r, 1)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200_000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--peer-frames", type=int, default=3_000, help="slice for the slow peers")
    ap.add_argument("--quick", action="store_true", help="50,000 frames, 3 rounds")
    args = ap.parse_args()
    if args.quick:
        args.frames, args.rounds, args.peer_frames = 50_000, 3, 1_000
    with tempfile.TemporaryDirectory(prefix="mkmquad-bench-") as tmp:
        parse = bench_parse(Path(tmp), args.frames, args.rounds)
        bench_slow_peers(Path(tmp), args.peer_frames, max(2, args.rounds - 2))
        fk = bench_fk(Path(tmp), args.frames, args.rounds)
    summary("bench_io", frames=args.frames, rounds=args.rounds, parse=parse, fk=fk)


if __name__ == "__main__":
    main()
