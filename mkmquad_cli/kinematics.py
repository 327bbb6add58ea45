"""Forward kinematics: world positions of every joint and end site, vectorized.

BVH semantics: a joint's local transform is a translation (its OFFSET, with any position channel
replacing that component) followed by its rotation channels composed *intrinsically* in file
order, ``R = R_a1(θ1) · R_a2(θ2) · R_a3(θ3)`` (so ``Zrotation Xrotation Yrotation`` is scipy's
``from_euler("ZXY", ...)``). Orders may differ from joint to joint.

How it is fast: frames are processed in blocks that fit the cache, all joints of one depth at
once; each elementary rotation is applied directly to the parent's world matrix (it mixes two of
its columns: six array operations), so no local matrix is ever built; sines and cosines come
from one SIMD ``tan(θ/2)`` per angle (half-angle identities). The result is held to scipy's
``Rotation.from_euler`` by the tests.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .skeleton import AXIS_INDEX, Skeleton

#: Frames per block: large enough to amortize numpy's per-call cost, small enough for the cache.
BLOCK_FRAMES = 2048


@dataclass(frozen=True)
class _Group:
    """Points of one depth that share a channel layout, with where their channels sit."""

    points: np.ndarray  # point indices
    parents: np.ndarray  # parent indices (-1 for the root)
    offsets: tuple[np.ndarray | None, ...]  # per axis: (g, 1) constant, or None when all zero
    pos: tuple[tuple[int, int], ...]  # (axis, first row in the block table) per position channel
    rot: tuple[tuple[int, int], ...]  # (axis, first row in the trig tables) per rotation channel
    stores_rotation: bool  # whether any point of the group has children


@dataclass(frozen=True)
class _Plan:
    groups: tuple[_Group, ...]
    rot_columns: np.ndarray  # channel columns, in the order the trig tables hold them
    pos_columns: np.ndarray


@lru_cache(maxsize=64)
def _plan(skeleton: Skeleton) -> _Plan:
    starts = skeleton.channel_start
    keyed: dict[tuple, list[int]] = {}
    for i in range(len(skeleton)):
        ch = skeleton.channels[i]
        pos = tuple(AXIS_INDEX[c[0]] for c in ch if c.endswith("position"))
        rot = tuple(AXIS_INDEX[c[0]] for c in ch if c.endswith("rotation"))
        keyed.setdefault((int(skeleton.depth[i]), pos, rot), []).append(i)
    groups, rot_cols, pos_cols = [], [], []
    for (_, pos_axes, rot_axes), pts in sorted(keyed.items(), key=lambda kv: kv[0][0]):
        pts_a = np.array(pts, dtype=np.int64)

        def columns(kind: str, k: int, pts=pts) -> list[int]:
            out = []
            for i in pts:
                idx = [j for j, c in enumerate(skeleton.channels[i]) if c.endswith(kind)]
                out.append(int(starts[i]) + idx[k])
            return out

        pos = []
        for k, axis in enumerate(pos_axes):
            pos.append((axis, len(pos_cols)))
            pos_cols += columns("position", k)
        rot = []
        for k, axis in enumerate(rot_axes):
            rot.append((axis, len(rot_cols)))
            rot_cols += columns("rotation", k)
        offs = skeleton.offsets[pts_a]
        offsets = tuple(
            None if (not offs[:, a].any() and a not in pos_axes) else offs[:, a, None].copy()
            for a in range(3)
        )
        groups.append(
            _Group(
                points=pts_a,
                parents=skeleton.parents[pts_a],
                offsets=offsets,
                pos=tuple(pos),
                rot=tuple(rot),
                stores_rotation=any(skeleton.children[i] for i in pts),
            )
        )
    return _Plan(
        groups=tuple(groups),
        rot_columns=np.array(rot_cols, dtype=np.int64),
        pos_columns=np.array(pos_cols, dtype=np.int64),
    )


def forward_kinematics(
    skeleton: Skeleton, values: np.ndarray, block_frames: int = BLOCK_FRAMES
) -> np.ndarray:
    """World positions ``(frames, points, 3)`` of every point of ``skeleton``."""
    values = np.asarray(values, dtype=np.float64)
    n_frames, n_points = values.shape[0], len(skeleton)
    out = np.empty((n_frames, n_points, 3))
    if n_frames == 0 or n_points == 0:
        return out
    plan = _plan(skeleton)
    block = max(1, min(block_frames, n_frames))
    # World rotation of every point as three column arrays, rw[c] = column c: (3 rows, P, n).
    rw = np.empty((3, 3, n_points, block))
    pw = np.empty((3, n_points, block))
    quarter = np.pi / 360.0  # degrees -> half-angle radians
    for f0 in range(0, n_frames, block):
        f1 = min(n_frames, f0 + block)
        n = f1 - f0
        vt = values[f0:f1].T  # (channels, n) view
        # Half-angle identities: with u = tan(θ/2), cos θ = 2/(1+u²) − 1, sin θ = u·2/(1+u²).
        u = np.tan(vt[plan.rot_columns] * quarter)
        w = np.multiply(u, u)
        w += 1.0
        np.divide(2.0, w, out=w)
        sin = np.multiply(u, w, out=u)
        cos = np.subtract(w, 1.0, out=w)
        trans = vt[plan.pos_columns]
        rwb, pwb = rw[..., :n], pw[..., :n]
        for g in plan.groups:
            size = len(g.points)
            t = list(g.offsets)
            for axis, row in g.pos:
                t[axis] = trans[row : row + size]
            if g.parents[0] < 0:  # the root: parent frame is the world
                p = np.zeros((3, size, n))
                for a in range(3):
                    if t[a] is not None:
                        p[a] += t[a]
                cols = [np.zeros((3, size, n)) for _ in range(3)]
                for c in range(3):
                    cols[c][c] = 1.0
            else:
                cols = list(rwb[:, :, g.parents])  # parent's world columns, (3, g, n) each
                p = pwb[:, g.parents]
                for a in range(3):
                    if t[a] is not None:
                        p += cols[a] * t[a]
            pwb[:, g.points] = p
            if not g.stores_rotation:
                continue
            for axis, row in g.rot:
                c, s = cos[row : row + size], sin[row : row + size]
                i, j = (axis + 1) % 3, (axis + 2) % 3
                a, b = cols[i], cols[j]
                new_i = a * c
                new_i += b * s
                new_j = b * c
                new_j -= a * s
                cols[i], cols[j] = new_i, new_j
            for c in range(3):
                rwb[c][:, g.points] = cols[c]
        out[f0:f1] = pwb.transpose(2, 1, 0)
    return out
