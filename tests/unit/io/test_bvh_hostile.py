"""Hostile and real-world BVH layouts (issue 18, points 5 and 6): impossible values are clean
errors, hostile blanks do not blow memory up, nesting is bounded, and every layout exporters
write reads to the same numbers by both the streamed fast path and the careful one."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest
from testdata import DATA

from mkmquad_cli import BVHSyntaxError, read_bvh
from mkmquad_cli.io import bvh_values
from mkmquad_cli.io.bvh import MAX_DEPTH

# the small valid file the malformed fixtures are made from (tests/data/make_bad_bvh.py)
HEADER = ((DATA / "bad" / "good.bvh").read_text().split("Frames:")[0]
          + "Frames: {n}\nFrame Time: 0.0333333\n")
ROWS = np.random.default_rng(5).normal(0, 40, (50, 9)).round(4)


def bvh_bytes(rows, sep=" ", lead="", trail="", end="\n", last_end=True, frame_time="0.0333333"):
    head = HEADER.replace("{n}", str(len(rows))).replace("0.0333333", frame_time)
    body = end.join(lead + sep.join(repr(float(v)) for v in r) + trail for r in rows)
    return (head.replace("\n", end) + body + (end if last_end else "")).encode()


def put(tmp_path, data: bytes, name="h.bvh"):
    p = tmp_path / name
    p.write_bytes(data)
    return p


LAYOUTS = {
    "clean": {},
    "crlf and a trailing blank (the sample dog file)": {"end": "\r\n", "trail": " "},
    "tabs": {"sep": "\t"},
    "tab-separated, trailing tab, CRLF": {"sep": "\t", "trail": "\t", "end": "\r\n"},
    "leading blanks": {"lead": "  "},
    "runs of blanks (aligned columns)": {"sep": "   "},
    "last row with a blank and no line end": {"trail": " ", "last_end": False},
    "last row with a tab and no line end, CRLF": {"trail": "\t", "last_end": False, "end": "\r\n"},
}


@pytest.mark.parametrize("careful", [False, True], ids=["fast path", "careful path"])
@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_every_layout_reads_the_same_numbers(tmp_path, monkeypatch, layout, careful):
    if careful:
        monkeypatch.setattr(bvh_values, "_fast", lambda *a: False)
    m = read_bvh(put(tmp_path, bvh_bytes(ROWS, **LAYOUTS[layout])))
    np.testing.assert_array_equal(m.values, ROWS)  # repr round-trips: bit-identical


def test_fast_path_is_taken_for_real_formats(tmp_path, monkeypatch):
    """CRLF + trailing blanks and tabs are not sent to the careful path."""
    def refuse(*a):
        raise AssertionError("careful path used")

    monkeypatch.setattr(bvh_values, "_careful", refuse)
    for layout in ("clean", "crlf and a trailing blank (the sample dog file)", "tabs",
                   "tab-separated, trailing tab, CRLF", "leading blanks",
                   "last row with a blank and no line end"):
        read_bvh(put(tmp_path, bvh_bytes(ROWS, **LAYOUTS[layout])))


def test_a_value_in_the_blank_column_is_not_dropped(tmp_path):
    """The first row ends in a blank; a later row has one value too many there."""
    data = bvh_bytes(ROWS, trail=" ").decode().splitlines()
    k = len(HEADER.splitlines()) + 9  # the 10th frame row
    data[k] += "7.5"
    with pytest.raises(BVHSyntaxError, match="10 values, the hierarchy declares 9") as e:
        read_bvh(put(tmp_path, ("\n".join(data) + "\n").encode()))
    assert e.value.line == k + 1


def test_tiny_frame_time_is_a_clean_error(tmp_path):
    with pytest.raises(BVHSyntaxError, match="frame rate above") as e:
        read_bvh(put(tmp_path, bvh_bytes(ROWS, frame_time="5e-324")))
    assert e.value.line == 18


def test_offsets_that_overflow_name_the_joint(tmp_path):
    data = bvh_bytes(ROWS).replace(b"OFFSET 0 -10 0\n    CHANNELS", b"OFFSET 1e308 1e308 0\n    CHANNELS")
    with pytest.raises(BVHSyntaxError, match="joint 'Leg'.*overflow") as e:
        read_bvh(put(tmp_path, data))
    assert e.value.line == 6
    huge_root = ROWS.copy()
    huge_root[3, 1] = 1.5e308  # a root position channel
    with pytest.raises(BVHSyntaxError, match="joint 'Hips'"):
        read_bvh(put(tmp_path, bvh_bytes(huge_root)))


def test_large_but_finite_offsets_still_read(tmp_path):
    data = bvh_bytes(ROWS).replace(b"OFFSET 0 -10 0\n    CHANNELS", b"OFFSET 1e200 0 0\n    CHANNELS")
    assert read_bvh(put(tmp_path, data)).skeleton.offsets[1, 0] == 1e200


def nested(depth: int) -> bytes:
    lines = ["HIERARCHY", "ROOT J0", "{", "OFFSET 0 0 0", "CHANNELS 3 Xposition Yposition Zposition"]
    for k in range(1, depth):
        lines += [f"JOINT J{k}", "{", "OFFSET 0 1 0", "CHANNELS 0"]
    lines += ["}"] * depth + ["MOTION", "Frames: 1", "Frame Time: 0.1", "0 0 0"]
    return ("\n".join(lines) + "\n").encode()


@pytest.mark.parametrize("depth", [MAX_DEPTH + 1, 10_000, 50_000])
def test_nesting_beyond_the_limit_is_a_clean_error(tmp_path, depth):
    t0 = time.perf_counter()
    with pytest.raises(BVHSyntaxError, match=f"deeper than {MAX_DEPTH} levels") as e:
        read_bvh(put(tmp_path, nested(depth)))
    assert e.value.line == 4 * MAX_DEPTH + 2  # the JOINT line of the first joint too deep
    assert time.perf_counter() - t0 < 10  # a bound against a hang (was 111 s), not a speed test


def flat(n_joints: int, one_line: bool) -> bytes:
    parts = ["HIERARCHY", "ROOT R", "{", "OFFSET 0 0 0", "CHANNELS 3 Xposition Yposition Zposition"]
    for k in range(n_joints):
        parts += [f"JOINT J{k}", "{", "OFFSET 0 1 0", "CHANNELS 0", "}"]
    parts += ["}"]
    head = (" " if one_line else "\n").join(parts)
    return (head + "\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n").encode()


@pytest.mark.slow  # a timing ratio over several hierarchy sizes
def test_hierarchy_parsing_is_linear(tmp_path):
    """Ten times the joints (all on one line, the worst case for a token queue) costs about ten
    times as much: the ratio of the per-joint costs, in one run, best of three."""
    def per_joint(n):
        p = put(tmp_path, flat(n, one_line=True), name=f"flat{n}.bvh")
        best = min(_timed(lambda: read_bvh(p)) for _ in range(3))
        return best / n

    small, large = per_joint(2_000), per_joint(20_000)
    assert large / small < 3.0, (small, large)  # a queue popped from its front gives ~10


def _timed(fn) -> float:
    t0 = time.process_time()
    fn()
    return time.process_time() - t0


_PEAK = """
import resource, sys
from mkmquad_cli import read_bvh
read_bvh(sys.argv[2])  # warm the code pages up
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
m = read_bvh(sys.argv[1])
print((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - base) * 1024, m.values.nbytes)
"""


@pytest.mark.slow
@pytest.mark.parametrize("row", [0, 30])
def test_twenty_million_blanks_after_one_value(tmp_path, row):
    """2e7 blanks after one value of a row (the first, or a later one) read as one blank; the
    peak memory growth stays a small multiple of the file, not gigabytes."""
    text = bvh_bytes(ROWS).decode().splitlines(keepends=True)
    k = len(HEADER.splitlines()) + row
    fields = text[k].split(" ")
    text[k] = fields[0] + " " * 20_000_000 + " ".join(fields[1:])
    big = put(tmp_path, "".join(text).encode(), name="blanks.bvh")
    small = put(tmp_path, bvh_bytes(ROWS), name="small.bvh")
    np.testing.assert_array_equal(read_bvh(big).values, ROWS)
    out = subprocess.run([sys.executable, "-c", _PEAK, str(big), str(small)], capture_output=True,
                         text=True, check=True).stdout.split()
    assert int(out[0]) < 5 * big.stat().st_size, out  # was a MemoryError at 2 GB
