"""An S4D reader written from docs/s4d.md alone (struct, json, zlib, numpy; nothing of mkmquad
but the file it wrote), and the leg formula of the same page checked against the positions."""

from __future__ import annotations

import json
import struct
import zlib

import numpy as np
import pytest
from testdata import DATA, DOG_SAMPLE

SIGNATURE = bytes([0x89, 0x53, 0x34, 0x44, 0x0D, 0x0A, 0x1A, 0x0A])


def minimal_read(path):
    raw = open(path, "rb").read()
    if raw[:8] != SIGNATURE:
        raise ValueError("signature")
    major, hlen = struct.unpack("<II", raw[8:16])
    if major != 1:
        raise ValueError("major version")
    header = json.loads(raw[16:16 + hlen].decode("utf-8"))
    if header["format"] != "S4D" or not header["version"].startswith("1."):
        raise ValueError("format")
    data = 16 + hlen
    data += -data % 8
    arrays = {}
    for a in header["arrays"]:
        if a["offset"] % 8:
            raise ValueError("alignment")
        buf = raw[data + a["offset"]: data + a["offset"] + a["nbytes"]]
        if len(buf) != a["nbytes"] or zlib.crc32(buf) != a["crc32"]:
            raise ValueError("truncated or corrupted")
        arrays[a["name"]] = np.frombuffer(buf, dtype=np.dtype(a["dtype"])).reshape(a["shape"])
    return header, arrays


def quat_to_matrix(q):
    x, y, z, w = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    from mkmquad_cli.detect.limb_map import find_limb_map
    from mkmquad_cli.io.s4d import write_s4d
    from mkmquad_cli.pipelines.detect import run_detect
    from mkmquad_cli.pipelines.encode import encode_source
    from mkmquad_cli.pipelines.load import load

    src = load(DOG_SAMPLE)
    path = tmp_path_factory.mktemp("spec") / "dog.s4d"
    write_s4d(encode_source(src, run_detect(src, find_limb_map(src.points))), path)
    return path, src.points


def test_minimal_reader_reads_what_mkmquad_writes(written):
    from mkmquad_cli.io.s4d import read_s4d

    path, _ = written
    header, arrays = minimal_read(path)
    ours = read_s4d(path)
    assert header["frames"] == ours.n_frames and header["limbs"] == ["LF", "RF", "LH", "RH"]
    for name, a in arrays.items():
        assert np.array_equal(a, ours.arrays[name]), name
    assert minimal_read(DATA / "s4d" / "v1.0_synth_walk.s4d")[0]["version"] == "1.0"


def test_documented_leg_formula_gives_the_source_positions(written):
    """From the documented arrays and morphology, the extremity and wrist of every leg, in world
    positions, as the page says: E = S + limb·R·dir, W by z and y in the leg half-plane."""
    path, points = written
    header, a = minimal_read(path)
    b = header["body_size"]
    rot = quat_to_matrix(a["body_rotation"])
    root = a["root_position"] * b
    spine = header["spine"]
    names = list(points.names)
    for j, limb in enumerate(header["limbs"]):
        m = header["morphology"][limb]
        lengths = [v for k, v in m.items() if k != "joints"]
        upper, distal = lengths[0] + lengths[1], lengths[2] + lengths[3]
        attach = spine.index(header["spine_attach"][limb])
        shoulder = root + np.einsum("fij,fj->fi", rot, (a["spine_points"][:, attach]
                                                        + a["girdle_offsets"][:, j]) * b)
        s1, s2, s3 = a["leg_scalars"][:, j].T
        d = np.einsum("fij,fj->fi", rot, a["leg_direction"][:, j])
        pl = np.einsum("fij,fj->fi", rot, a["plane_leg"][:, j])
        limb_len = (upper + distal) * s3
        ext = shoulder + limb_len[:, None] * d
        z = ((upper * s1) ** 2 - (distal * s2) ** 2 + limb_len**2) / (2 * limb_len)
        y = np.sqrt(np.maximum((upper * s1) ** 2 - z**2, 0))
        wrist = shoulder + z[:, None] * d + y[:, None] * pl
        truth = points.positions
        np.testing.assert_allclose(shoulder, truth[:, names.index(m["joints"][0])], atol=1e-9 * b)
        np.testing.assert_allclose(ext, truth[:, names.index(m["joints"][4])], atol=1e-9 * b)
        np.testing.assert_allclose(wrist, truth[:, names.index(m["joints"][2])], atol=1e-6 * b)
