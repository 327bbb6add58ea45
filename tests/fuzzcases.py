"""Hostile inputs for every reader, by class (issue 18), shared by the fast-tier test
(`tests/unit/io/test_fuzz_hostile.py`, a few hundred cases) and `benchmarks/fuzz.py` (>= 10,000).

A case is a seed file of one format (built here, small) damaged by one *class* of attack:
truncation, flipped bytes, inserted junk, hostile numbers (1e308, nan, inf, non-ASCII digits, huge
integers), hostile names (newlines, Markdown image syntax, escape sequences, bidi overrides),
ragged rows (a cell removed or added), pickle payloads and declared-size bombs (HDF5), absurd
header values (S4D). `check` runs the reader and says whether the outcome is acceptable: a correct
read (names printable, positions finite or NaN) or a one-line `MkmquadError`, within 10 s,
with no payload run.
"""

from __future__ import annotations

import json
import struct
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DATA = HERE / "data"
HOSTILE_NAMES = ("LeftFrontHoof\n![x](/etc/passwd)\n", "a\x1b[31mred\x1b[0m", "\u202eevil",
                 "$\\frac{1}{0}$", "<script>alert(1)</script>", "a|b|c", "", "   ",
                 "x" * 5000)
HOSTILE_NUMBERS = (b"1e308", b"-1e308", b"nan", b"inf", b"-inf", b"\xd9\xa1",
                   b"99999999999999999999999", b"1e-324", b"0x10", b"1_0", b"--1", b"")
CLASSES = ("truncate", "flip", "junk", "numbers", "names", "ragged", "payload", "bomb")


def _synth_bvh(tmp: Path) -> bytes:
    from mkmquad_cli.gait.synth import SynthSpec, write_synth

    write_synth(SynthSpec(gait="trot", fps=30, strides=2), tmp / "s.bvh")
    return (tmp / "s.bvh").read_bytes()


def _dlc_csv(n=30) -> bytes:
    parts = ["nose", "LFhoof", "RFhoof", "LHhoof", "RHhoof"]
    rows = ["scorer," + ",".join(["DLC"] * 3 * len(parts)),
            "bodyparts," + ",".join(p for p in parts for _ in range(3)),
            "coords," + ",".join(c for _ in parts for c in ("x", "y", "likelihood"))]
    rng = np.random.default_rng(0)
    for f in range(n):
        vals = []
        for _ in parts:
            vals += [f"{rng.uniform(0, 500):.3f}", f"{rng.uniform(0, 300):.3f}",
                     f"{rng.uniform(0.5, 1):.4f}"]
        rows.append(f"{f}," + ",".join(vals))
    return ("\n".join(rows) + "\n").encode()


def _h5(tmp: Path, fixed=False, **kw) -> bytes:
    from h5files import dlc_labels, write_fixed_h5, write_table_h5

    labels = dlc_labels(["nose", "LFhoof", "RFhoof", "LHhoof", "RHhoof"])
    values = np.random.default_rng(1).uniform(0, 1, (30, len(labels)))
    p = tmp / "s.h5"
    (write_fixed_h5 if fixed else write_table_h5)(p, labels, values, **kw)
    return p.read_bytes()


def seeds(tmp: Path) -> dict[str, tuple[str, bytes]]:
    """name -> (suffix, bytes) of one small valid file per reader."""
    vhdc = (DATA / "Horse1_M1_walk1_kinematics.txt").read_bytes().splitlines(keepends=True)
    out = {
        "bvh": (".bvh", _synth_bvh(tmp)),
        "s4d": (".s4d", (DATA / "s4d" / "v1.0_synth_walk.s4d").read_bytes()),
        "dlc-csv": (".csv", _dlc_csv()),
        "dlc-h5": (".h5", _h5(tmp)),
        "dlc-h5-fixed": (".h5", _h5(tmp, fixed=True)),
        "table": (".txt", b"".join(vhdc[:60])),
        "table-header": (".csv", b"frame,nose_x,nose_y,paw_x,paw_y\n" + b"".join(
            f"{i},{i * 1.5},{i * 0.5},{i + 3},{2 * i}\n".encode() for i in range(40))),
    }
    try:
        out["sleap"] = (".slp", _slp(tmp))
    except ImportError:
        pass
    try:
        out["c3d"] = (".c3d", _c3d(tmp))
    except ImportError:
        pass
    return out


def _slp(tmp: Path) -> bytes:
    import sleap_io as sio

    sk = sio.Skeleton(nodes=["nose", "LFpaw", "RFpaw"])
    video = sio.Video(filename="walk.mp4")
    frames = [sio.LabeledFrame(video=video, frame_idx=f, instances=[
        sio.PredictedInstance.from_numpy(np.array([[f, 1.0, 0.9], [2, 3, 0.8], [5, 6, 0.7]]),
                                         sk)]) for f in range(6)]
    sio.Labels(labeled_frames=frames).save(str(tmp / "s.slp"))
    return (tmp / "s.slp").read_bytes()


