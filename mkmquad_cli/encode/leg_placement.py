"""Leg poses: the stored posture of the four legs (MISSION.md §2) rebuilt on target leg lengths,
analytically: the wrist from the scalars s1 s2 s3, the elbow and phalanx joints by two-sphere
intersections in their stored half-planes, relative to the shoulders/hips."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..core.limbs import LIMBS
from ..core.normalized import NormalizedMotion
from .joint_rotations import to_world
from .leg_geometry import components, cross, inner, two_sphere, unit, wrist_from_scalars


@dataclass
class LegPose:
    """One leg's generic joints (vector arrays (3, frames), world) and the twist hints of its
    joints."""

    elbow: np.ndarray
    wrist: np.ndarray
    phalanx: np.ndarray | None
    extremity: np.ndarray
    upper_normal: np.ndarray
    distal_normal: np.ndarray
    clamped: np.ndarray
    limited: np.ndarray | None = None  # retargeting: swing frames pulled back within reach


def place_legs(nm: NormalizedMotion, rb: np.ndarray, legs, signs: dict | None = None
               ) -> dict[str, LegPose]:
    """The stored posture of the four legs on the target legs ``legs`` (`GenericLeg` in LIMBS
    order), relative to their shoulders/hips (add the shoulder's position to place them): the
    leg's shape does not depend on where the body puts it, so all four are computed at once.
    ``rb``: body rotations (3, 3, F); the poses are (3, F) arrays."""
    lengths = np.array([leg.lengths for leg in legs])  # (4, 4)
    col = lengths[:, :, None]  # per leg, broadcast over frames
    upper, distal = col[:, 0] + col[:, 1], col[:, 2] + col[:, 3]
    rigid = lengths[:, 3] == 0.0
    s = components(nm.leg_scalars)  # (3, 4, F): s1, s2, s3
    s[1, rigid] = 1.0  # a rigid distal segment has s2 = 1
    # Scalars over 1 would ask a segment to stretch (marker data, rounding): clamp and count.
    s_clamped = np.any(s > 1.0 + 1e-9, axis=0)
    np.minimum(s, 1.0, out=s)

    def world(name):  # (F, 4, 3) body frame -> (3, 4, F) world
        return to_world(rb, components(nm.arrays[name]))

    leg_dir, plane_leg = world("leg_direction"), world("plane_leg")
    plane_upper, plane_distal = world("plane_upper"), world("plane_distal")
    origin = np.zeros_like(leg_dir)
    wrist, ext, c1 = wrist_from_scalars(origin, leg_dir, plane_leg, upper, distal, s)
    elbow, c2 = two_sphere(origin, wrist, col[:, 0], col[:, 1], plane_upper)
    has_plane = np.any(plane_distal != 0.0, axis=0)
    phalanx, c3 = two_sphere(wrist, ext, col[:, 2], col[:, 3],
                             np.where(has_plane, plane_distal, plane_leg))
    c3 &= ~rigid[:, None]
    distal_normal = np.where(rigid[:, None], cross(unit(ext)[0], plane_leg),
                             cross(unit(ext - wrist)[0], unit(phalanx - wrist)[0]))
    upper_normal = cross(unit(wrist)[0], unit(elbow)[0])
    left = -rb[:, 2]
    signs = {} if signs is None else signs
    return {k: LegPose(elbow[:, j], wrist[:, j], None if rigid[j] else phalanx[:, j],
                       ext[:, j], side_normal(upper_normal[:, j], left, signs, (k, "upper")),
                       side_normal(distal_normal[:, j], left, signs, (k, "distal")),
                       s_clamped[j] | c1[j] | c2[j] | c3[j])
            for j, k in enumerate(LIMBS)}


def placed(pose: LegPose, shoulder: np.ndarray) -> LegPose:
    """A leg pose relative to its shoulder, put at ``shoulder``."""
    return replace(pose, elbow=pose.elbow + shoulder, wrist=pose.wrist + shoulder,
                   phalanx=None if pose.phalanx is None else pose.phalanx + shoulder,
                   extremity=pose.extremity + shoulder)


def side_normal(normal: np.ndarray, left: np.ndarray, signs: dict, key) -> np.ndarray:
    """A leg plane's normal (3, F), turned to the body's left. The sign is decided once, on the
    first block (``signs`` keeps it), so that the twist it sets never flips between frames."""
    if key not in signs:
        signs[key] = 1.0 if np.median(inner(normal, left)) >= 0 else -1.0
    u, nrm = unit(normal if signs[key] > 0 else -normal)
    straight = nrm <= 1e-9
    return np.where(straight, left, u) if straight.any() else u
