"""Reconstruction: a `NormalizedMotion` on any target morphology, analytically, as a BVH motion.

The target skeleton is walked once from the root (vectorized over frames); each joint is turned
so that its children point where the normalized posture puts them (`pose.triad`/`pose.kabsch`),
and the realized child positions feed the next level:

* spine points — the spline's control points, scaled by the target's body size. A target with the
  same spine joints takes them as they are; another spine samples the spline (cubic, chord-length
  parameter) at its own joints' chord fractions, mapped piecewise-linearly so that tail tip, root,
  fore-girdle attachment and head tip correspond. Its bones keep the target's own typical shape
  (its reference pose, in the body frame) and take the source's *bending*: each bone turns as
  the source spline's chord between its two parameters turns away from its median direction;
  the trunk between the girdle attachments is not bent (the body frame already follows the
  source's girdles);
* shoulders/hips — on the same skeleton, the stored girdle segment from their spine attachment
  (× body size, so a moving scapula is reproduced); on another one they are carried rigidly by
  the spine joint they hang from (girdle geometries differ too much between species for a
  direction to transfer: a dog's hip joint hangs below and behind its pelvis, a model's beside);
* legs — from the realized shoulder/hip, the MKM-quad formula (`legs.wrist_from_scalars`), then
  the elbow/knee and the phalanx joint by the two-sphere method in their stored half-planes,
  with the target's segment lengths; a target whose distal part is one rigid segment has s2 = 1;
* other points — their stored direction from the parent when the target has the same point, else
  they keep their rest offset in the parent's frame.

Twist: each joint's rest left axis is turned toward the world direction of its half-plane's
normal (leg joints) or the stored spine roll (spine joints).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy.interpolate import CubicSpline

from .generic import EncodeError, GenericSkeleton
from .legs import inner, two_sphere, unit, wrist_from_scalars
from .limbs import LIMBS
from .motion import Motion
from .normalized import NormalizedMotion, rest_left, spine_attachments
from .pose import euler_channels, kabsch, rotation_sequence, triad
from .skeleton import Skeleton


class ReconstructError(EncodeError):
    """A target skeleton cannot carry the motion."""


@dataclass(eq=False)
class Target:
    """A body to reconstruct on: its skeleton, generic roles and rest pose (world positions)."""

    skeleton: Skeleton
    generic: GenericSkeleton
    rest: np.ndarray
    #: Local rotations (point -> 3×3) for joints the motion does not drive (a dog's scapula when
    #: the source has none): the target's own typical pose, else its rest pose.
    reference: dict[int, np.ndarray] = field(default_factory=dict)

    @staticmethod
    def rest_of(skeleton: Skeleton) -> np.ndarray:
        """World positions of the rest pose (every channel zero)."""
        from .kinematics import forward_kinematics

        return forward_kinematics(skeleton, np.zeros((1, skeleton.n_channels)))[0]

    @classmethod
    def of(cls, skeleton: Skeleton, generic: GenericSkeleton,
           values: np.ndarray | None = None) -> Target:
        """The target ``skeleton``; with ``values`` (its own motion), undriven joints take their
        mean local rotation over that motion instead of the rest pose."""
        rest = cls.rest_of(skeleton)
        reference = {}
        if values is not None and len(values):
            from scipy.spatial.transform import Rotation

            from .pose import local_rotations

            sample = values[np.linspace(0, len(values) - 1, min(len(values), 500)).astype(int)]
            for i in range(len(skeleton)):
                if skeleton.children[i] and rotation_sequence(skeleton, i)[1]:
                    r = Rotation.from_matrix(local_rotations(skeleton, sample, i)).mean()
                    reference[i] = r.as_matrix()
        for i in range(len(skeleton)):
            seq, _ = rotation_sequence(skeleton, i)
            if skeleton.children[i] and len(seq) not in (0, 3):
                raise ReconstructError(f"joint {skeleton.names[i]} has {len(seq)} rotation "
                                       "channel(s); reconstruction needs 3 (or none)")
        return cls(skeleton, generic, rest, reference)

    @cached_property
    def reference_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """World positions (points, 3) of the reference pose and its body frame (3, 3)."""
        from .normalized import body_frame

        sk = self.skeleton
        pos = np.zeros((len(sk), 3))
        rot = [np.eye(3)] * len(sk)
        for i in range(len(sk)):
            p = int(sk.parents[i])
            if p >= 0:
                pos[i] = pos[p] + rot[p] @ sk.offsets[i]
                rot[i] = rot[p] @ self.reference.get(i, np.eye(3))
            else:
                rot[i] = self.reference.get(i, np.eye(3))
        return pos, body_frame(pos[None], self.generic)[0]


@dataclass
class Reconstruction:
    motion: Motion
    positions: np.ndarray  # (frames, points, 3) realized world positions
    clamped: dict[str, int] = field(default_factory=dict)  # limb -> frames with a clamp
    notes: list[str] = field(default_factory=list)
    swing_limited: dict[str, np.ndarray] = field(default_factory=dict)
    lowering: np.ndarray | None = None  # retargeting: how far the body came down, per frame
    pattern: str | None = None  # retargeting: the posture the feet were given


@dataclass
class LegPose:
    """World positions of one leg's generic joints and the twist hints of its joints."""

    elbow: np.ndarray
    wrist: np.ndarray
    phalanx: np.ndarray | None
    extremity: np.ndarray
    upper_normal: np.ndarray
    distal_normal: np.ndarray
    clamped: np.ndarray
    limited: np.ndarray | None = None  # retargeting: swing frames pulled back within reach


