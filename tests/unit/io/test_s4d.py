"""S4D v1: lossless round trip, the golden file, and clean refusals of damaged files."""

from __future__ import annotations

import json
import struct
import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from testdata import DATA, DOG_SAMPLE, bounded
from tiers import cases, spread

from mkmquad_cli.detect.limb_map import find_limb_map
from mkmquad_cli.io.s4d import S4DFormatError, read_s4d, read_s4d_header, write_s4d
from mkmquad_cli.pipelines.detect import run_detect
from mkmquad_cli.pipelines.encode import encode_source
from mkmquad_cli.pipelines.load import load

GOLDEN = DATA / "s4d" / "v1.0_synth_walk.s4d"


@pytest.fixture(scope="module")
def dog_s4d(tmp_path_factory):
    src = load(DOG_SAMPLE)
    nm = encode_source(src, run_detect(src, find_limb_map(src.points)))
    path = tmp_path_factory.mktemp("s4d") / "dog.s4d"
    write_s4d(nm, path)
    return nm, path


def test_round_trip_is_bit_identical(dog_s4d, tmp_path):
    nm, path = dog_s4d
    back = read_s4d(path)
    for name, a in nm.arrays.items():
        assert back.arrays[name].dtype == a.dtype or a.dtype == np.float64
        assert np.array_equal(back.arrays[name], a), name
    assert back.skeleton.names == nm.skeleton.names
    assert np.array_equal(back.skeleton.offsets, nm.skeleton.offsets)
    assert back.frame_time == nm.frame_time and back.body_size == nm.body_size
    assert back.morphology == nm.morphology and back.pattern == nm.pattern
    again = tmp_path / "again.s4d"
    write_s4d(back, again)
    assert again.read_bytes() == path.read_bytes()  # deterministic, and stable through a read


def test_golden_file_of_version_1_0_reads():
    nm = read_s4d(GOLDEN)
    assert nm.n_frames > 0 and nm.pattern["pattern"] == "unguligrade"
    assert read_s4d_header(GOLDEN)["version"] == "1.0"


def _parts(path):
    raw = path.read_bytes()
    hlen = struct.unpack("<I", raw[12:16])[0]
    return raw, json.loads(raw[16:16 + hlen]), hlen


def _rebuild(header: dict, data: bytes, major: int = 1) -> bytes:
    h = json.dumps(header).encode()
    lead = b"\x89S4D\r\n\x1a\n" + struct.pack("<II", major, len(h)) + h
    return lead + b"\0" * (-len(lead) % 8) + data


def _data(raw: bytes, hlen: int) -> bytes:
    start = 16 + hlen + (-(16 + hlen) % 8)
    return raw[start:]


def test_wrong_signature_and_versions_fail_cleanly(dog_s4d, tmp_path):
    _, path = dog_s4d
    raw, header, hlen = _parts(path)
    bad = tmp_path / "bad.s4d"
    bad.write_bytes(b"HIERARCHY\n" + raw[10:])
    with pytest.raises(S4DFormatError, match="byte 0: not an S4D file"):
        read_s4d(bad)
    bad.write_bytes(_rebuild(header, _data(raw, hlen), major=2))
    with pytest.raises(S4DFormatError, match="major version 2"):
        read_s4d(bad)
    header2 = dict(header, version="2.0")
    bad.write_bytes(_rebuild(header2, _data(raw, hlen)))
    with pytest.raises(S4DFormatError, match="disagrees with the binary major"):
        read_s4d(bad)


def test_inconsistent_counts_fail_cleanly(dog_s4d, tmp_path):
    _, path = dog_s4d
    raw, header, hlen = _parts(path)
    bad = tmp_path / "bad.s4d"
    bad.write_bytes(_rebuild(dict(header, frames=header["frames"] + 1), _data(raw, hlen)))
    with pytest.raises(S4DFormatError, match="header's counts need"):
        read_s4d(bad)
    bad.write_bytes(_rebuild(dict(header, spine=header["spine"][:-1]), _data(raw, hlen)))
    with pytest.raises(S4DFormatError, match="spine_u"):
        read_s4d(bad)
    arrays = [dict(a) for a in header["arrays"]]
    arrays[0]["crc32"] ^= 1
    bad.write_bytes(_rebuild(dict(header, arrays=arrays), _data(raw, hlen)))
    with pytest.raises(S4DFormatError, match="CRC-32"):
        read_s4d(bad)


