"""The fuzz harness's oracle (`tests/fuzzcases.py`): each case run as a user would run it, and
judged. A case passes when every stage it reaches ends in a correct result or a one-line
`MkmquadError`, within the time bound, with no payload run and memory bounded:

* a file: read (`open_input`: printable names, no infinite position), then limbs, detect,
  classify, and for a 3-D motion encode (its S4D written and read back) and reconstruct (its
  BVH written and read back); every output (the support and stride tables as written, the
  JSON documents, the S4D arrays, the BVH values) holds no inf, and the S4D and BVH no NaN;
* a scene: read, played by `animate`, its BVH files written and read back, its metrics finite;
* a command whose output is one of its inputs: refused in one line, the input unchanged;
* a batch over a glob: run twice into a table inside the folder it reads; the second run reads
  none of the first's outputs; no internal error, no infinite number in a table;
* a direct call into a compiled kernel with a hostile size, buffer or index: a Python
  exception or a return, never a crash (the worker's death is the failure).

Anything else that escapes (an ``IndexError``, a ``LinAlgError``) is an internal error: a
failure. A stage reached is named in the result, so a run counts how many cases got where.
"""

from __future__ import annotations

import math
import os
import resource
import shutil
import time
from pathlib import Path

import numpy as np
from fuzzseeds import VHDC_COLUMNS

#: A case's memory bound: the worker's resident set may not grow past it.
MAX_RSS_MB = 2048.0


class Bad(Exception):
    """An unacceptable outcome found by a check (not raised by mkmquad)."""


def worker(conn, tmp: Path, marker: Path, seconds: float) -> None:
    """Run the cases the harness sends, one at a time, in a folder of their own."""
    import warnings

    from mkmquad_cli.core.process import die_with_parent

    die_with_parent(os.getppid())
    warnings.simplefilter("ignore")  # numpy's "mean of empty slice" on damaged data
    while True:
        job = conn.recv()
        if job is None:
            return
        i, files, spec = job
        case = tmp / f"case{i}"
        case.mkdir()
        for name, data in files.items():
            (case / name).write_bytes(data)
        with _stderr_to(tmp / "stderr.txt"):
            result = check(case, spec, marker, seconds)
        said = (tmp / "stderr.txt").read_text(errors="replace")
        if result[0] != "FAIL" and ("Traceback" in said or "Exception ignored" in said):
            last = [ln for ln in said.splitlines() if ln.strip()][-1]
            result = ("FAIL", f"a traceback on stderr: {last[:120]}", *result[2:])
        conn.send(result)
        shutil.rmtree(case, ignore_errors=True)


class _stderr_to:
    """File descriptor 2 (what C libraries and Python's own hooks write to) into a file."""

    def __init__(self, path: Path):
        self.path = path

    def __enter__(self):
        import sys

        sys.stderr.flush()
        self.saved = os.dup(2)
        fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
        os.dup2(fd, 2)
        os.close(fd)

    def __exit__(self, *exc):
        import sys

        sys.stderr.flush()
        os.dup2(self.saved, 2)
        os.close(self.saved)


def check(case: Path, spec: dict, marker: Path, seconds: float = 10.0) -> tuple:
    """(outcome, detail, stages reached, peak MB) of one case; never raises."""
    from mkmquad_cli.core.errors import MkmquadError

    stages: list[str] = []
    t0 = time.perf_counter()
    try:
        run_case(case, spec, stages)
        outcome = ("ok", "")
    except Bad as e:
        outcome = ("FAIL", str(e)[:300])
    except MkmquadError as e:
        outcome = ("error", f"{stages[-1] if stages else 'read'}: {str(e)[:120]}")
        if "\n" in str(e):
            outcome = ("FAIL", f"a multi-line error: {str(e)[:80]!r}")
    except Exception as e:  # anything else is a defect: an internal error reached the user
        where = stages[-1] if stages else "read"
        outcome = ("FAIL", f"internal error after {where}: {type(e).__name__}: {str(e)[:100]} "
                           f"({_innermost(e)})")
    took = time.perf_counter() - t0
    if marker.exists():
        marker.unlink()
        outcome = ("FAIL", "a pickle payload ran")
    if took > seconds:
        outcome = ("FAIL", f"took {took:.1f} s")
    mb = peak_mb()
    if mb > MAX_RSS_MB:
        outcome = ("FAIL", f"memory: {mb:.0f} MB resident")
    return (*outcome, tuple(stages), mb, took)