def same_body(nm: NormalizedMotion, target: Target) -> bool:
    """Whether the target has the source's joints (same names in the same roles)."""
    gt = target.generic
    names = gt.names
    if tuple(names[i] for i in gt.spine) != nm.spine:
        return False
    return all([None if j is None else names[j] for j in gt.legs[k].joints]
               == nm.morphology[k]["joints"] for k in LIMBS)


def reconstruct(nm: NormalizedMotion, target: Target, legs_override=None) -> Reconstruction:
    """The motion on ``target``. ``legs_override(k, shoulder, body) -> LegPose | None`` lets a
    caller (retargeting with foot constraints) place a leg itself."""
    sk, gt = target.skeleton, target.generic
    n, npts = nm.n_frames, len(sk)
    scale = gt.body_size
    rb = nm.body_matrices()
    same = same_body(nm, target)

    def world(v):  # body-frame vectors (F, 3) -> world
        return np.einsum("fij,fj->fi", rb, v)

    left_w = -rb[:, :, 2]
    rest_hint = rest_left(target.rest, gt)
    x = np.zeros((n, npts, 3))
    rot: dict[int, np.ndarray] = {}
    x[:, 0] = nm.root_position * scale

    spine_pts, spine_lat = _spine_targets(nm, target, same)
    spine_median = np.median(spine_pts, axis=0)
    spine_index = {j: s for s, j in enumerate(gt.spine)}
    shoulders = {gt.legs[k].joints[0]: k for k in LIMBS}
    attach = spine_attachments(gt)
    ends = sorted(spine_index[attach[k]] for k in ("LF", "LH"))
    trunk = set(range(ends[0], ends[1] + 1))
    leg_joint_of = {}
    for k in LIMBS:
        for role, j in zip(("shoulder", "elbow", "wrist", "phalanx", "extremity"),
                           gt.legs[k].joints, strict=True):
            if j is not None:
                leg_joint_of[j] = (k, role)
    seg_index = {(s, p): i for i, (s, p) in enumerate(zip(nm.segments, nm.segment_parents,
                                                          strict=True))}
    legs: dict[str, LegPose] = {}
    clamped = {k: 0 for k in LIMBS}

    def desired(c: int) -> np.ndarray | None:
        """Where child point c should be (absolute), or None when only a direction is known."""
        if c in spine_index and same:
            return x[:, 0] + np.einsum("fij,fj->fi", rb, spine_pts[:, spine_index[c]]) * scale
        if c in shoulders and same:
            k = shoulders[c]
            return x[:, attach[k]] + world(nm.girdle_offsets[:, LIMBS.index(k)]) * scale
        if c in leg_joint_of and c not in shoulders:
            k, role = leg_joint_of[c]
            return getattr(legs[k], role)
        return None

    for j in range(npts):
        kids = sk.children[j]
        if not kids:
            continue
        if j in shoulders:
            k = shoulders[j]
            pose = legs_override(k, x[:, j], rb) if legs_override else None
            legs[k] = pose if pose is not None else place_leg(nm, k, x[:, j], rb, gt.legs[k])
            clamped[k] += int(np.count_nonzero(legs[k].clamped))
        rests, aims = [], []
        for c in kids:
            o = sk.offsets[c]
            if not np.any(o):
                continue
            d = desired(c)
            if d is not None:
                a = d - x[:, j]
            elif c in spine_index and j in spine_index:
                # Another spine keeps its own typical shape and takes the source's bending: the
                # bone's reference direction turned as the spline's chord between the two
                # joints' parameters turns away from its median direction.
                # The trunk between the girdles stays as it is in the body frame (the frame
                # already follows the source's girdles; its bending on a longer or shorter
                # trunk would move the target's girdles where the source's never went).
                ref_pos, ref_body = target.reference_pose
                d_ref = unit(ref_body.T @ (ref_pos[c] - ref_pos[j]))[0]
                if {spine_index[c], spine_index[j]} <= trunk:
                    a = np.broadcast_to(world(np.broadcast_to(d_ref, (n, 3))), (n, 3))
                else:
                    now = spine_pts[:, spine_index[c]] - spine_pts[:, spine_index[j]]
                    typical = spine_median[spine_index[c]] - spine_median[spine_index[j]]
                    a = world(_turn(unit(typical)[0], unit(now)[0], d_ref))
            else:
                key = (sk.names[c], sk.names[j])
                if key not in seg_index:
                    continue
                a = world(nm.segment_offsets[:, seg_index[key]])
            aim, norm = unit(a)
            if np.all(norm > 0):
                rests.append(o)
                aims.append(aim)
        hint = _hint(j, spine_index, spine_lat, leg_joint_of, legs, rb, left_w)
        parent = int(sk.parents[j])
        pr = rot.get(parent) if parent >= 0 else None
        if not aims:
            ref = target.reference.get(j, np.eye(3))
            rj = np.matmul(pr, ref) if pr is not None else np.broadcast_to(ref, (n, 3, 3))
        elif len(aims) == 1 or _collinear(rests):
            rj = triad(rests[0], rest_hint, aims[0], hint)
        else:
            # Children by their lengths, and the roll hint as a light extra pair (it only
            # matters where the children leave a rotation nearly free).
            w = np.array([np.linalg.norm(r) for r in rests])
            w = np.append(w, 0.1 * w.min())
            rj = kabsch(np.array(rests + [rest_hint]), np.stack(aims + [unit(hint)[0]], axis=1), w)
        rot[j] = rj
        for c in kids:
            x[:, c] = x[:, j] + np.einsum("fij,j->fi", rj, sk.offsets[c])
    values = _channels(sk, x[:, 0], rot, n)
    motion = Motion(sk, values, nm.frame_time, source=nm.source)
    notes = [] if same else [f"retargeted from {nm.source or 'the source'} "
                             f"(body size {nm.body_size:g} {nm.units}) to body size {scale:g}"]
    limited = {k: p.limited for k, p in legs.items() if p.limited is not None}
    return Reconstruction(motion, x, clamped, notes, swing_limited=limited)


