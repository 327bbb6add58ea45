"""Every malformed-file rule has a real malformed file (tests/data/bad, made by make_bad_bvh.py)
and fails with the file, the line and the problem."""

from __future__ import annotations

import time

import pytest
from testdata import DATA

from mkmquad_cli import BVHSyntaxError, read_bvh

BAD = DATA / "bad"

# file -> (line, words the message must contain)
EXPECTED = {
    "no_hierarchy.bvh": (1, "missing HIERARCHY"),
    "no_motion.bvh": (15, "missing MOTION"),
    "unclosed_brace.bvh": (15, "unbalanced braces"),
    "extra_brace.bvh": (16, "unbalanced braces"),
    "frames_too_many.bvh": (20, "'Frames: 3' but 2 frame rows"),
    "frames_too_few.bvh": (20, "more frame rows than 'Frames: 1'"),
    "short_row.bvh": (20, "8 values, the hierarchy declares 9"),
    "long_row.bvh": (20, "10 values, the hierarchy declares 9"),
    "non_numeric.bvh": (20, "'abc' is not a number"),
    "nan_value.bvh": (20, "not finite"),
    "inf_value.bvh": (20, "not finite"),
    "frame_time_zero.bvh": (18, "must be a positive number"),
    "frame_time_negative.bvh": (18, "must be a positive number"),
    "duplicate_name.bvh": (6, "duplicate joint name 'Hips'"),
    "two_roots.bvh": (16, "second ROOT"),
    "bad_offset.bvh": (8, "not a number"),
    "bad_channel.bvh": (5, "unknown channel 'Wrotation'"),
    "huge_frame_count.bvh": (17, "can hold at most"),
    "truncated.bvh": (20, "3 values"),
    "binary_junk.bvh": (2, "not UTF-8"),
}


def test_fixture_set_is_complete():
    assert {p.name for p in BAD.glob("*.bvh")} == set(EXPECTED) | {"good.bvh"}


def test_good_fixture_reads():
    assert read_bvh(BAD / "good.bvh").n_frames == 2


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_malformed_file_fails_with_line_and_reason(name):
    line, words = EXPECTED[name]
    with pytest.raises(BVHSyntaxError) as info:
        read_bvh(BAD / name)
    e = info.value
    assert e.file == str(BAD / name)
    assert e.line == line, str(e)
    assert words in e.message, str(e)
    assert "\n" not in str(e)
    assert str(e).startswith(f"{BAD / name}:{line}: ")


def test_huge_frame_count_is_refused_before_allocating():
    t0 = time.perf_counter()
    with pytest.raises(BVHSyntaxError):
        read_bvh(BAD / "huge_frame_count.bvh")
    assert time.perf_counter() - t0 < 5  # a bound against a hang, not a speed test


def test_missing_file_is_a_clean_error(tmp_path):
    with pytest.raises(BVHSyntaxError, match="cannot open"):
        read_bvh(tmp_path / "nope.bvh")


def test_empty_file(tmp_path):
    p = tmp_path / "empty.bvh"
    p.write_bytes(b"")
    with pytest.raises(BVHSyntaxError, match="missing HIERARCHY"):
        read_bvh(p)