def test_non_finite_values_are_refused(dog_s4d, tmp_path):
    _, path = dog_s4d
    raw, header, hlen = _parts(path)
    data = bytearray(_data(raw, hlen))
    entry = next(a for a in header["arrays"] if a["name"] == "leg_scalars")
    data[entry["offset"]:entry["offset"] + 8] = struct.pack("<d", float("nan"))
    arrays = [dict(a, crc32=zlib.crc32(bytes(data[a["offset"]:a["offset"] + a["nbytes"]])))
              for a in header["arrays"]]
    bad = tmp_path / "nan.s4d"
    bad.write_bytes(_rebuild(dict(header, arrays=arrays), bytes(data)))
    with pytest.raises(S4DFormatError, match="leg_scalars: non-finite value at frame 0"):
        read_s4d(bad)


def test_truncation_anywhere_fails_cleanly(tmp_path):
    """Every cut in the header and lead, and 300 spread over the data."""
    raw = GOLDEN.read_bytes()
    hlen = struct.unpack("<I", raw[12:16])[0]
    cuts = list(range(0, 16 + hlen + 8)) + list(np.linspace(16 + hlen + 8, len(raw) - 1, 300,
                                                            dtype=int))
    bad = tmp_path / "cut.s4d"
    for n in spread(cuts, fast=150):
        bad.write_bytes(raw[:n])
        with pytest.raises(S4DFormatError):
            bounded(lambda: read_s4d(bad))


@settings(max_examples=cases(1500), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_corrupted_bytes_end_in_a_clean_error_or_a_valid_motion(tmp_path_factory, data):
    """Random byte changes (header and data): never an exception other than S4DFormatError."""
    raw = bytearray(GOLDEN.read_bytes())
    for _ in range(data.draw(st.integers(1, 8))):
        where = data.draw(st.integers(0, len(raw) - 1))
        raw[where] = data.draw(st.integers(0, 255))
    path = tmp_path_factory.mktemp("fuzz") / "f.s4d"
    path.write_bytes(bytes(raw))
    try:
        nm = bounded(lambda: read_s4d(path))
    except S4DFormatError as e:
        assert str(path) in str(e)
    else:
        assert all(np.all(np.isfinite(a)) for a in nm.arrays.values())


@settings(max_examples=cases(500), deadline=None)
@given(st.data())
def test_hostile_headers_fail_cleanly(tmp_path_factory, data):
    """Header fields replaced by junk of every JSON type."""
    raw = GOLDEN.read_bytes()
    hlen = struct.unpack("<I", raw[12:16])[0]
    header = json.loads(raw[16:16 + hlen])
    junk = st.one_of(st.none(), st.booleans(), st.integers(-2**40, 2**40),
                     st.floats(allow_nan=True), st.text(max_size=5),
                     st.lists(st.integers(), max_size=3), st.dictionaries(st.text(max_size=3),
                                                                          st.integers(), max_size=2))
    key = data.draw(st.sampled_from(sorted(header)))
    header[key] = data.draw(junk)
    path = tmp_path_factory.mktemp("hdr") / "h.s4d"
    path.write_bytes(_rebuild(header, _data(raw, hlen)))
    try:
        bounded(lambda: read_s4d(path))
    except S4DFormatError:
        pass


def test_every_missing_header_field_fails_cleanly(tmp_path):
    """Each field of the header removed in turn (a corrupted key name): a clean error, or a
    valid motion where the field is optional. Found by the byte-corruption test: a missing
    'skeleton' ended in a KeyError."""
    raw = GOLDEN.read_bytes()
    hlen = struct.unpack("<I", raw[12:16])[0]
    header = json.loads(raw[16:16 + hlen])
    for key in sorted(header):
        path = tmp_path / f"no_{key}.s4d"
        path.write_bytes(_rebuild({k: v for k, v in header.items() if k != key}, _data(raw, hlen)))
        try:
            read_s4d(path)
        except S4DFormatError:
            continue
        assert key in ("axes", "loop"), key  # the optional ones: read without them


def test_hostile_sizes_are_refused_before_allocating(tmp_path):
    """A header claiming 4 GB, or arrays of a billion frames, fail fast and small."""
    raw = GOLDEN.read_bytes()
    bad = tmp_path / "big.s4d"
    bad.write_bytes(raw[:12] + struct.pack("<I", 2**32 - 1) + raw[16:])
    with pytest.raises(S4DFormatError, match="header length"):
        bounded(lambda: read_s4d(bad), megabytes=50)
    _, header, hlen = _parts(GOLDEN)
    huge = dict(header, frames=10**9)
    huge["arrays"] = [dict(a, shape=[10**9] + a["shape"][1:]) for a in header["arrays"]]
    bad.write_bytes(_rebuild(huge, _data(raw, hlen)))
    with pytest.raises(S4DFormatError):
        bounded(lambda: read_s4d(bad), megabytes=50)
