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
"""

from __future__ import annotations

import numpy as np

#: Relative slack under which a sphere intersection counts as met (rounding, not a clamp).
REACH_TOLERANCE = 1e-9


def components(a: np.ndarray) -> np.ndarray:
    """Stored vectors (F, ..., 3) as a contiguous component-major array (3, ..., F)."""
    return np.ascontiguousarray(np.moveaxis(a, (0, -1), (-1, 0)))


def stored(v: np.ndarray) -> np.ndarray:
    """The inverse of `components`: (3, ..., F) back to (F, ..., 3)."""
    return np.ascontiguousarray(np.moveaxis(v, (0, -1), (-1, 0)))


def inner(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product of vector arrays (3, ...) → (...)."""
    out = a[0] * b[0]
    if np.ndim(out) == 0:
        return out + a[1] * b[1] + a[2] * b[2]
    out += a[1] * b[1]  # accumulate in place: one temporary fewer per term
    out += a[2] * b[2]
    return out


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of vector arrays (3, ...)."""
    shape = np.broadcast_shapes(a.shape[1:], b.shape[1:])
    if not shape:  # two single vectors
        return np.cross(a, b)
    out = np.empty((3,) + shape)
    for i in range(3):  # into the output rows (no stacked temporaries)
        j, k = (i + 1) % 3, (i + 2) % 3
        np.multiply(a[j], b[k], out=out[i])
        out[i] -= a[k] * b[j]
    return out


def unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``v`` (3, ...) normalized, and its norm (zero vectors stay zero)."""
    n = np.sqrt(inner(v, v))
    if n.ndim == 0:
        return v / n if n > 0 else v.copy(), n
    if n.all():
        return v / n, n
    return v / np.where(n > 0, n, 1.0), n


def half_plane(axis: np.ndarray, offset: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Unit vector perpendicular to the unit ``axis``, toward ``offset`` (the middle joint seen
    from the top joint): the half-plane that holds the middle joint. Where the joint is on the
    axis (a straight leg) the plane is undefined and ``fallback``'s perpendicular part is used."""
    perp = inner(offset, axis) * axis
    np.subtract(offset, perp, out=perp)
    u, n = unit(perp)
    straight = n * n <= 1e-24 * np.maximum(inner(offset, offset), 1e-300)
    if np.any(straight):
        fb = fallback - inner(fallback, axis) * axis
        u = np.where(straight, unit(fb)[0], u)
    return u


def two_sphere(top: np.ndarray, bottom: np.ndarray, r1, r2, plane: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """The middle joint at distance ``r1`` from ``top`` and ``r2`` from ``bottom``, in the
    half-plane ``plane`` (re-orthogonalized to the current axis). Returns (point, clamped)."""
    axis, d = unit(bottom - top)
    r1 = np.asarray(r1, float)
    r2 = np.asarray(r2, float)
    rr1 = r1 * r1
    z = d * d
    z += rr1 - r2 * r2
    z /= 2.0 * np.where(d > 0, d, 1.0)
    y2 = rr1 - z * z
    clamped = y2 < -REACH_TOLERANCE * np.maximum(rr1, 1e-300)
    clamped |= d <= 0
    if np.any(clamped):
        ratio = r1 / np.maximum(r1 + r2, 1e-300)
        z = np.where(clamped, d * ratio, z)
        y2 = np.where(clamped, 0.0, y2)
    y = np.sqrt(np.maximum(y2, 0.0, out=y2), out=y2)
    out = half_plane(axis, plane, plane)
    out *= y
    axis *= z
    out += axis
    out += top
    return out, clamped


def wrist_from_scalars(shoulder: np.ndarray, leg_dir: np.ndarray, plane_leg: np.ndarray,
                       upper: float | np.ndarray, distal: float | np.ndarray,
                       s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MKM-quad's reconstruction of a leg from its three scalars ``s`` (s1, s2, s3 along axis 0;
    MISSION.md §2): limb = (upper + distal)·s3, the extremity on the leg direction, and the
    wrist by the two-sphere formula with radii upper·s1 and distal·s2 in the leg's half-plane.
    Returns (wrist, extremity, clamped)."""
    limb = (upper + distal) * s[2]
    extremity = shoulder + limb * leg_dir
    wrist, clamped = two_sphere(shoulder, extremity, upper * s[0], distal * s[1], plane_leg)
    return wrist, extremity, clamped