def run_case(case: Path, spec: dict, stages: list) -> None:
    """The case's checks (raising what they meet; `check` judges it)."""
    with np.errstate(all="ignore"):
        if "read" in spec:
            check_file(case / spec["read"], spec["kind"], case, stages)
        elif "scene" in spec:
            check_scene(case / spec["scene"], case, stages)
        elif "argv" in spec:
            check_overwrite(case, spec, stages)
        elif "batch" in spec:
            check_batch(case, spec, stages)
        else:
            check_kernel(spec["kernel"], stages, spec.get("pristine", False))


def peak_mb() -> float:
    """The largest resident set of this process and of the children it waited for (MB)."""
    return max(resource.getrusage(who).ru_maxrss for who in (
        resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)) / 1024


def _innermost(e: BaseException) -> str:
    """Where in mkmquad an internal error was raised (file:line of its last frame there)."""
    import traceback

    frames = [f for f in traceback.extract_tb(e.__traceback__) if "mkmquad_cli" in f.filename]
    f = frames[-1] if frames else traceback.extract_tb(e.__traceback__)[-1]
    return f"{Path(f.filename).name}:{f.lineno} {f.name}"


# --------------------------------------------------------------------------- outputs


def finite(what: str, a, nan_ok: bool = False) -> None:
    a = np.asarray(a, dtype=float)
    bad = np.isinf(a) if nan_ok else ~np.isfinite(a)
    if bad.any():
        raise Bad(f"{what} holds {a[bad].ravel()[0]} (an output with NaN or inf)")


def no_inf(what: str, doc) -> None:
    """A document (a JSON report before it is written): no infinite number anywhere (NaN is
    null there: a missing value)."""
    if isinstance(doc, float) and math.isinf(doc):
        raise Bad(f"{what} holds {doc}")
    if isinstance(doc, dict):
        for k, v in doc.items():
            no_inf(f"{what}.{k}", v)
    elif isinstance(doc, list | tuple):
        for v in doc:
            no_inf(what, v)
    elif isinstance(doc, np.ndarray | np.floating):
        finite(what, doc, nan_ok=True)


def table_text(path: Path) -> None:
    """A CSV as written: no cell is inf or nan (a missing value is an empty cell)."""
    import csv

    with open(path, newline="") as f:
        for row in csv.reader(f):
            for cell in row:
                if cell.strip().lower().lstrip("+-") in ("inf", "infinity", "nan"):
                    raise Bad(f"{path.name} has a cell {cell!r}")


# --------------------------------------------------------------------------- a file


#: The harness reads with ``--max-frames`` 200,000: under the default 5,000,000 a damaged frame
#: number makes a long file, legal, whose reading takes tens of seconds (a SLEAP frame number
#: flipped to 1,966,092: 1.2 GB of missing samples), which would read as a hang.
MAX_FRAMES = 200_000


def options_for(kind: str):
    from mkmquad_cli.pipelines.load import InputOptions

    if kind == "table":  # the VHDC horse: no header, metres, z up, 60 Hz
        return InputOptions(fps=60, columns=VHDC_COLUMNS, units="m", up_axis="z",
                            max_frames=MAX_FRAMES)
    if kind == "table-header":
        return InputOptions(fps=30, units="m", max_frames=MAX_FRAMES)
    return InputOptions(fps=30, max_frames=MAX_FRAMES)


def check_file(path: Path, kind: str, out: Path, stages: list) -> None:
    from mkmquad_cli.pipelines.load import limb_map_of, open_input

    src = open_input(path, options_for(kind))
    pts = src.points
    if not all(n.isprintable() and n == n.strip() and n for n in pts.names):
        raise Bad(f"a point name with control characters {pts.names[:3]!r}")
    finite("positions", pts.positions, nan_ok=True)
    stages.append("read")
    lm = limb_map_of(src, options_for(kind))
    stages.append("limbs")
    pipelines(src, lm, out, stages)


