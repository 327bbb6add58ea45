"""Analytic leg geometry: reference half-planes and sphere intersections (MISSION.md §1–2).

No IK and no iteration: a middle joint lies on the circle where the sphere of radius ``r1``
around the top joint meets the sphere of radius ``r2`` around the bottom one, and on the stored
half-plane. In the top joint's frame, with ``d`` the top–bottom distance,
``z = (r1² − r2² + d²) / (2d)`` along the axis and ``y = √(r1² − z²)`` along the half-plane.

Clamping rule (never NaN): when the spheres do not meet (``d > r1 + r2``: the target is out of
reach; ``d < |r1 − r2|``: too close) the middle joint is put on the axis, at the point dividing
the top–bottom line in the ratio r1 : r2, and the sample is counted as clamped.
Vector arrays are **component-major**: x, y, z along axis 0, shape (3, ...) for any trailing
shape (frames, characters, legs …), so that each component is one contiguous row: numpy runs
2–3x faster on those than on (..., 3) arrays, and the engine's crowds are laid out the same way.

Every kernel writes its result and intermediates into the arrays of a `Workspace` (``ws``):
the engine's step passes its own, reused from step to step, and allocates nothing; without
one a kernel takes a fresh workspace, which is plain numpy allocation.
"""

from __future__ import annotations

import numpy as np

from ..core.workspace import Workspace, apply, broadcast, count, scratch

#: Relative slack under which a sphere intersection counts as met (rounding, not a clamp).
REACH_TOLERANCE = 1e-9


def components(a: np.ndarray) -> np.ndarray:
    """Stored vectors (F, ..., 3) as a contiguous component-major array (3, ..., F)."""
    return np.ascontiguousarray(np.moveaxis(a, (0, -1), (-1, 0)))


def stored(v: np.ndarray) -> np.ndarray:
    """The inverse of `components`: (3, ..., F) back to (F, ..., 3)."""
    return np.ascontiguousarray(np.moveaxis(v, (0, -1), (-1, 0)))


def inner(a: np.ndarray, b: np.ndarray, out: np.ndarray | None = None,
          ws: Workspace | None = None) -> np.ndarray:
    """Dot product of vector arrays (3, ...) → (...), into ``out`` when given."""
    shape = broadcast(np.shape(a)[1:], np.shape(b)[1:])
    if not shape and out is None:  # two single vectors: a number
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    ws = scratch(ws)
    out = ws("inner", shape) if out is None else out
    term = ws("inner.term", shape)
    apply(np.multiply, a[0], b[0], out)
    for i in (1, 2):  # accumulate in place
        out += apply(np.multiply, a[i], b[i], term)
    return out


def cross(a: np.ndarray, b: np.ndarray, out: np.ndarray | None = None,
          ws: Workspace | None = None) -> np.ndarray:
    """Cross product of vector arrays (3, ...), into ``out`` when given."""
    shape = broadcast(a.shape[1:], b.shape[1:])
    if not shape and out is None:  # two single vectors
        return np.cross(a, b)
    ws = scratch(ws)
    out = ws("cross", (3,) + shape) if out is None else out
    term = ws("cross.term", shape)
    for i in range(3):  # into the output rows (no stacked temporaries)
        j, k = (i + 1) % 3, (i + 2) % 3
        apply(np.multiply, a[j], b[k], out[i])
        out[i] -= apply(np.multiply, a[k], b[j], term)
    return out


