"""Spine targets: the source's spine spline sampled at another spine's joints (tail tip, root,
fore-girdle attachment and head tip matched), and the smallest rotation that bends a bone as
the source's chord bends."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from ..core.normalized import NormalizedMotion
from .leg_geometry import cross, inner
from .normalize import spine_attachments


def spine_targets(nm: NormalizedMotion, target, same: bool):
    """Target spine points (frames, S', 3, body frame, /B) and their roll vectors."""
    gt = target.generic
    if same:
        return nm.spine_points, nm.spine_lateral
    rest_sp = target.rest[list(gt.spine)]
    step = np.linalg.norm(np.diff(rest_sp, axis=0), axis=-1)
    ut = np.concatenate([[0.0], np.cumsum(step)])
    ut = ut / ut[-1] if ut[-1] > 0 else ut
    us = np.asarray(nm.spine_u, float)
    # Anchors: tail tip, root, fore attachment, head tip, on both spines.
    root_t, root_s = ut[list(gt.spine).index(0)], us[nm.spine.index(nm.root)]
    fa_t = ut[list(gt.spine).index(spine_attachments(gt)["LF"])]
    fa_s = us[nm.spine.index(nm.spine_attach["LF"])]
    at, asrc = anchors([0.0, root_t, fa_t, 1.0], [0.0, root_s, fa_s, 1.0])
    u_map = np.interp(ut, at, asrc)
    keep = np.concatenate([[True], np.diff(us) > 1e-12])
    pts = nm.spine_points[:, keep]
    spline = CubicSpline(us[keep], np.moveaxis(pts, 1, 0), axis=0, bc_type="natural")
    sp = np.moveaxis(spline(u_map), 0, 1)
    # Roll: linear in u between the neighbouring control points, renormalized.
    uk = us[keep]
    idx = np.searchsorted(uk, u_map, side="right").clip(1, len(uk) - 1)
    t = np.clip((u_map - uk[idx - 1]) / np.maximum(uk[idx] - uk[idx - 1], 1e-300), 0.0, 1.0)
    lk = nm.spine_lateral[:, keep]
    lat = lk[:, idx - 1] * (1 - t)[None, :, None] + lk[:, idx] * t[None, :, None]
    return sp, lat / np.linalg.norm(lat, axis=-1, keepdims=True)


def turn_towards(a: np.ndarray, b: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``d`` (3,) turned by the smallest rotation taking unit ``a`` (3,) onto unit ``b``
    (3, F) (Rodrigues: c·d + v×d + v(v·d)/(1 + c), v = a×b, c = a·b)."""
    a = a.reshape(3, 1)
    d = d.reshape(3, 1)
    v = cross(a, b)
    c = inner(a, b)
    safe = np.maximum(1.0 + c, 1e-12)
    return c * d + cross(v, d) + v * (inner(v, d) / safe)


def anchors(a: list[float], b: list[float]):
    """Strictly increasing anchor pairs (drops ones that would fold the map)."""
    ka, kb = [a[0]], [b[0]]
    for x, y in zip(a[1:], b[1:], strict=True):
        if x > ka[-1] and y > kb[-1]:
            ka.append(x)
            kb.append(y)
    return np.array(ka), np.array(kb)