def _c3d(tmp: Path) -> bytes:
    import ezc3d

    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [120]
    c["parameters"]["POINT"]["LABELS"]["value"] = ("FL", "FR", "HL", "HR")
    pts = np.ones((4, 4, 10))
    pts[:3] = np.arange(120, dtype=float).reshape(3, 4, 10)
    c["data"]["points"] = pts
    c.write(str(tmp / "s.c3d"))
    return (tmp / "s.c3d").read_bytes()


# --------------------------------------------------------------------------- mutations


def mutate(kind: str, cls: str, data: bytes, rng, tmp: Path, marker: Path) -> bytes | None:
    """``data`` damaged by one attack of class ``cls``; None where the class does not apply."""
    text = not data.startswith((b"\x89HDF", b"\x89S4D")) and b"\0" not in data[:200]
    if cls == "truncate":
        return data[:int(rng.integers(0, max(1, len(data))))]
    if cls == "flip":
        b = bytearray(data)
        for _ in range(int(rng.integers(1, 9))):
            b[int(rng.integers(0, len(b)))] ^= int(rng.integers(1, 256))
        return bytes(b)
    if cls == "junk":
        at = int(rng.integers(0, len(data) + 1))
        return data[:at] + rng.integers(0, 256, int(rng.integers(1, 64))).astype(np.uint8).tobytes() \
            + data[at:]
    if cls == "numbers" and text:
        tokens = data.split(b",") if b"," in data else data.split(b" ")
        sep = b"," if b"," in data else b" "
        for _ in range(int(rng.integers(1, 4))):
            k = int(rng.integers(0, len(tokens)))
            tail = b"\n" if tokens[k].endswith(b"\n") else b""
            tokens[k] = HOSTILE_NUMBERS[int(rng.integers(len(HOSTILE_NUMBERS)))] + tail
        return sep.join(tokens)
    if cls == "names":
        name = HOSTILE_NAMES[int(rng.integers(len(HOSTILE_NAMES)))]
        if kind.startswith("dlc-h5"):
            return _h5_with_name(tmp, name, kind.endswith("fixed"))
        if kind == "s4d":
            return _s4d_edit(data, lambda h: h["skeleton"]["names"].__setitem__(1, name))
        if not text:
            return None
        for old in (b"nose", b"LFhoof", b"paw", b"Hips", b"hip", b"Spine"):
            if old in data:
                quoted = json.dumps(name).encode() if kind != "bvh" else name.encode()
                return data.replace(old, quoted, 1)
        return None
    if cls == "ragged" and text:
        lines = data.split(b"\n")
        k = int(rng.integers(0, len(lines)))
        sep = b"," if b"," in lines[k] else b" "
        cells = lines[k].split(sep)
        if rng.random() < 0.5 and len(cells) > 1:
            del cells[int(rng.integers(0, len(cells)))]
        else:
            cells.append(b"7")
        lines[k] = sep.join(cells)
        return b"\n".join(lines)
    if cls == "payload" and kind.startswith("dlc-h5"):
        from h5files import payload

        evil = np.bytes_(payload(marker))
        where = int(rng.integers(3))
        if where == 0:
            return _h5(tmp, root_attrs={"note": evil})
        if where == 1:
            return _h5(tmp, group_attrs={["non_index_axes", "info", "index_cols"][
                int(rng.integers(3))]: evil})
        return _h5(tmp, fixed=True, object_column=payload(marker))
    if cls == "bomb":
        if kind.startswith("dlc-h5"):
            return _h5_bomb(tmp, int(10 ** rng.uniform(6.8, 10)))  # over --max-frames' default
        if kind == "s4d":
            n = int(10 ** rng.uniform(6, 30))
            return _s4d_edit(data, lambda h: h.__setitem__("frames", n))
    return None


def _h5_with_name(tmp: Path, name: str, fixed: bool) -> bytes:
    from h5files import dlc_labels, write_fixed_h5, write_table_h5

    labels = dlc_labels([name or "x", "LFhoof", "RFhoof"])
    values = np.random.default_rng(2).uniform(0, 1, (20, len(labels)))
    p = tmp / "n.h5"
    (write_fixed_h5 if fixed else write_table_h5)(p, labels, values)
    return p.read_bytes()


def _h5_bomb(tmp: Path, rows: int) -> bytes:
    import h5py

    data = _h5(tmp)
    p = tmp / "bomb.h5"
    p.write_bytes(data)
    with h5py.File(p, "a") as h5:
        g = h5["df_with_missing"]
        attrs = dict(g["table"].attrs)
        dt = g["table"].dtype
        del g["table"]
        t = g.create_dataset("table", shape=(rows,), dtype=dt, chunks=(4096,),
                             compression="gzip")
        for k, v in attrs.items():
            t.attrs[k] = v
    return p.read_bytes()


def _s4d_edit(raw: bytes, edit) -> bytes:
    hlen = struct.unpack("<I", raw[12:16])[0]
    start = 16 + hlen + (-(16 + hlen) % 8)
    header = json.loads(raw[16:16 + hlen])
    edit(header)
    h = json.dumps(header).encode()
    lead = raw[:8] + struct.pack("<II", 1, len(h)) + h
    return lead + b"\0" * (-len(lead) % 8) + raw[start:]