def unit(v: np.ndarray, ws: Workspace | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``v`` (3, ...) normalized, and its norm (zero vectors stay zero)."""
    if v.ndim == 1:  # a single vector
        n = np.sqrt(inner(v, v))
        return (v / n if n > 0 else v.copy()), n
    ws = scratch(ws)
    n = inner(v, v, out=ws("unit.norm", v.shape[1:]), ws=ws)
    np.sqrt(n, out=n)
    u = ws("unit", v.shape)
    if count(n) == n.size:
        return apply(np.divide, v, n, u), n
    safe = ws("unit.safe", n.shape)  # where(n > 0, n, 1)
    np.copyto(safe, 1.0)
    np.copyto(safe, n, where=np.greater(n, 0.0, out=ws("unit.positive", n.shape, bool)))
    return apply(np.divide, v, safe, u), n


def half_plane(axis: np.ndarray, offset: np.ndarray, fallback: np.ndarray,
               ws: Workspace | None = None) -> np.ndarray:
    """Unit vector perpendicular to the unit ``axis``, toward ``offset`` (the middle joint seen
    from the top joint): the half-plane that holds the middle joint. Where the joint is on the
    axis (a straight leg) the plane is undefined and ``fallback``'s perpendicular part is used."""
    if axis.ndim == offset.ndim == np.ndim(fallback) == 1:  # single vectors: as arrays of one
        return half_plane(axis[:, None], offset[:, None], fallback[:, None], ws)[:, 0]
    ws = scratch(ws)
    shape = broadcast(axis.shape, offset.shape)
    perp = apply(np.multiply, inner(offset, axis, ws=ws.sub("along")), axis, ws("perp", shape))
    apply(np.subtract, offset, perp, perp)
    u, n = unit(perp, ws.sub("u"))
    least = inner(offset, offset, ws=ws.sub("size"))
    np.maximum(least, 1e-300, out=least)
    least *= 1e-24
    straight = np.less_equal(np.multiply(n, n, out=ws("n2", n.shape)), least,
                             out=ws("straight", n.shape, bool))
    if count(straight):
        fb = apply(np.multiply, inner(fallback, axis, ws=ws.sub("fb_along")), axis,
                   ws("fb", shape))
        apply(np.subtract, fallback, fb, fb)
        np.copyto(u, unit(fb, ws.sub("fb_u"))[0], where=straight)
    return u


def two_sphere(top: np.ndarray, bottom: np.ndarray, r1, r2, plane: np.ndarray,
               ws: Workspace | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The middle joint at distance ``r1`` from ``top`` and ``r2`` from ``bottom``, in the
    half-plane ``plane`` (re-orthogonalized to the current axis). Returns (point, clamped)."""
    if np.ndim(top) == np.ndim(bottom) == np.ndim(plane) == 1:  # single vectors
        point, clamped = two_sphere(top[:, None], bottom[:, None], np.reshape(r1, -1),
                                    np.reshape(r2, -1), plane[:, None], ws)
        return point[:, 0], clamped[0]
    ws = scratch(ws)
    vec = broadcast(top.shape, bottom.shape)
    axis, d = unit(apply(np.subtract, bottom, top, ws("axis", vec)), ws.sub("axis"))
    shape = broadcast(d.shape, np.shape(r1), np.shape(r2))
    rr1 = apply(np.multiply, r1, r1, ws("rr1", shape))
    term = apply(np.multiply, r2, r2, ws("term", shape))
    z = apply(np.multiply, d, d, ws("z", shape))
    z += np.subtract(rr1, term, out=term)
    positive = np.greater(d, 0.0, out=ws("positive", d.shape, bool))
    np.copyto(term, 1.0)
    np.copyto(term, d, where=positive)
    term *= 2.0
    z /= term
    y2 = np.subtract(rr1, np.multiply(z, z, out=ws("y2", shape)), out=ws("y2", shape))
    np.maximum(rr1, 1e-300, out=term)
    term *= -REACH_TOLERANCE
    clamped = np.less(y2, term, out=ws("clamped", shape, bool))
    clamped |= np.less_equal(d, 0.0, out=positive)
    if count(clamped):
        ratio = apply(np.add, r1, r2, ws("ratio", shape))
        np.maximum(ratio, 1e-300, out=ratio)
        apply(np.divide, r1, ratio, ratio)
        np.copyto(z, apply(np.multiply, d, ratio, ratio), where=clamped)
        np.copyto(y2, 0.0, where=clamped)
    y = np.sqrt(np.maximum(y2, 0.0, out=y2), out=y2)
    out = half_plane(axis, plane, plane, ws.sub("plane"))
    apply(np.multiply, out, y, out)
    apply(np.multiply, axis, z, axis)
    out += axis
    apply(np.add, out, top, out)
    return out, clamped


def wrist_from_scalars(shoulder: np.ndarray, leg_dir: np.ndarray, plane_leg: np.ndarray,
                       upper: float | np.ndarray, distal: float | np.ndarray,
                       s: np.ndarray, ws: Workspace | None = None
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MKM-quad's reconstruction of a leg from its three scalars ``s`` (s1, s2, s3 along axis 0;
    MISSION.md §2): limb = (upper + distal)·s3, the extremity on the leg direction, and the
    wrist by the two-sphere formula with radii upper·s1 and distal·s2 in the leg's half-plane.
    Returns (wrist, extremity, clamped)."""
    ws = scratch(ws)
    shape = broadcast(np.shape(upper), np.shape(distal), s.shape[1:])
    limb = apply(np.add, upper, distal, ws("limb", shape))
    apply(np.multiply, limb, s[2], limb)
    extremity = apply(np.multiply, limb, leg_dir, ws("extremity", (3,) + shape))
    apply(np.add, shoulder, extremity, extremity)
    r1 = apply(np.multiply, upper, s[0], ws("r1", shape))
    r2 = apply(np.multiply, distal, s[1], ws("r2", shape))
    wrist, clamped = two_sphere(shoulder, extremity, r1, r2, plane_leg, ws.sub("wrist"))
    return wrist, extremity, clamped
