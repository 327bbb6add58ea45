"""S4D v1: read and write `NormalizedMotion` files. The format is specified in docs/s4d.md.

Layout: an 8-byte signature, the major version and the header length (two little-endian
uint32), a UTF-8 JSON header, zero padding to a multiple of 8 bytes, then the arrays, raw and
little-endian, each at the 8-aligned offset (from the start of the data) the header gives, with
its CRC-32. Everything is validated on read; any failure is an `S4DFormatError` naming the file
and the byte offset or header field at fault.
"""

from __future__ import annotations

import json
import math
import struct
import zlib
from pathlib import Path

import numpy as np

from ..core.errors import MkmquadError
from ..core.limbs import LIMBS
from ..core.normalized import CHANNELS, NormalizedMotion
from ..core.skeleton import CHANNEL_NAMES, Skeleton
from .atomic import atomic_write

SIGNATURE = b"\x89S4D\r\n\x1a\n"
MAJOR, MINOR = 1, 0
#: A header larger than this is refused before it is read (hostile length fields).
MAX_HEADER_BYTES = 64 * 1024 * 1024
_DTYPES = {"<f8": np.dtype("<f8"), "|u1": np.dtype("u1")}


class S4DFormatError(MkmquadError):
    """A file is not a valid S4D file (signature, version, header or arrays)."""


def _shapes(n: int, s: int, g: int) -> dict[str, tuple[tuple[int, ...], str]]:
    legs = (n, 4, 3)
    return {"root_position": ((n, 3), "<f8"), "body_rotation": ((n, 4), "<f8"),
            "spine_points": ((n, s, 3), "<f8"), "spine_lateral": ((n, s, 3), "<f8"),
            "girdle_offsets": (legs, "<f8"), "segment_offsets": ((n, g, 3), "<f8"),
            "leg_direction": (legs, "<f8"), "leg_scalars": (legs, "<f8"),
            "plane_leg": (legs, "<f8"), "plane_upper": (legs, "<f8"),
            "plane_distal": (legs, "<f8"), "support": ((n, 4), "|u1")}


# --------------------------------------------------------------------------- write


def write_s4d(nm: NormalizedMotion, path: str | Path) -> None:
    """Write ``nm`` to ``path`` atomically."""
    n = nm.n_frames
    shapes = _shapes(n, len(nm.spine), len(nm.segments))
    entries, blobs, offset = [], [], 0
    for name in CHANNELS:
        shape, dt = shapes[name]
        a = np.ascontiguousarray(nm.arrays[name], dtype=_DTYPES[dt])
        if a.shape != shape:
            raise ValueError(f"{name} has shape {a.shape}, expected {shape}")
        raw = a.tobytes()
        entries.append({"name": name, "dtype": dt, "shape": list(shape), "offset": offset,
                        "nbytes": len(raw), "crc32": zlib.crc32(raw)})
        blobs.append(raw)
        pad = -len(raw) % 8 if name != CHANNELS[-1] else 0  # the file ends with the last array
        blobs.append(b"\0" * pad)
        offset += len(raw) + pad
    header = json.dumps(_header(nm, entries), separators=(",", ":"), allow_nan=False).encode()
    lead = SIGNATURE + struct.pack("<II", MAJOR, len(header)) + header
    lead += b"\0" * (-len(lead) % 8)
    with atomic_write(path, "wb") as f:
        f.write(lead)
        for b in blobs:
            f.write(b)


def _header(nm: NormalizedMotion, entries: list[dict]) -> dict:
    sk = nm.skeleton
    return {
        "format": "S4D", "version": f"{MAJOR}.{MINOR}", "frames": nm.n_frames, "fps": nm.fps,
        "frame_time": nm.frame_time, "units": nm.units, "source": nm.source,
        "axes": {"up": "y", "handedness": "right"}, "body_size": nm.body_size, "root": nm.root,
        "limbs": list(LIMBS), "spine": list(nm.spine), "spine_u": [float(u) for u in nm.spine_u],
        "spine_attach": dict(nm.spine_attach), "segments": list(nm.segments),
        "segment_parents": list(nm.segment_parents), "morphology": nm.morphology,
        "constraints": {"support_codes": {"0": "swing", "1": "stance", "2": "unknown"},
                        "pattern": nm.pattern, "ground": nm.ground},
        "skeleton": None if sk is None else {
            "names": list(sk.names), "parents": [int(p) for p in sk.parents],
            "offsets": sk.offsets.tolist(), "channels": [list(c) for c in sk.channels],
            "end_site": [bool(e) for e in sk.is_end_site]},
        "loop": nm.loop,
        "arrays": entries,
    }


# --------------------------------------------------------------------------- read


def is_s4d(path: str | Path) -> bool:
    """Whether the file starts with the S4D signature."""
    try:
        with open(path, "rb") as f:
            return f.read(len(SIGNATURE)) == SIGNATURE
    except OSError:
        return False


