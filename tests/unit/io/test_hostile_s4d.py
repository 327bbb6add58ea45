"""Issue 18, point 7: the whole S4D header is validated on read (types, ranges, one consistent
tree), arrays outside the file and non-zero padding are refused, reconstruct never writes NaN."""

from __future__ import annotations

import json
import struct
import zlib
from dataclasses import replace

import numpy as np
import pytest
from testdata import DATA

from mkmquad_cli import MkmquadError
from mkmquad_cli.io.s4d import S4DFormatError, read_s4d

GOLDEN = DATA / "s4d" / "v1.0_synth_walk.s4d"


def parts():
    raw = GOLDEN.read_bytes()
    hlen = struct.unpack("<I", raw[12:16])[0]
    start = 16 + hlen + (-(16 + hlen) % 8)
    return json.loads(raw[16:16 + hlen]), bytearray(raw[start:])


def build(header: dict, data: bytes, pad: bytes | None = None) -> bytes:
    h = json.dumps(header).encode()
    lead = b"\x89S4D\r\n\x1a\n" + struct.pack("<II", 1, len(h)) + h
    return lead + (pad if pad is not None else b"\0" * (-len(lead) % 8)) + bytes(data)


def refused(tmp_path, raw: bytes, match: str):
    p = tmp_path / "bad.s4d"
    p.write_bytes(raw)
    with pytest.raises(S4DFormatError, match=match) as e:
        read_s4d(p)
    assert "\n" not in str(e.value)


def skeleton_edit(edit):
    header, data = parts()
    sk = json.loads(json.dumps(header["skeleton"]))
    edit(sk)
    return build(dict(header, skeleton=sk), data)


@pytest.mark.parametrize("edit, match", [
    (lambda s: s["parents"].__setitem__(3, -2), "every other point after its parent"),
    (lambda s: s["parents"].__setitem__(3, -1), "every other point after its parent"),  # 2 roots
    (lambda s: s["parents"].__setitem__(3, 10**30), "after its parent"),
    (lambda s: s["parents"].__setitem__(3, float("inf")), "parents must be integers"),
    (lambda s: s["parents"].__setitem__(3, 1.5), "parents must be integers"),
    (lambda s: s["channels"].__setitem__(0, s["channels"][0] + ["Xrotation"]), "up to 6 distinct"),
    (lambda s: s["end_site"].__setitem__(1, True), "end site has a child|has channels"),
    (lambda s: s.__setitem__("end_site", [not e for e in s["end_site"]]), "root cannot be"),
    (lambda s: s["names"].__setitem__(2, []), "printable strings"),
    (lambda s: s["names"].__setitem__(2, "a\nMOTION"), "printable strings"),
    (lambda s: s["names"].__setitem__(2, s["names"][1]), "unique"),
    (lambda s: s["offsets"].__setitem__(1, [1e308, 0, 0]), "offsets"),
    (lambda s: s.__setitem__("offsets", s["offsets"][:-1]), "one entry per name"),
])
def test_inconsistent_skeletons_are_refused(tmp_path, edit, match):
    refused(tmp_path, skeleton_edit(edit), match)


@pytest.mark.parametrize("field, value, match", [
    ("frames", 10**30, "'frames'"),
    ("fps", 1e308, "'fps'"),
    ("body_size", float("inf"), "'body_size'"),
    ("spine", [float("nan")], "'spine'"),
    ("root", [], "'root'"),
])
def test_absurd_header_values_are_refused(tmp_path, field, value, match):
    header, data = parts()
    refused(tmp_path, build(dict(header, **{field: value}), data), match)


@pytest.mark.parametrize("edit", [
    lambda e: e.pop("shape"), lambda e: e.__setitem__("name", []),
    lambda e: e.__setitem__("name", float("nan")), lambda e: e.__setitem__("offset", -8),
    lambda e: e.__setitem__("crc32", "x"), lambda e: e.__setitem__("nbytes", True),
])
def test_malformed_array_entries_are_refused(tmp_path, edit):
    header, data = parts()
    header["arrays"][3] = dict(header["arrays"][3])
    edit(header["arrays"][3])
    refused(tmp_path, build(header, data), "'arrays' entry is malformed")


def test_arrays_outside_the_file_and_nonzero_padding_are_refused(tmp_path):
    header, data = parts()
    later = {"name": "from_a_later_minor", "dtype": "<f8", "shape": [1], "offset": len(data) + 8,
             "nbytes": 8, "crc32": 0}
    refused(tmp_path, build(dict(header, arrays=header["arrays"] + [later]), data),
            "from_a_later_minor lies outside the file")
    lead = 16 + len(json.dumps(header).encode())
    if lead % 8:  # the header's own padding
        refused(tmp_path, build(header, data, pad=b"\x01" * (-lead % 8)), "padding after the header")
    first = min(header["arrays"], key=lambda e: e["offset"])  # a gap between arrays
    moved = [dict(e, offset=e["offset"] + 8) for e in header["arrays"]]
    refused(tmp_path, build(dict(header, arrays=moved), b"\x07" + b"\0" * 7 + data),
            f"non-zero padding before array {first['name']}")
    # the same gap, zero: a valid file (a reader skips what it does not know)
    p = tmp_path / "ok.s4d"
    p.write_bytes(build(dict(header, arrays=moved), b"\0" * 8 + data))
    assert read_s4d(p).n_frames == header["frames"]


def noisy(data: bytearray, header: dict, name: str, rng) -> dict:
    e = next(a for a in header["arrays"] if a["name"] == name)
    a = np.frombuffer(data, "<f8", e["nbytes"] // 8, e["offset"]).copy()
    a += rng.normal(0, 3, a.shape)
    data[e["offset"]:e["offset"] + e["nbytes"]] = a.tobytes()
    return dict(header, arrays=[dict(x, crc32=zlib.crc32(a.tobytes())) if x is e else x
                                for x in header["arrays"]])


@pytest.mark.parametrize("name", ["leg_scalars", "leg_direction", "plane_leg", "spine_lateral"])
def test_noise_in_leg_arrays_is_refused_on_read(tmp_path, name):
    header, data = parts()
    header = noisy(data, header, name, np.random.default_rng(1))
    refused(tmp_path, build(header, data), f"array {name}: ")


def test_reconstruct_never_writes_nan():
    """A motion built in memory is not checked as a file is: reconstruct itself refuses to
    write non-finite values (3σ noise on the leg scalars made 93 NaN rows before)."""
    from mkmquad_cli.encode.reconstruct import reconstruct
    from mkmquad_cli.encode.targets import original_target

    nm = read_s4d(GOLDEN)
    arrays = dict(nm.arrays)
    arrays["leg_scalars"] = arrays["leg_scalars"] + np.random.default_rng(0).normal(
        0, 3, arrays["leg_scalars"].shape)
    bad = replace(nm, arrays=arrays)
    with np.errstate(all="ignore"), pytest.raises(MkmquadError, match="not finite at frame"):
        reconstruct(bad, original_target(bad))
    good = reconstruct(nm, original_target(nm))
    assert np.isfinite(good.motion.values).all()