def pipelines(src, lm, out: Path, stages: list) -> None:
    """detect, classify, encode, reconstruct: what `analyze`, `encode` and `reconstruct`
    write, each output checked."""
    from mkmquad_cli.io.stride_table import stride_frame, write_stride_table
    from mkmquad_cli.io.support_table import write_support_table
    from mkmquad_cli.pipelines.classify import classify_detection
    from mkmquad_cli.pipelines.detect import run_detect

    det = run_detect(src, lm)
    sup = det.support
    write_support_table({k: v.stance for k, v in sup.limbs.items()}, sup.fps,
                        out / "supports.csv", events=sup.events())
    table_text(out / "supports.csv")
    no_inf("detect.json", sup.to_dict())
    stages.append("detect")
    ga = classify_detection(det)
    frame = stride_frame(ga)
    for c in frame.columns:
        if frame[c].dtype.kind == "f":
            finite(f"stride column {c}", frame[c].to_numpy(), nan_ok=True)
    write_stride_table(ga, out / "strides.csv", units=src.points.units)
    table_text(out / "strides.csv")
    no_inf("classify.json", ga.to_dict(src.points.source))
    stages.append("classify")
    if src.points.dims == 3 and (src.motion is not None or src.points.parents is not None):
        encode_and_rebuild(src, det, out, stages)


def encode_and_rebuild(src, det, out: Path, stages: list) -> None:
    from mkmquad_cli.core.errors import MkmquadError
    from mkmquad_cli.encode.reconstruct import reconstruct
    from mkmquad_cli.encode.targets import original_target
    from mkmquad_cli.io.bvh import read_bvh, write_bvh
    from mkmquad_cli.io.s4d import read_s4d, write_s4d
    from mkmquad_cli.pipelines.encode import encode_source

    nm = encode_source(src, det)
    for name, a in nm.arrays.items():
        finite(f"S4D array {name}", a)
    write_s4d(nm, out / "m.s4d")
    try:
        back = read_s4d(out / "m.s4d")
    except MkmquadError as e:
        raise Bad(f"encode wrote an S4D its reader refuses: {e}") from None
    stages.append("encode")
    if back.skeleton is None:
        return
    motion = reconstruct(back, original_target(back)).motion
    finite("rebuilt BVH values", motion.values)
    write_bvh(motion, out / "r.bvh")
    try:
        read_bvh(out / "r.bvh")
    except MkmquadError as e:
        raise Bad(f"reconstruct wrote a BVH its reader refuses: {e}") from None
    stages.append("reconstruct")


# --------------------------------------------------------------------------- a scene


def check_scene(path: Path, out: Path, stages: list) -> None:
    from mkmquad_cli.core.errors import MkmquadError
    from mkmquad_cli.engine.scenario import read_scenario
    from mkmquad_cli.io.bvh import read_bvh
    from mkmquad_cli.pipelines.animate import animate
    from mkmquad_cli.pipelines.animate_output import metrics, write_outputs

    sc = read_scenario(path)
    stages.append("read")
    an = animate(sc)
    stages.append("animate")
    for p in write_outputs(an, out / "out.bvh"):
        try:
            finite(f"{p.name} values", read_bvh(p).values)
        except MkmquadError as e:
            raise Bad(f"animate wrote a BVH its reader refuses: {e}") from None
    report = metrics(an)
    no_inf("metrics", report)
    stages.append("outputs")


# --------------------------------------------------------------------------- overwrites