def read_s4d_header(path: str | Path) -> dict:
    """The validated JSON header alone (cheap: the arrays are not read)."""
    path = Path(path)
    with open(path, "rb") as f:
        header, _ = _read_header(f, path, path.stat().st_size)
    return header


def read_s4d(path: str | Path) -> NormalizedMotion:
    """Read and validate an S4D file."""
    path = Path(path)
    size = path.stat().st_size
    with open(path, "rb") as f:
        header, data_start = _read_header(f, path, size)
        # One buffer for every array (numpy views into it): no bytes object, no second copy.
        data = np.empty(max(size - data_start, 0), np.uint8)
        got = f.readinto(memoryview(data))
        data = data[:got]
    n = header["frames"]
    shapes = _shapes(n, len(header["spine"]), len(header["segments"]))
    arrays = {}
    listed = {e.get("name") for e in header["arrays"] if isinstance(e, dict)}
    for name in CHANNELS:
        if name not in listed:
            raise S4DFormatError(f"header: array {name!r} is missing", path)
    for e in header["arrays"]:
        name = e.get("name") if isinstance(e, dict) else None
        if name not in shapes:
            continue  # an array of a later minor version: readers skip what they do not know
        arrays[name] = _read_array(e, shapes[name], data, data_start, path)
    # Arrays this reader skips (a later minor version) still count toward the file's end.
    end = max(e["offset"] + e["nbytes"] for e in header["arrays"] if isinstance(e, dict)
              and isinstance(e.get("offset"), int) and isinstance(e.get("nbytes"), int))
    if len(data) > end:
        raise S4DFormatError(f"byte {data_start + end}: {len(data) - end} bytes after the last "
                             "array (two files joined?)", path)
    _check_values(arrays, path)
    sk = _skeleton(header["skeleton"], path)
    return NormalizedMotion(
        fps=header["fps"], frame_time=header["frame_time"], source=header["source"],
        units=header["units"], root=header["root"], body_size=header["body_size"],
        morphology=header["morphology"], spine=tuple(header["spine"]),
        spine_u=np.array(header["spine_u"], float), spine_attach=header["spine_attach"],
        segments=tuple(header["segments"]), segment_parents=tuple(header["segment_parents"]),
        pattern=header["constraints"]["pattern"], ground=header["constraints"]["ground"],
        skeleton=sk, arrays=arrays, loop=_loop(header.get("loop"), path))


def _read_header(f, path: Path, size: int) -> tuple[dict, int]:
    lead = f.read(16)
    if len(lead) < 16 or lead[:8] != SIGNATURE:
        what = "too short" if len(lead) < 16 else "wrong signature"
        raise S4DFormatError(f"byte 0: not an S4D file ({what})", path)
    major, length = struct.unpack("<II", lead[8:16])
    if major != MAJOR:
        raise S4DFormatError(f"byte 8: S4D major version {major}; this reader reads version "
                             f"{MAJOR}", path)
    if length > min(MAX_HEADER_BYTES, size - 16):
        raise S4DFormatError(f"byte 12: header length {length} runs past the end of the file "
                             f"({size} bytes): truncated?", path)
    raw = f.read(length)
    try:
        header = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as e:
        raise S4DFormatError(f"byte 16: header is not UTF-8 JSON ({e})", path) from None
    _check_header(header, path)
    data_start = 16 + length + (-(16 + length) % 8)
    f.seek(data_start)
    return header, data_start


def _need(header: dict, key: str, kind, path: Path, check=None):
    value = header.get(key)
    ok = isinstance(value, kind) and not isinstance(value, bool) if kind is not bool else \
        isinstance(value, bool)
    if not ok or (check is not None and not check(value)):
        raise S4DFormatError(f"header: field {key!r} is missing or invalid ({value!r:.60})", path)
    return value


