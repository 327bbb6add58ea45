"""The points support detection reads, copied out of the positions coordinate by coordinate.

Detection needs a few points of each frame (each foot's two or three points and the four leg
roots) out of the dozens a skeleton has. They are copied once into a coordinate-major array,
(points, dims, frames): every later step (heights, the lowest point, its velocity, speeds, the
girdle centre) then works on long contiguous rows. On (frames, points, 3) arrays numpy's loops
run three elements at a time, which made the same arithmetic several times slower.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

#: Frames copied at a time: a block of every point of a skeleton stays in cache while its
#: coordinates are copied out one by one.
BLOCK_FRAMES = 8192


@dataclass(frozen=True)
class FootPoints:
    """Coordinates (points, dims, frames) of every limb's foot points and of the leg roots."""

    feet: np.ndarray  #: (M, dims, F) the foot points, limb after limb
    roots: np.ndarray  #: (R, dims, F) the leg roots
    complete: bool  #: no foot point misses a sample

    def along(self, vector: np.ndarray) -> np.ndarray:
        """(M, F): each foot point's coordinate along ``vector``."""
        return along(self.feet, vector)

    def centre(self) -> np.ndarray:
        """(dims, F): mean of the roots (of those known, where some are missing)."""
        mean = self.roots[0] + self.roots[1] if len(self.roots) > 1 else self.roots[0].copy()
        for r in self.roots[2:]:
            mean += r
        mean *= 1.0 / len(self.roots)  # (a power of 2 for four roots: exact)
        if np.isfinite(mean.sum()):
            return mean
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            return np.nanmean(self.roots, axis=0)


def gather(positions: np.ndarray, feet: list[int], roots: list[int]) -> FootPoints:
    """The points ``feet`` and ``roots`` of (F, P, dims) ``positions``, coordinate-major."""
    idx = np.concatenate([np.asarray(feet, np.intp), np.asarray(roots, np.intp)])
    out, finite = points_by_coordinate(positions, idx, len(feet))
    return FootPoints(out[:len(feet)], out[len(feet):], finite)


def points_by_coordinate(positions: np.ndarray, idx: np.ndarray,
                         checked: int = 0) -> tuple[np.ndarray, bool]:
    """(len(idx), dims, F) copy of ``positions[:, idx]``, block of frames by block (a strided
    read of one coordinate over the whole file would fetch a cache line per sample), and
    whether the first ``checked`` points miss no sample (summed while the block is in cache)."""
    n, _, dims = positions.shape
    out = np.empty((len(idx), dims, n))
    finite = True
    for s in range(0, n, BLOCK_FRAMES):
        block = positions[s:s + BLOCK_FRAMES]
        for i, p in enumerate(idx):
            out[i, :, s:s + BLOCK_FRAMES] = block[:, p].T
        if checked and finite:  # (a NaN-propagating sum)
            finite = bool(np.isfinite(out[:checked, :, s:s + BLOCK_FRAMES].sum()))
    return out, finite


def along(coords: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """(..., F): coordinate-major points (..., dims, F) projected on ``vector`` (NaN where any
    coordinate is)."""
    return np.matmul(vector, coords)  # a matrix-vector product per point


def norm(coords: np.ndarray) -> np.ndarray:
    """(..., F): Euclidean length of coordinate-major vectors (..., dims, F), block of frames by
    block (the squares stay in cache)."""
    n = coords.shape[-1]
    out = np.empty(coords.shape[:-2] + (n,))
    ones = np.ones(coords.shape[-2])
    for s in range(0, n, BLOCK_FRAMES):
        block = coords[..., s:s + BLOCK_FRAMES]
        np.matmul(ones, block * block, out=out[..., s:s + BLOCK_FRAMES])
    return np.sqrt(out, out=out)


def lowest(rows: np.ndarray) -> np.ndarray:
    """Index of the lowest finite row per column of (points, F) heights (the first of equals;
    0 where the whole column is missing), row by row: a foot has two or three points, and
    argmin over such a short axis is slow."""
    filled = rows if np.isfinite(rows.sum()) else np.where(np.isfinite(rows), rows, np.inf)
    best = filled[0].copy()
    idx = np.zeros(rows.shape[1], np.int64)
    for j in range(1, len(rows)):
        np.copyto(idx, j, where=filled[j] < best)
        np.minimum(best, filled[j], out=best)
    return idx


def choose(rows: np.ndarray, idx: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``rows[idx[f], ..., f]`` for rows (m, ..., F) and indices (F,) in [0, m): the chosen
    row's samples, frame by frame (a choice among two or three rows, not a gather)."""
    if out is None:
        out = np.empty(rows.shape[1:])
    np.copyto(out, rows[0])
    for j in range(1, len(rows)):
        np.copyto(out, rows[j], where=idx == j)
    return out