def check_overwrite(case: Path, spec: dict, stages: list) -> None:
    """A command writing onto one of its inputs (or onto a user's file without --force) is
    refused in one line, and the file keeps its bytes."""
    from typer.testing import CliRunner

    from mkmquad_cli.cli.app import app

    argv = list(spec["argv"])
    protected = case / spec["protected"]
    here = os.getcwd()
    os.chdir(case)
    try:
        if argv[0] == "copied":  # synth's own output, then a user's file copied over it
            argv = argv[1:]
            if CliRunner().invoke(app, argv).exit_code != 0:
                raise Bad("synth could not write its output")
            with open(protected, "r+b") as f:  # what cp does: the same inode, rewritten
                f.truncate(0)
                f.write(b"the user's own file\n")
        before = protected.read_bytes()
        res = CliRunner().invoke(app, argv)
    finally:
        os.chdir(here)
    stages.append("command")
    if protected.read_bytes() != before:
        raise Bad(f"{' '.join(argv)} replaced {protected.name}")
    lines = res.output.strip().splitlines()
    if res.exit_code not in (1, 2) or len(lines) != 1 or not lines[0].startswith("mkmquad: "):
        raise Bad(f"{' '.join(argv)}: exit {res.exit_code}, {res.output[:120]!r}")


# --------------------------------------------------------------------------- a batch


def check_batch(case: Path, spec: dict, stages: list) -> None:
    """Two runs of a batch whose table is inside the folder its glob reads."""
    from mkmquad_cli.pipelines.batch import BatchOptions, expand, run_batch

    inputs = sorted(p for p in case.iterdir() if p.is_file())
    out = case / "t.csv"
    options = BatchOptions(task=spec["task"], inputs=options_for("bvh"))
    for run in (1, 2):
        files = expand([str(case / spec["batch"])])
        s = run_batch(files, options, out, workers=1, file_timeout=8)
        stages.append(f"batch{run}")
        if s.files != len(inputs):
            raise Bad(f"run {run} read {s.files} files, the folder holds {len(inputs)} inputs")
    errors = (case / "t_errors.csv").read_text()
    if "internal" in errors:
        raise Bad(f"an internal error in the batch: {errors.splitlines()[-1][:120]}")
    for name in ("t.csv", "t_bouts.csv"):
        table_text(case / name)


# --------------------------------------------------------------------------- kernels

_RECORDED: dict = {}
#: Sizes that wrap a byte count, are negative, or are merely large.
SIZES = (2**62 + 1, 2**61 + 1, 2**63 - 1, -1, -(2**62), 0, 1 << 40, (1 << 40) + 1, 2**31, 3)


def _record() -> dict:
    """One real call of every compiled stage (a two-character step on a height map, the foot
    figures, a forward kinematics): the arguments a hostile call starts from."""
    if _RECORDED:
        return _RECORDED
    from mkmquad_cli.core import kinematics
    from mkmquad_cli.engine import kernel

    engine, fk = kernel.load(), kinematics._compiled()
    mods = [(engine, ("place", "legs_before", "legs_after", "contacts", "posture", "quality",
                      "pose", "drive_before", "drive_after")), (fk, ("fk",))]
    for mod, names in mods:
        if mod is None:
            continue
        for name in names:
            real = getattr(mod, name, None)
            if real is None:
                continue

            def rec(*a, _real=real, _name=name):
                _RECORDED.setdefault(_name, (_real, a))
                return _real(*a)
            setattr(mod, name, rec)
    try:
        if engine is not None:
            from engine_twins import Twins

            from mkmquad_cli.engine.quality import crowd_figures
            from mkmquad_cli.engine.terrain import Flat

            tw = Twins(count=2, actions=False)
            for _ in range(3):
                tw.step()
            crowd_figures(np.zeros((5, 3, 4, 2)), np.ones((4, 2)), Flat(0.0), 1 / 60)
            from mkmquad_cli.engine.drive import Drive

            fused, Drive.FUSED = Drive.FUSED, False  # (drive_after as a call of its own)
            try:
                _play_the_scene()  # its speed command drives (drive_*), its BVH poses (pose)
            finally:
                Drive.FUSED = fused
        if fk is not None:
            from fuzzseeds import _trot

            m = _trot()
            kinematics.forward_kinematics(m.skeleton, m.values[:20])
    finally:
        for mod, names in mods:
            for name in names:
                if mod is not None and name in _RECORDED:
                    setattr(mod, name, _RECORDED[name][0])
    return _RECORDED


