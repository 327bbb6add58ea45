"""Terrain height functions for the engine: flat, slope, and a height map (image or array).

Heights are along +y (the S4D and BVH up axis), a function of the ground coordinates (x, z);
every function takes arrays of any shape and is vectorized (a crowd's feet in one call).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import MkmquadError


@dataclass(frozen=True)
class Flat:
    height: float = 0.0

    def __call__(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        return np.full(np.broadcast_shapes(np.shape(x), np.shape(z)), self.height)


@dataclass(frozen=True)
class Slope:
    """A plane rising by tan(slope) per unit along ``direction_deg`` (0° = +x, about +y)."""

    slope_deg: float
    direction_deg: float = 0.0
    height: float = 0.0

    def __call__(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        a = np.radians(self.direction_deg)
        along = np.cos(a) * np.asarray(x) - np.sin(a) * np.asarray(z)
        return self.height + np.tan(np.radians(self.slope_deg)) * along


@dataclass(frozen=True)
class HeightMap:
    """Samples ``heights[row, col]`` at x = col·cell, z = row·cell, bilinear in between and
    held at the edges (the map extends flat beyond its border)."""

    heights: np.ndarray
    cell: float = 1.0
    height: float = 0.0

    def __call__(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        h = self.heights
        u = np.clip(np.asarray(x, float) / self.cell, 0.0, h.shape[1] - 1.0)
        v = np.clip(np.asarray(z, float) / self.cell, 0.0, h.shape[0] - 1.0)
        c0 = np.minimum(np.floor(u).astype(np.int64), h.shape[1] - 2)
        r0 = np.minimum(np.floor(v).astype(np.int64), h.shape[0] - 2)
        fu, fv = u - c0, v - r0
        top = h[r0, c0] * (1 - fu) + h[r0, c0 + 1] * fu
        bottom = h[r0 + 1, c0] * (1 - fu) + h[r0 + 1, c0 + 1] * fu
        return self.height + top * (1 - fv) + bottom * fv


def terrain_from(spec) -> Flat | Slope | HeightMap:
    """The height function of a scenario's `Terrain`."""
    if spec.kind == "flat":
        return Flat(spec.height)
    if spec.kind == "slope":
        return Slope(spec.slope_deg, spec.direction_deg, spec.height)
    return HeightMap(load_heightmap(spec.heightmap) * spec.scale, spec.cell, spec.height)


def load_heightmap(path: str | Path) -> np.ndarray:
    """A height map from a .npy array or an image (grey levels 0…1), at least 2×2."""
    path = Path(path)
    if path.suffix.lower() == ".npy":
        try:
            a = np.load(path, allow_pickle=False)
        except (ValueError, OSError) as e:
            raise MkmquadError(f"not a numpy array file ({e})", path) from None
    else:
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
    return a
