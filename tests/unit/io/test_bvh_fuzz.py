"""Malformed BVH input never escapes as anything but a clean `BVHSyntaxError` (or reads fine):
truncations of a real file at many positions, corrupted bytes, and hypothesis-made junk."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from testdata import DATA, DOG_SAMPLE, bounded
from tiers import cases, spread

from mkmquad_cli import BVHSyntaxError, read_bvh

GOOD = (DATA / "bad" / "good.bvh").read_bytes()


def read_or_clean_error(tmp_path, data: bytes, name="f.bvh"):
    p = tmp_path / name
    p.write_bytes(data)
    try:
        m = bounded(lambda: read_bvh(p))
    except BVHSyntaxError as e:
        assert e.file == str(p) and "\n" not in e.message
        return None
    assert np.isfinite(m.values).all()
    return m


def test_truncations_of_the_mixamo_file(tmp_path):
    """600 cuts of a real Mixamo export (names with colons)."""
    data = (DATA / "human_mixamo_freebvh.bvh").read_bytes()
    for cut in np.linspace(0, len(data) - 1, cases(600)).astype(int):
        read_or_clean_error(tmp_path, data[:cut])


def test_truncations_of_a_real_file(tmp_path):
    """Cut the real dog file at 400 positions spread over it (the hierarchy densely)."""
    data = DOG_SAMPLE.read_bytes()
    header_end = data.index(b"MOTION")
    cuts = sorted(set(np.linspace(0, header_end + 200, 250).astype(int).tolist()
                      + np.linspace(header_end, len(data) - 1, 150).astype(int).tolist()))
    read_ok = 0
    for cut in spread(cuts, fast=80):
        if read_or_clean_error(tmp_path, data[:cut]) is not None:
            read_ok += 1
    assert read_ok <= 2  # only a cut that lands exactly on a line end after the last row


def test_corrupted_bytes(tmp_path):
    rng = np.random.default_rng(7)
    for _ in range(cases(2000)):
        buf = bytearray(GOOD)
        for pos in rng.integers(0, len(buf), size=rng.integers(1, 4)):
            buf[pos] = int(rng.integers(0, 256))
        read_or_clean_error(tmp_path, bytes(buf))


@settings(max_examples=cases(2000), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(junk=st.binary(max_size=400))
def test_binary_junk(tmp_path, junk):
    read_or_clean_error(tmp_path, junk)


@settings(max_examples=cases(2000), deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(frames=st.text(alphabet="0123456789-e.", max_size=12),
       frame_time=st.text(alphabet="0123456789-e.naif", max_size=10),
       value=st.text(alphabet="0123456789-+e.naifx ", max_size=10))
def test_corrupted_numbers(tmp_path, frames, frame_time, value):
    text = GOOD.decode().replace("Frames: 2", f"Frames: {frames}").replace(
        "Frame Time: 0.0333333", f"Frame Time: {frame_time}").replace(
        "1 20 0 0 0 5 20 0 0", f"1 20 0 {value} 0 5 20 0 0")
    read_or_clean_error(tmp_path, text.encode())


@pytest.mark.parametrize("text", [
    "HIERARCHY\nROOT a\n{\n" * 3000,  # deep nesting, never closed
    "HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 99999999999999999999 Xposition\n}\nMOTION\n",
    "HIERARCHY\nROOT a\n{\nOFFSET 1e999 0 0\n}\nMOTION\nFrames: 0\nFrame Time: 0.1\n",
])
def test_hostile_headers(tmp_path, text):
    read_or_clean_error(tmp_path, text.encode("utf-8"))


def test_utf8_byte_order_mark_is_accepted(tmp_path):
    m = read_or_clean_error(tmp_path, b"\xef\xbb\xbf" + GOOD)
    assert m is not None and m.n_frames == 2


@pytest.mark.parametrize("encoding", ["utf-16", "utf-32", "utf-16-be"])
def test_wrong_encodings_fail_cleanly(tmp_path, encoding):
    assert read_or_clean_error(tmp_path, GOOD.decode().encode(encoding)) is None


def test_latin1_names_and_stray_high_bytes(tmp_path):
    """Non-UTF-8 bytes in names or numbers: a clean error or a read, never a traceback."""
    text = GOOD.replace(b"JOINT ", b"JOINT H\xe9", 1)
    read_or_clean_error(tmp_path, text)
    read_or_clean_error(tmp_path, GOOD.replace(b"0.0", b"0.\xff", 1))