def place_leg(nm: NormalizedMotion, k: str, shoulder: np.ndarray, rb: np.ndarray,
              leg) -> LegPose:
    """The stored posture of leg ``k`` on the target leg ``leg`` (a `GenericLeg`)."""
    li = LIMBS.index(k)
    s = nm.leg_scalars[:, li].copy()
    rigid_distal = leg.lengths[3] == 0.0
    if rigid_distal:
        s[:, 1] = 1.0
    # Scalars over 1 would ask a segment to stretch (marker data, rounding): clamp and count.
    s_clamped = np.any(s > 1.0 + 1e-9, axis=-1)
    s = np.minimum(s, 1.0)

    def world(v):
        return np.einsum("fij,fj->fi", rb, v)

    leg_dir = world(nm.leg_direction[:, li])
    plane_leg = world(nm.plane_leg[:, li])
    plane_upper = world(nm.plane_upper[:, li])
    plane_distal = world(nm.plane_distal[:, li])
    wrist, ext, c1 = wrist_from_scalars(shoulder, leg_dir, plane_leg, leg.upper, leg.distal, s)
    elbow, c2 = two_sphere(shoulder, wrist, leg.lengths[0], leg.lengths[1], plane_upper)
    phalanx = None
    if not rigid_distal:
        has_plane = np.any(plane_distal != 0.0, axis=-1, keepdims=True)
        plane = np.where(has_plane, plane_distal, plane_leg)
        phalanx, c3 = two_sphere(wrist, ext, leg.lengths[2], leg.lengths[3], plane)
        c2 = c2 | c3
        distal_normal = np.cross(unit(ext - wrist)[0], unit(phalanx - wrist)[0])
    else:
        distal_normal = np.cross(unit(ext - shoulder)[0], plane_leg)
    upper_normal = np.cross(unit(wrist - shoulder)[0], unit(elbow - shoulder)[0])
    left = -rb[:, :, 2]
    upper_normal = _side(upper_normal, left)
    distal_normal = _side(distal_normal, left)
    return LegPose(elbow, wrist, phalanx, ext, upper_normal, distal_normal, s_clamped | c1 | c2)