def _play_the_scene() -> None:
    import tempfile

    from fuzzseeds import scene_seed

    from mkmquad_cli.engine.scenario import read_scenario
    from mkmquad_cli.pipelines.animate import animate
    from mkmquad_cli.pipelines.animate_output import write_outputs

    with tempfile.TemporaryDirectory() as d:
        for name, data in scene_seed(Path(d)).items():
            (Path(d) / name).write_bytes(data)
        write_outputs(animate(read_scenario(Path(d) / "s.toml")), Path(d) / "o.bvh")


def _copy(v):
    if isinstance(v, np.ndarray):
        return v.copy()
    if isinstance(v, tuple):
        return tuple(_copy(x) for x in v)
    return v


def check_kernel(seed: int, stages: list, pristine: bool = False) -> None:
    """One recorded stage called with one hostile change: a size, an array (its length, type,
    layout or values), or the terrain's height map (``pristine``: none, the call as it was)."""
    calls = _record()
    if not calls:
        return
    rng = np.random.default_rng(seed)
    name = sorted(calls)[int(rng.integers(len(calls)))]
    real, args = calls[name]
    args = list(_copy(args))
    if not pristine:
        _hostile(name, args, rng)
    stages.append(f"kernel {name}")
    try:
        real(*args)
    except (ValueError, TypeError, OverflowError, RuntimeError, MemoryError, IndexError) as e:
        # a Python exception at a direct call: the API's answer (counted as a clean error)
        from mkmquad_cli.core.errors import MkmquadError

        raise MkmquadError(f"{type(e).__name__}: {e}") from None


def _hostile(name: str, args: list, rng) -> None:
    sizes = [i for i, a in enumerate(args) if isinstance(a, int) and not isinstance(a, bool)]
    how = int(rng.integers(4))
    if how == 0 and sizes:
        args[sizes[int(rng.integers(len(sizes)))]] = SIZES[int(rng.integers(len(SIZES)))]
        return
    holder, k = _an_array(name, args, rng)
    if holder is None:
        return
    a = holder[k]
    if how in (0, 1):  # the wrong length, type or layout
        change = int(rng.integers(6))
        new = (np.zeros(max(a.size + int(rng.integers(-3, 4)), 0), a.dtype),
               a.astype(np.float32 if a.dtype.kind != "f" or a.itemsize == 8 else np.float64),
               np.repeat(a.reshape(-1), 2)[::2], a.astype(np.int64) if a.dtype.kind == "f"
               else a.astype(float), None, a.reshape(-1)[:0])[change]
    elif how == 2:  # hostile values: indices out of range, non-finite floats
        new = a.copy()
        if new.size:
            flat = new.reshape(-1)
            pool = (-1, 2**62, 2**31, -(2**40), 7) if a.dtype.kind in "iu" else (
                np.nan, np.inf, -np.inf, 1e308, -1e308)
            if a.dtype.kind in "iuf":
                flat[int(rng.integers(flat.size)):] = pool[int(rng.integers(len(pool)))]
    else:  # a height map of another type or shape
        new = a
        spec_at = next((i for i, v in enumerate(args) if isinstance(v, tuple) and len(v) == 3
                        and isinstance(v[0], int)), None)
        if spec_at is not None:
            kind, consts, hm = args[spec_at]
            hm = (np.zeros((4, 4), np.int64), np.zeros((1, 1)), np.zeros((2, 2, 2)),
                  np.zeros((8, 8))[::2, ::2], np.zeros((4, 4), ">f8"))[int(rng.integers(5))]
            args[spec_at] = (2, (0.0, 0.0, 0.0, 0.0, float(rng.choice([0.5, 0.0, -1.0,
                                                                         np.nan]))), hm)
    holder[k] = new
    if holder is not args:
        args[0] = tuple(holder)


def _an_array(name: str, args: list, rng):
    """A (holder, index) of an array argument: in the stage's tuple, or among fk's buffers."""
    if args and isinstance(args[0], tuple):
        items = [i for i, v in enumerate(args[0]) if isinstance(v, np.ndarray)]
        if items:
            return list(args[0]), items[int(rng.integers(len(items)))]
    items = [i for i, v in enumerate(args) if isinstance(v, np.ndarray)]
    return (args, items[int(rng.integers(len(items)))]) if items else (None, None)
