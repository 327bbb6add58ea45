"""Joint rotations to and from BVH channels, and rotations that aim bones at given directions.

Channel ↔ matrix conversions go through scipy (`Rotation.from_euler`/`as_euler` with the joint's
own intrinsic order). Aiming is vectorized over frames:

* one child — TRIAD: the rest offset is turned exactly onto the aim direction, and the twist
  about it is fixed by a hint (a rest axis that must point along a world direction);
* several children — the least-squares rotation (Kabsch/Wahba, by an SVD of the 3×3 attitude
  profile per frame), exact when the aims are consistent with the rigid rest offsets.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .legs import unit
from .skeleton import Skeleton


def rotation_sequence(skeleton: Skeleton, i: int) -> tuple[str, list[int]]:
    """Intrinsic scipy sequence (``"ZXY"``) and channel columns of point ``i``'s rotations."""
    start = skeleton.channel_start[i]
    seq, cols = "", []
    for k, c in enumerate(skeleton.channels[i]):
        if c.endswith("rotation"):
            seq += c[0].upper()
            cols.append(int(start + k))
    return seq, cols


def local_rotations(skeleton: Skeleton, values: np.ndarray, i: int) -> np.ndarray:
    """(frames, 3, 3) local rotation of point ``i`` from its channels (identity without any)."""
    seq, cols = rotation_sequence(skeleton, i)
    if not cols:
        return np.broadcast_to(np.eye(3), (len(values), 3, 3))
    return Rotation.from_euler(seq, values[:, cols], degrees=True).as_matrix()


def world_rotations(skeleton: Skeleton, values: np.ndarray, wanted) -> dict[int, np.ndarray]:
    """World rotation matrices of the ``wanted`` points (and, on the way, their ancestors)."""
    out: dict[int, np.ndarray] = {}

    def get(i: int) -> np.ndarray:
        if i not in out:
            local = local_rotations(skeleton, values, i)
            p = int(skeleton.parents[i])
            out[i] = local if p < 0 else np.matmul(get(p), local)
        return out[i]

    for i in wanted:
        get(int(i))
    return out


def _frame(primary: np.ndarray, secondary: np.ndarray) -> np.ndarray:
    """Orthonormal frames (..., 3, 3), columns (primary, secondary⊥, primary × secondary⊥)."""
    e1, _ = unit(primary)
    s = secondary - np.sum(secondary * e1, axis=-1, keepdims=True) * e1
    e2, n = unit(s)
    if np.any(n <= 1e-12):  # secondary along primary: any perpendicular will do
        alt = np.where(np.abs(e1[..., :1]) < 0.9, np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))
        alt = alt - np.sum(alt * e1, axis=-1, keepdims=True) * e1
        e2 = np.where((n <= 1e-12)[..., None], unit(alt)[0], e2)
    return np.stack([e1, e2, np.cross(e1, e2)], axis=-1)


def triad(rest_dir: np.ndarray, rest_hint: np.ndarray, aim: np.ndarray, hint: np.ndarray
          ) -> np.ndarray:
    """World rotations R (frames, 3, 3) with R·rest_dir ∥ aim exactly and R·rest_hint as close to
    ``hint`` as that allows (the twist about the bone)."""
    local = _frame(rest_dir, rest_hint)  # (3, 3)
    world = _frame(aim, hint)  # (F, 3, 3)
    return np.matmul(world, local.T)


def kabsch(rest: np.ndarray, aims: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Least-squares rotations taking the rest vectors (k, 3) onto the aims (frames, k, 3)."""
    h = np.einsum("k,fki,kj->fij", weights, aims, rest)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(np.matmul(u, vt)))
    u[..., :, 2] *= d[..., None]
    return np.matmul(u, vt)


def euler_channels(skeleton: Skeleton, i: int, local: np.ndarray) -> np.ndarray:
    """Channel values (frames, rotation channels) of point ``i`` for its local rotations, each
    angle unwrapped over time (an Euler angle is defined modulo 360°)."""
    seq, _ = rotation_sequence(skeleton, i)
    angles = Rotation.from_matrix(local).as_euler(seq, degrees=True)
    return np.unwrap(angles, period=360.0, axis=0)