def _check_header(h, path: Path) -> None:
    if not isinstance(h, dict):
        raise S4DFormatError("header: not a JSON object", path)
    if h.get("format") != "S4D":
        raise S4DFormatError(f"header: format is {h.get('format')!r}, not 'S4D'", path)
    version = _need(h, "version", str, path)
    if not version.startswith(f"{MAJOR}."):
        raise S4DFormatError(f"header: version {version!r} disagrees with the binary major "
                             f"version {MAJOR}", path)
    _need(h, "frames", int, path, lambda v: v >= 0)
    positive = lambda v: math.isfinite(v) and v > 0  # noqa: E731
    _need(h, "fps", (int, float), path, positive)
    _need(h, "frame_time", (int, float), path, positive)
    _need(h, "body_size", (int, float), path, positive)
    for key in ("units", "source", "root"):
        _need(h, key, str, path)
    strings = lambda v: all(isinstance(x, str) for x in v)  # noqa: E731
    _need(h, "spine", list, path, lambda v: len(v) >= 1 and strings(v))
    _need(h, "spine_u", list, path, lambda v: len(v) == len(h["spine"]) and all(
        isinstance(x, (int, float)) and math.isfinite(x) for x in v))
    if h["root"] not in h["spine"]:
        raise S4DFormatError("header: the root is not one of the spine points", path)
    _need(h, "segments", list, path, strings)
    _need(h, "segment_parents", list, path, lambda v: len(v) == len(h["segments"]) and strings(v))
    _need(h, "spine_attach", dict, path, lambda v: set(v) == set(LIMBS))
    if h.get("limbs") != list(LIMBS):
        raise S4DFormatError(f"header: limbs must be {list(LIMBS)}", path)
    morph = _need(h, "morphology", dict, path, lambda v: set(LIMBS) <= set(v))
    for k in LIMBS:
        joints = morph[k].get("joints") if isinstance(morph[k], dict) else None
        if not (isinstance(joints, list) and len(joints) == 5
                and all(j is None or isinstance(j, str) for j in joints)):
            raise S4DFormatError(f"header: morphology.{k}.joints must list 5 joint names", path)
    cons = _need(h, "constraints", dict, path)
    if not isinstance(cons.get("pattern"), dict) or not isinstance(cons.get("ground"), dict):
        raise S4DFormatError("header: constraints need 'pattern' and 'ground' objects", path)
    _need(h, "arrays", list, path)
    if "skeleton" not in h or (h["skeleton"] is not None and not isinstance(h["skeleton"], dict)):
        raise S4DFormatError("header: field 'skeleton' is missing or not an object or null", path)


def _read_array(e: dict, expected: tuple, data: np.ndarray, data_start: int, path: Path
                ) -> np.ndarray:
    name = e["name"]
    shape, dt = expected
    if e.get("dtype") != dt or e.get("shape") != list(shape):
        raise S4DFormatError(f"array {name}: dtype {e.get('dtype')!r} shape {e.get('shape')} "
                             f"where the header's counts need {dt} {list(shape)}", path)
    off, nbytes = e.get("offset"), e.get("nbytes")
    want = int(np.prod(shape, dtype=np.int64)) * _DTYPES[dt].itemsize
    if not (isinstance(off, int) and isinstance(nbytes, int)) or off < 0 or off % 8 or \
            nbytes != want:
        raise S4DFormatError(f"array {name}: bad offset/nbytes ({off}, {nbytes}; need an 8-aligned"
                             f" offset and {want} bytes)", path)
    if off + nbytes > len(data):
        raise S4DFormatError(f"byte {data_start + len(data)}: file ends inside array {name} "
                             f"(needs bytes up to {data_start + off + nbytes}): truncated", path)
    raw = data[off:off + nbytes]
    if zlib.crc32(memoryview(raw)) != e.get("crc32"):
        raise S4DFormatError(f"byte {data_start + off}: array {name} fails its CRC-32 check "
                             "(corrupted)", path)
    return raw.view(_DTYPES[dt]).reshape(shape)


def _check_values(arrays: dict[str, np.ndarray], path: Path) -> None:
    for name, a in arrays.items():
        if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
            frame = int(np.argwhere(~np.isfinite(a))[0][0])
            raise S4DFormatError(f"array {name}: non-finite value at frame {frame}", path)
    q = arrays["body_rotation"]
    if len(q) and np.max(np.abs(np.einsum("fi,fi->f", q, q) - 1.0)) > 1e-6:
        raise S4DFormatError("array body_rotation: quaternions are not of unit length", path)
    if np.any(arrays["support"] > 2):
        raise S4DFormatError("array support: codes must be 0, 1 or 2", path)


def _loop(d, path: Path) -> dict | None:
    if d is None:
        return None
    disp = d.get("displacement") if isinstance(d, dict) else None
    if not (isinstance(disp, list) and len(disp) == 3
            and all(isinstance(v, (int, float)) and math.isfinite(v) for v in disp)):
        raise S4DFormatError("header: loop.displacement must be 3 finite numbers", path)
    return d


def _skeleton(d: dict | None, path: Path) -> Skeleton | None:
    if d is None:
        return None
    try:
        names = tuple(d["names"])
        sk = Skeleton(names=names, parents=np.array(d["parents"], dtype=np.int64),
                      offsets=np.array(d["offsets"], dtype=float).reshape(len(names), 3),
                      channels=tuple(tuple(c) for c in d["channels"]),
                      is_end_site=np.array(d["end_site"], dtype=bool))
        bad = [c for cs in sk.channels for c in cs if c not in CHANNEL_NAMES]
        if bad or not all(isinstance(n, str) for n in names) or not np.all(np.isfinite(sk.offsets)):
            raise ValueError(f"bad channel or name {bad[:1]}")
    except (KeyError, TypeError, ValueError) as e:
        raise S4DFormatError(f"header: skeleton is invalid ({e})", path) from None
    return sk
