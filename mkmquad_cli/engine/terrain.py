"""Terrain height functions for the engine: flat, slope, and a height map (image or array).

Heights are along +y (the S4D and BVH up axis), a function of the ground coordinates (x, z);
every function takes arrays of any shape and is vectorized (a crowd's feet in one call). Given
a `Workspace` it writes into the workspace's arrays (the engine's step allocates nothing).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import MkmquadError
from ..core.workspace import Workspace, broadcast, scratch


@dataclass(frozen=True)
class Flat:
    height: float = 0.0

    def __call__(self, x: np.ndarray, z: np.ndarray, ws: Workspace | None = None) -> np.ndarray:
        out = scratch(ws)("terrain", broadcast(np.shape(x), np.shape(z)))
        out.fill(self.height)
        return out


@dataclass(frozen=True)
class Slope:
    """A plane rising by tan(slope) per unit along ``direction_deg`` (0° = +x, about +y)."""

    slope_deg: float
    direction_deg: float = 0.0
    height: float = 0.0

    def __call__(self, x: np.ndarray, z: np.ndarray, ws: Workspace | None = None) -> np.ndarray:
        a = np.radians(self.direction_deg)
        ws = scratch(ws)
        shape = broadcast(np.shape(x), np.shape(z))
        out = np.multiply(x, np.cos(a), out=ws("terrain", shape))
        out -= np.multiply(z, np.sin(a), out=ws("terrain.term", shape))
        out *= np.tan(np.radians(self.slope_deg))
        out += self.height
        return out


@dataclass(frozen=True)
class HeightMap:
    """Samples ``heights[row, col]`` at x = col·cell, z = row·cell, bilinear in between and
    held at the edges (the map extends flat beyond its border)."""

    heights: np.ndarray
    cell: float = 1.0
    height: float = 0.0

    def __call__(self, x: np.ndarray, z: np.ndarray, ws: Workspace | None = None) -> np.ndarray:
        ws = scratch(ws)
        h = self.heights
        rows, cols = h.shape
        shape = broadcast(np.shape(x), np.shape(z))
        # the cell's corner (c0, r0) and the position in it (fu, fv), in float to stay in one
        # dtype (integral values, exact)
        fu = np.divide(x, self.cell, out=ws("fu", shape))
        np.clip(fu, 0.0, cols - 1.0, out=fu)
        c0 = np.minimum(np.floor(fu, out=ws("c0", shape)), cols - 2, out=ws("c0", shape))
        fu -= c0
        fv = np.divide(z, self.cell, out=ws("fv", shape))
        np.clip(fv, 0.0, rows - 1.0, out=fv)
        r0 = np.minimum(np.floor(fv, out=ws("r0", shape)), rows - 2, out=ws("r0", shape))
        fv -= r0
        index = np.multiply(r0, cols, out=ws("index", shape))  # of (r0, c0) in the flat map
        index += c0
        corner = ws("corner", shape, np.int64)
        np.copyto(corner, index, casting="unsafe")
        flat = h.reshape(-1)

        def at(offset, name):
            i = np.add(corner, offset, out=ws("at", shape, np.int64))
            return np.take(flat, i, out=ws(name, shape), mode="clip")

        def lerp(a, b, f):  # a * (1 - f) + b * f, into a
            a *= np.subtract(1.0, f, out=ws("1-f", shape))
            a += np.multiply(b, f, out=b)
            return a

        top = lerp(at(0, "h00"), at(1, "h01"), fu)
        bottom = lerp(at(cols, "h10"), at(cols + 1, "h11"), fu)
        out = np.multiply(top, np.subtract(1.0, fv, out=ws("1-f", shape)), out=ws("terrain", shape))
        out += self.height
        out += np.multiply(bottom, fv, out=bottom)
        return out


def terrain_from(spec) -> Flat | Slope | HeightMap:
    """The height function of a scenario's `Terrain`."""
    if spec.kind == "flat":
        return Flat(spec.height)
    if spec.kind == "slope":
        return Slope(spec.slope_deg, spec.direction_deg, spec.height)
    return HeightMap(load_heightmap(spec.heightmap, spec.scale) * spec.scale, spec.cell,
                     spec.height)


