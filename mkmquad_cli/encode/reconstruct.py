"""Reconstruction: a `NormalizedMotion` on any target morphology, analytically, as a BVH motion.

The target skeleton is walked from the root, one block of frames at a time (vectorized over the
block, which stays in the cache); each joint is turned so that its children point where the
normalized posture puts them (`pose.triad`: the first spine child or longest bone exactly, a
second bone or the twist hint for the rest), and the realized child positions feed the next
level:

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
* other points — their stored direction from the parent when the target has the same point;
  joints the motion does not drive keep the target's own typical pose (their mean local
  rotation in its own motion; the rest pose for a body built from lengths).

Twist: each joint's rest left axis is turned toward the world direction of its half-plane's
normal (leg joints) or the stored spine roll (spine joints).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np

from ..core.errors import MkmquadError
from ..core.limbs import LIMBS
from ..core.motion import Motion
from ..core.normalized import NormalizedMotion
from ..core.skeleton import Skeleton
from .generic_skeleton import EncodeError, GenericSkeleton
from .joint_rotations import (
    compose,
    euler_channels,
    rotate,
    rotation_sequence,
    to_world,
    transpose,
    triad,
    unwrap_degrees,
)
from .leg_geometry import components, inner, unit
from .leg_placement import LegPose, place_legs, placed
from .normalize import rest_left, spine_attachments
from .spine_targets import spine_targets, turn_towards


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
        from ..core.kinematics import forward_kinematics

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

            from .joint_rotations import local_rotations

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
        from .normalize import body_frame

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
    points: np.ndarray  # (points, 3, frames) realized world positions, component-major
    clamped: dict[str, int] = field(default_factory=dict)  # limb -> frames with a clamp
    notes: list[str] = field(default_factory=list)
    swing_limited: dict[str, np.ndarray] = field(default_factory=dict)
    lowering: np.ndarray | None = None  # retargeting: how far the body came down, per frame
    pattern: str | None = None  # retargeting: the posture the feet were given
    travel: dict | None = None  # retargeting: the travel factor, its basis and the speeds

    @cached_property
    def positions(self) -> np.ndarray:
        """(frames, points, 3) realized world positions (the layout of `Points`)."""
        return np.ascontiguousarray(self.points.transpose(2, 0, 1))


def same_body(nm: NormalizedMotion, target: Target) -> bool:
    """Whether the target has the source's joints (same names in the same roles)."""
    gt = target.generic
    names = gt.names
    if tuple(names[i] for i in gt.spine) != nm.spine:
        return False
    return all([None if j is None else names[j] for j in gt.legs[k].joints]
               == nm.morphology[k]["joints"] for k in LIMBS)


#: Frames per block of the walk: the working set of one block stays in the cache.
BLOCK_FRAMES = 8192


def reconstruct(nm: NormalizedMotion, target: Target, legs_override=None,
                channels: bool = True, threads: int = 1) -> Reconstruction:
    """The motion on ``target``, block of frames by block of frames.

    ``legs_override(k, shoulder, body, frames) -> LegPose | None`` lets a caller (retargeting
    with foot constraints) place a leg itself for the frames of a block (``shoulder`` (3, F) and
    ``body`` (3, 3, F) component-major). Without ``channels`` only the posture is computed
    (positions and rotations; the motion's channels stay zero): what a runtime needs, without
    the BVH Euler conversion. ``threads`` > 1 walks blocks in parallel (numpy releases the GIL
    in its loops); every block writes its own frames, so the result is the same for any count.
    """
    sk, gt = target.skeleton, target.generic
    n, npts = nm.n_frames, len(sk)
    plan = _Plan(nm, target)
    points = np.empty((npts, 3, n))
    values = np.zeros((n, sk.n_channels))
    signs: dict = {}

    def block(frames: slice) -> list:
        x, rot, legs = _walk(plan, nm.slice(frames), frames, legs_override, signs,
                             points[:, :, frames], eager=channels)
        if channels:
            values[frames] = _channels(sk, x[0], rot, x.shape[2])
        return [(k, int(np.count_nonzero(p.clamped)), p.limited) for k, p in legs.items()]

    blocks = [slice(f0, min(n, f0 + BLOCK_FRAMES)) for f0 in range(0, n, BLOCK_FRAMES)]
    # The first block alone: it decides the twist signs every other block then reads.
    done = [block(blocks[0])] if blocks else []
    if threads > 1 and len(blocks) > 2:
        with ThreadPoolExecutor(threads) as pool:
            done += list(pool.map(block, blocks[1:]))
    else:
        done += [block(b) for b in blocks[1:]]
    clamped = {k: 0 for k in LIMBS}
    limited: dict[str, list[np.ndarray]] = {}
    for legs in done:  # in frame order, whatever the order blocks finished in
        for k, count, lim in legs:
            clamped[k] += count
            if lim is not None:
                limited.setdefault(k, []).append(lim)
    if channels:  # continuous angle curves over the whole motion (blocks were converted apart)
        cols = [c for i in range(len(sk)) for c in rotation_sequence(sk, i)[1]]
        values[:, cols] = unwrap_degrees(values[:, cols])
    _finite_or_fail(points, values, sk, nm)
    motion = Motion(sk, values, nm.frame_time, source=nm.source)
    notes = [] if plan.same else [f"retargeted from {nm.source or 'the source'} "
                                  f"(body size {nm.body_size:g} {nm.units}) to body size "
                                  f"{gt.body_size:g}"]
    return Reconstruction(motion, points, clamped, notes,
                          swing_limited={k: np.concatenate(v) for k, v in limited.items()})