def _side(normal: np.ndarray, left: np.ndarray) -> np.ndarray:
    """A leg plane's normal, turned to the body's left over the whole motion (one sign, so the
    twist it sets never flips from frame to frame)."""
    sign = 1.0 if np.median(inner(normal, left)) >= 0 else -1.0
    u, nrm = unit(normal * sign)
    return np.where((nrm > 1e-9)[:, None], u, left)


def _hint(j, spine_index, spine_lat, leg_joint_of, legs, rb, left_w):
    if j in spine_index:
        return np.einsum("fij,fj->fi", rb, spine_lat[:, spine_index[j]])
    if j in leg_joint_of:
        k, role = leg_joint_of[j]
        pose = legs[k]
        return pose.upper_normal if role in ("shoulder", "elbow") else pose.distal_normal
    return left_w


def _collinear(rests: list[np.ndarray]) -> bool:
    a = unit(np.asarray(rests[0]))[0]
    return all(np.linalg.norm(np.cross(a, unit(np.asarray(r))[0])) < 1e-6 for r in rests[1:])


def _channels(sk: Skeleton, root_pos: np.ndarray, rot: dict[int, np.ndarray], n: int
              ) -> np.ndarray:
    values = np.zeros((n, sk.n_channels))
    for i in range(len(sk)):
        start = sk.channel_start[i]
        for k, c in enumerate(sk.channels[i]):
            if c.endswith("position"):
                axis = "XYZ".index(c[0])
                values[:, start + k] = root_pos[:, axis] if i == 0 else sk.offsets[i, axis]
        seq, cols = rotation_sequence(sk, i)
        if not cols or i not in rot:
            continue
        p = int(sk.parents[i])
        local = rot[i] if p < 0 else np.matmul(np.swapaxes(rot[p], 1, 2), rot[i])
        values[:, cols] = euler_channels(sk, i, local)
    return values


def _spine_targets(nm: NormalizedMotion, target: Target, same: bool):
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
    at, asrc = _anchors([0.0, root_t, fa_t, 1.0], [0.0, root_s, fa_s, 1.0])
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
    return sp, unit(lat)[0]


def _turn(a: np.ndarray, b: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``d`` turned by the smallest rotation taking unit ``a`` (3,) onto unit ``b`` (F, 3)
    (Rodrigues: c·d + v×d + v(v·d)/(1 + c), v = a×b, c = a·b)."""
    v = np.cross(a, b)
    c = b @ a
    safe = np.maximum(1.0 + c, 1e-12)
    return c[:, None] * d + np.cross(v, d) + v * ((v @ d) / safe)[:, None]


def _anchors(a: list[float], b: list[float]):
    """Strictly increasing anchor pairs (drops ones that would fold the map)."""
    ka, kb = [a[0]], [b[0]]
    for x, y in zip(a[1:], b[1:], strict=True):
        if x > ka[-1] and y > kb[-1]:
            ka.append(x)
            kb.append(y)
    return np.array(ka), np.array(kb)
