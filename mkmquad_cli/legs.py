"""Analytic leg geometry: reference half-planes and sphere intersections (MISSION.md §1–2).

No IK and no iteration: a middle joint lies on the circle where the sphere of radius ``r1``
around the top joint meets the sphere of radius ``r2`` around the bottom one, and on the stored
half-plane. In the top joint's frame, with ``d`` the top–bottom distance,
``z = (r1² − r2² + d²) / (2d)`` along the axis and ``y = √(r1² − z²)`` along the half-plane.

Clamping rule (never NaN): when the spheres do not meet (``d > r1 + r2``: the target is out of
reach; ``d < |r1 − r2|``: too close) the middle joint is put on the axis, at the point dividing
the top–bottom line in the ratio r1 : r2, and the sample is counted as clamped.
Every function works on arrays of any leading shape (frames, characters, legs …).
"""

from __future__ import annotations

import numpy as np

#: Relative slack under which a sphere intersection counts as met (rounding, not a clamp).
REACH_TOLERANCE = 1e-9


def inner(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product over the last axis (broadcasting)."""
    return np.einsum("...d,...d->...", a, b)


def unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``v`` normalized along the last axis, and its norm (zero vectors stay zero)."""
    n = np.sqrt(inner(v, v))
    safe = np.where(n > 0, n, 1.0)
    return v / safe[..., None], n


def half_plane(axis: np.ndarray, offset: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Unit vector perpendicular to the unit ``axis``, toward ``offset`` (the middle joint seen
    from the top joint): the half-plane that holds the middle joint. Where the joint is on the
    axis (a straight leg) the plane is undefined and ``fallback``'s perpendicular part is used."""
    perp = offset - inner(offset, axis)[..., None] * axis
    u, n = unit(perp)
    scale = np.maximum(np.sqrt(inner(offset, offset)), 1e-300)
    straight = n <= 1e-12 * scale
    if np.any(straight):
        fb = fallback - inner(fallback, axis)[..., None] * axis
        u = np.where(straight[..., None], unit(fb)[0], u)
    return u


def two_sphere(top: np.ndarray, bottom: np.ndarray, r1, r2, plane: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
    """The middle joint at distance ``r1`` from ``top`` and ``r2`` from ``bottom``, in the
    half-plane ``plane`` (re-orthogonalized to the current axis). Returns (point, clamped)."""
    axis, d = unit(bottom - top)
    r1 = np.asarray(r1, float)
    r2 = np.asarray(r2, float)
    safe_d = np.where(d > 0, d, 1.0)
    z = (r1 * r1 - r2 * r2 + d * d) / (2.0 * safe_d)
    y2 = r1 * r1 - z * z
    tol = REACH_TOLERANCE * np.maximum(r1 * r1, 1e-300)
    clamped = (y2 < -tol) | (d <= 0)
    if np.any(clamped):
        ratio = r1 / np.maximum(r1 + r2, 1e-300)
        z = np.where(clamped, d * ratio, z)
        y2 = np.where(clamped, 0.0, y2)
    y = np.sqrt(np.maximum(y2, 0.0))
    p = half_plane(axis, plane, plane)
    return top + z[..., None] * axis + y[..., None] * p, clamped


def wrist_from_scalars(shoulder: np.ndarray, leg_dir: np.ndarray, plane_leg: np.ndarray,
                       upper: float | np.ndarray, distal: float | np.ndarray,
                       s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MKM-quad's reconstruction of a leg from its three scalars (MISSION.md §2):
    limb = (upper + distal)·s3, the extremity on the leg direction, and the wrist by the
    two-sphere formula with radii upper·s1 and distal·s2 in the leg's half-plane.
    Returns (wrist, extremity, clamped)."""
    limb = (upper + distal) * s[..., 2]
    extremity = shoulder + limb[..., None] * leg_dir
    wrist, clamped = two_sphere(shoulder, extremity, upper * s[..., 0], distal * s[..., 1],
                                plane_leg)
    return wrist, extremity, clamped