def _finite_or_fail(points: np.ndarray, values: np.ndarray, sk: Skeleton,
                    nm: NormalizedMotion) -> None:
    """Never a NaN or an infinity out of reconstruct (docs/s4d.md): an error naming the first
    frame and point instead (a motion built in memory is not checked as a file is on read)."""
    bad = ~np.isfinite(points).all(axis=1)  # (points, frames)
    if bad.any():
        p, f = np.argwhere(bad)[0]
        raise MkmquadError(f"reconstruct: point {sk.names[p]} is not finite at frame {f} "
                           "(the motion's values are out of range)", nm.source or None)
    rows = ~np.isfinite(values).all(axis=1)
    if rows.any():
        raise MkmquadError(f"reconstruct: a channel is not finite at frame "
                           f"{int(np.argmax(rows))}", nm.source or None)


class _Plan:
    """What the walk needs that does not change from frame to frame."""

    def __init__(self, nm: NormalizedMotion, target: Target):
        gt = target.generic
        self.target = target
        self.same = same_body(nm, target)
        self.rest_hint = rest_left(target.rest, gt)
        self.spine_pts, self.spine_lat = spine_targets(nm, target, self.same)
        # The spine's typical shape: a median over an even subsample is as good and 10x cheaper.
        step = max(1, len(self.spine_pts) // 20000)
        self.spine_median = np.median(self.spine_pts[::step], axis=0)
        self.spine_index = {j: s for s, j in enumerate(gt.spine)}
        self.shoulders = {gt.legs[k].joints[0]: k for k in LIMBS}
        self.attach = spine_attachments(gt)
        ends = sorted(self.spine_index[self.attach[k]] for k in ("LF", "LH"))
        self.trunk = set(range(ends[0], ends[1] + 1))
        self.leg_joint_of = {}
        for k in LIMBS:
            for role, j in zip(("shoulder", "elbow", "wrist", "phalanx", "extremity"),
                               gt.legs[k].joints, strict=True):
                if j is not None:
                    self.leg_joint_of[j] = (k, role)
        self.seg_index = {(a, b): i for i, (a, b) in enumerate(zip(
            nm.segments, nm.segment_parents, strict=True))}
        ref_pos, ref_body = target.reference_pose
        self.ref_dir = {}
        sk = target.skeleton
        for c in range(1, len(sk)):
            j = int(sk.parents[c])
            d = ref_body.T @ (ref_pos[c] - ref_pos[j])
            norm = np.linalg.norm(d)
            self.ref_dir[c] = d / norm if norm > 0 else d
        self.bone_length = np.linalg.norm(sk.offsets, axis=1)
        # Children of each joint that have a bone, spine children first (they carry the trunk),
        # then the longest.
        self.order = {j: sorted((c for c in sk.children[j] if np.any(sk.offsets[c])),
                                key=lambda c: (c not in self.spine_index,
                                               -np.linalg.norm(sk.offsets[c])))
                      for j in range(len(sk))}


def _walk(plan: _Plan, nm: NormalizedMotion, frames: slice, legs_override, signs: dict,
          x: np.ndarray, eager: bool = True):
    """One block: world positions into ``x`` (points, 3, F), world rotations (3, 3, F) of the
    joints (``eager``: every one; otherwise only those the positions need, the others on
    demand), and the legs' poses; every array component-major.

    Longer than the house rule on purpose: one walk over the joints in topological order whose
    two inner functions (a child's aim, a joint's rotation) share the block's lazily turned
    arrays and the positions realized so far; split apart they would pass a dozen arrays."""
    target = plan.target
    sk, gt = target.skeleton, target.generic
    n, npts = nm.n_frames, len(sk)
    scale = gt.body_size
    rb = np.ascontiguousarray(nm.body_matrices().transpose(1, 2, 0))  # (3, 3, F)
    spine_index, shoulders = plan.spine_index, plan.shoulders

    # Every stored body-frame array the walk may use, turned to the world once per block.
    lazy: dict[str, np.ndarray] = {}

    def in_world(name: str) -> np.ndarray:
        if name not in lazy:
            source = {"spine": plan.spine_pts, "lateral": plan.spine_lat}.get(name)
            local = source[frames] if source is not None else nm.arrays[name]
            lazy[name] = to_world(rb, components(local))  # (3, k, F)
        return lazy[name]

    left_w = -rb[:, 2]
    rot = _Rotations()
    x[0] = components(nm.root_position) * scale
    legs: dict[str, LegPose] = {}
    relative = None  # the four legs' stored posture, relative to their shoulders

    def aim_of(c: int, j: int) -> np.ndarray | None:
        """The world direction (unnormalized) from joint j to its child c, if the motion says."""
        if c in spine_index and plan.same:
            if "spine_at" not in lazy:  # every spine point's place, in one go
                lazy["spine_at"] = in_world("spine") * scale + x[0][:, None]
            return lazy["spine_at"][:, spine_index[c]] - x[j]
        if c in shoulders and plan.same:
            k = shoulders[c]
            return (x[plan.attach[k]] + in_world("girdle_offsets")[:, LIMBS.index(k)] * scale
                    - x[j])
        if c in plan.leg_joint_of and c not in shoulders:
            k, role = plan.leg_joint_of[c]
            return getattr(legs[k], role) - x[j]
        if c in spine_index and j in spine_index:
            # Another spine keeps its own typical shape and takes the source's bending: the
            # bone's reference direction turned as the spline's chord between the two joints'
            # parameters turns away from its median direction. The trunk between the girdles
            # stays as it is in the body frame (the frame already follows the source's girdles;
            # bending a longer or shorter trunk would move the girdles where the source's never
            # went).
            d_ref = plan.ref_dir[c]
            if {spine_index[c], spine_index[j]} <= plan.trunk:
                return rotate(rb, d_ref)
            sp = plan.spine_pts[frames]
            now = components(sp[:, spine_index[c]] - sp[:, spine_index[j]])
            typical = plan.spine_median[spine_index[c]] - plan.spine_median[spine_index[j]]
            return to_world(rb, turn_towards(typical / np.linalg.norm(typical), unit(now)[0], d_ref))
        key = (sk.names[c], sk.names[j])
        if key in plan.seg_index:
            return in_world("segment_offsets")[:, plan.seg_index[key]]
        return None

    for j in range(npts):
        kids = sk.children[j]
        if not kids:
            continue
        if j in shoulders:
            k = shoulders[j]
            pose = legs_override(k, x[j], rb, frames) if legs_override else None
            if pose is None:
                if relative is None:
                    relative = place_legs(nm, rb, [gt.legs[m] for m in LIMBS], signs)
                pose = placed(relative[k], x[j])
            legs[k] = pose
        aimed, rests, aims = [], [], []
        for c in plan.order[j]:
            a = aim_of(c, j)
            if a is None:
                continue
            norm = np.sqrt(inner(a, a))
            if np.all(norm > 0):
                aimed.append(c)
                rests.append(sk.offsets[c])
                aims.append(a / norm)

        def rotation(j=j, rests=rests, aims=aims):
            parent = int(sk.parents[j])
            if not aims:
                ref = target.reference.get(j, np.eye(3))
                return compose(rot[parent], ref[:, :, None]) if parent >= 0 else \
                    np.broadcast_to(ref[:, :, None], (3, 3, n))
            second = _most_perpendicular(tuple(map(tuple, rests)))
            if second is None:  # one bone (or collinear ones): the twist from the hint
                hint = _hint(j, spine_index, in_world, plan.leg_joint_of, legs, left_w)
                return triad(rests[0], plan.rest_hint, aims[0], hint)
            # two bones fix the rotation (exactly, when the aims fit the rest offsets)
            return triad(rests[0], rests[second], aims[0], aims[second])

        # TRIAD turns the first aimed bone exactly onto its aim, so that child's place needs
        # no rotation; without channels a joint whose other children are all at its own place
        # leaves its rotation to be computed only if a child asks for it (most of a skeleton).
        first = aimed[0] if aimed else None
        if eager or any(c != first and np.any(sk.offsets[c]) for c in kids):
            rot[j] = rotation()
            for c in kids:
                np.add(x[j], rotate(rot[j], sk.offsets[c]), out=x[c])
        else:
            rot.defer(j, rotation)
            for c in kids:
                if c == first:
                    np.multiply(aims[0], plan.bone_length[c], out=x[c])
                    x[c] += x[j]
                else:
                    x[c] = x[j]
    return x, rot, legs


class _Rotations(dict):
    """Joint → world rotations (3, 3, F); a deferred one is computed when first read."""

    def __init__(self):
        super().__init__()
        self._pending = {}

    def defer(self, j: int, compute) -> None:
        self._pending[j] = compute

    def __missing__(self, j: int) -> np.ndarray:
        value = self[j] = self._pending.pop(j)()
        return value


#: A second bone fixes a joint's twist only if it stands at least this far (sine of the angle)
#: from the first: nearly collinear bones (a synthetic pelvis's spine and tail, 0.1 degree
#: apart) would turn the joint about its first bone by whatever tiny sideways bend the second
#: one's aim has (the hind legs then swung from side to side); such a joint takes its twist
#: from its hint (the spine's stored roll, a leg's plane) instead.
SECOND_BONE_MIN_SINE = 0.2


@lru_cache(maxsize=4096)
def _most_perpendicular(rests: tuple[tuple[float, ...], ...]) -> int | None:
    """Index of the rest offset most perpendicular to the first, None if all are (nearly)
    collinear (`SECOND_BONE_MIN_SINE`)."""
    a = np.array(rests[0]) / np.linalg.norm(rests[0])
    best, where = SECOND_BONE_MIN_SINE, None
    for i, r in enumerate(rests[1:], start=1):
        r = np.array(r)
        s = np.linalg.norm(np.cross(a, r / np.linalg.norm(r)))
        if s > best:
            best, where = s, i
    return where


def _hint(j, spine_index, in_world, leg_joint_of, legs, left_w):
    if j in spine_index:
        return in_world("lateral")[:, spine_index[j]]
    if j in leg_joint_of:
        k, role = leg_joint_of[j]
        pose = legs[k]
        return pose.upper_normal if role in ("shoulder", "elbow") else pose.distal_normal
    return left_w


def _channels(sk: Skeleton, root_pos: np.ndarray, rot: dict[int, np.ndarray], n: int
              ) -> np.ndarray:
    """BVH channel values (F, channels) from the root position (3, F) and world rotations."""
    values = np.zeros((n, sk.n_channels))
    for i in range(len(sk)):
        start = sk.channel_start[i]
        for k, c in enumerate(sk.channels[i]):
            if c.endswith("position"):
                axis = "XYZ".index(c[0])
                values[:, start + k] = root_pos[axis] if i == 0 else sk.offsets[i, axis]
        seq, cols = rotation_sequence(sk, i)
        if not cols or i not in rot:
            continue
        p = int(sk.parents[i])
        local = rot[i] if p < 0 else compose(transpose(rot[p]), rot[i])
        values[:, cols] = euler_channels(sk, i, local)
    return values