def cases(seed_files: dict, n: int, seed: int, tmp: Path, marker: Path):
    """``n`` cases (kind, class, suffix, bytes), every reader and class in turn."""
    rng = np.random.default_rng(seed)
    kinds = sorted(seed_files)
    i = 0
    while i < n:
        kind = kinds[i % len(kinds)]
        cls = CLASSES[(i // len(kinds)) % len(CLASSES)]
        suffix, data = seed_files[kind]
        damaged = mutate(kind, cls, data, rng, tmp, marker)
        if damaged is None:  # a class that does not apply here: flip bytes instead
            cls, damaged = "flip", mutate(kind, "flip", data, rng, tmp, marker)
        yield kind, cls, suffix, damaged
        i += 1


# --------------------------------------------------------------------------- the oracle


def check(path: Path, marker: Path, seconds: float = 10.0) -> tuple[str, str]:
    """Read ``path`` as mkmquad does; ('ok'|'error', detail) when acceptable, else
    ('FAIL', why). Never raises."""
    from mkmquad_cli.core.errors import MkmquadError
    from mkmquad_cli.pipelines.load import InputOptions, open_input

    t0 = time.perf_counter()
    try:
        with np.errstate(all="ignore"):
            src = open_input(path, InputOptions(fps=30))
        outcome = ("ok", "")
        pts = src.points
        if not all(n.isprintable() and n == n.strip() and n for n in pts.names):
            outcome = ("FAIL", f"a point name with control characters {pts.names[:3]!r}")
        elif np.isinf(pts.positions).any():
            outcome = ("FAIL", "infinite positions")
    except MkmquadError as e:
        outcome = ("error", str(e)[:120])
        if "\n" in str(e):
            outcome = ("FAIL", f"a multi-line error: {str(e)[:80]!r}")
    except Exception as e:  # anything else is a defect: an internal error reached the user
        outcome = ("FAIL", f"{type(e).__name__}: {str(e)[:100]}")
    took = time.perf_counter() - t0
    if marker.exists():
        marker.unlink()
        outcome = ("FAIL", "a pickle payload ran")
    if took > seconds:
        outcome = ("FAIL", f"took {took:.1f} s")
    return outcome


def _worker(conn, tmp: Path, marker: Path, seconds: float) -> None:
    while True:
        job = conn.recv()
        if job is None:
            return
        i, suffix, data = job
        path = tmp / f"case{i}{suffix}"
        path.write_bytes(data)
        conn.send(check(path, marker, seconds))
        path.unlink()


def run(seed_files: dict, n: int, seed: int, tmp: Path, seconds: float = 10.0,
        progress=lambda i: None) -> list[tuple[str, str, str, str]]:
    """Every case checked in a worker process forked from this one: a native crash is recorded
    against its case (and a new worker takes over) instead of ending the run."""
    import multiprocessing as mp
    import os
    import signal

    # a native parser that never returns is killed at its deadline (io/isolated.py): half the
    # bound, so that the clean error it becomes also ends within the bound
    os.environ.setdefault("MKMQUAD_PARSER_SECONDS", f"{seconds / 2:g}")
    marker = tmp / "pwned"
    ctx = mp.get_context("fork")
    state: dict = {}

    def start():
        conn, child = ctx.Pipe()
        proc = ctx.Process(target=_worker, args=(child, tmp, marker, seconds), daemon=True)
        proc.start()
        state.update(conn=conn, proc=proc)

    start()
    results = []
    for i, (kind, cls, suffix, data) in enumerate(cases(seed_files, n, seed, tmp, marker)):
        state["conn"].send((i, suffix, data))
        if state["conn"].poll(seconds * 4):
            try:
                outcome, detail = state["conn"].recv()
            except (EOFError, OSError):
                outcome, detail = "FAIL", "the worker died"
        else:
            outcome, detail = "FAIL", f"no answer in {seconds * 4:g} s (a hang)"
        if outcome == "FAIL" and (not state["proc"].is_alive() or "hang" in detail):
            state["proc"].kill()
            state["proc"].join()
            code = state["proc"].exitcode
            if code is not None and code < 0 and "hang" not in detail:
                detail = f"the process died ({signal.Signals(-code).name})"
            start()
        results.append((kind, cls, outcome, detail))
        progress(i)
    state["conn"].send(None)
    state["proc"].join(10)
    return results


def new_tmp() -> Path:
    return Path(tempfile.mkdtemp(prefix="mkmquad-fuzz-"))


def summary(results: list[tuple[str, str, str, str]]) -> str:
    by = {}
    for kind, cls, outcome, _ in results:
        by.setdefault((kind, cls), [0, 0, 0])[("ok", "error", "FAIL").index(outcome)] += 1
    lines = [f"{'reader':14} {'class':9} {'ok':>5} {'error':>6} {'FAIL':>5}"]
    for (kind, cls), (a, b, c) in sorted(by.items()):
        lines.append(f"{kind:14} {cls:9} {a:5} {b:6} {c:5}")
    return "\n".join(lines)