#: Limits that keep a hostile height map small: samples, and the size of any single value.
MAX_HEIGHTMAP_SAMPLES = 16_000_000  # 4000 × 4000 (128 MB as float64)
MAX_HEIGHT = 1e6


def load_heightmap(path: str | Path, scale: float = 1.0) -> np.ndarray:
    """A height map from a .npy array or an image (grey levels 0…1), at least 2×2, at most
    MAX_HEIGHTMAP_SAMPLES samples, of numbers whose heights (× ``scale``) stay within
    ±MAX_HEIGHT. A size is judged from the file's header before anything is allocated."""
    path = Path(path)
    if path.suffix.lower() == ".npy":
        a = _read_npy(path)
    else:
        _check_image_header(path)
        import cv2

        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise MkmquadError("not an image OpenCV can read", path)
        full = float(np.iinfo(img.dtype).max) if img.dtype.kind in "ui" else 1.0
        if img.ndim == 3:
            img = img[..., :3].mean(axis=2)
        a = img / full
    a = np.asarray(a, float)
    if a.ndim != 2 or min(a.shape) < 2 or not np.all(np.isfinite(a)):
        raise MkmquadError(f"a height map must be a finite 2-D array of at least 2×2, not "
                           f"{a.shape}", path)
    top = float(np.abs(a).max()) * abs(scale)
    if not top <= MAX_HEIGHT:
        raise MkmquadError(f"a height of {top:.3g} (value × scale); heights are at most "
                           f"{MAX_HEIGHT:g}", path)
    return a


def _read_npy(path: Path) -> np.ndarray:
    """A .npy array, its header checked first: a numeric dtype, two dimensions, at most
    MAX_HEIGHTMAP_SAMPLES samples, and no more data claimed than the file holds."""
    fmt = np.lib.format
    try:
        with open(path, "rb") as f:
            version = fmt.read_magic(f)
            read = fmt.read_array_header_2_0 if version >= (2, 0) else fmt.read_array_header_1_0
            shape, fortran, dtype = read(f, max_header_size=10_000)
            offset = f.tell()
    except (ValueError, OSError, SyntaxError, TypeError) as e:
        raise MkmquadError(f"not a numpy array file ({e})", path) from None
    if dtype.kind not in "biuf" or dtype.hasobject:
        raise MkmquadError(f"a height map holds numbers, not {dtype}", path)
    if len(shape) != 2:
        raise MkmquadError(f"a height map is 2-D, not of shape {shape}", path)
    samples = int(np.prod(shape, dtype=object))
    if samples > MAX_HEIGHTMAP_SAMPLES:
        raise MkmquadError(f"a height map of {shape[0]}×{shape[1]} = {samples} samples; at most "
                           f"{MAX_HEIGHTMAP_SAMPLES}", path)
    need = samples * dtype.itemsize
    have = path.stat().st_size - offset
    if need > have:
        raise MkmquadError(f"the header claims {shape[0]}×{shape[1]} {dtype} ({need} bytes) but "
                           f"the file holds {have}", path)
    try:
        return np.load(path, allow_pickle=False)
    except (ValueError, OSError) as e:
        raise MkmquadError(f"not a numpy array file ({e})", path) from None


def _check_image_header(path: Path) -> None:
    """A PNG's size from its IHDR chunk, refused above MAX_HEIGHTMAP_SAMPLES before decoding
    (other formats rely on OpenCV's own limit, CV_IO_MAX_IMAGE_PIXELS)."""
    try:
        with open(path, "rb") as f:
            head = f.read(24)
    except OSError as e:
        raise MkmquadError(f"cannot open: {e.strerror}", path) from None
    if head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR":
        width, height = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
        if width * height > MAX_HEIGHTMAP_SAMPLES:
            raise MkmquadError(f"an image of {width}×{height} = {width * height} samples; at "
                               f"most {MAX_HEIGHTMAP_SAMPLES}", path)
