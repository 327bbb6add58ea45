"""The runtime step: a crowd's postures at time t, vectorized over characters (docs/engine.md).

As in ozz-animation, the offline side prepares compact arrays (`MotionBank.of`, `Crowd.of`);
`Crowd.step(t)` only gathers, scales and adapts, over arrays of every character at once
(component-major: vectors (3, ...), legs (…, 4, C)), with no file access. Per character:

1. **Sampling** — its motion at its local time (looped motions wrap and add their displacement
   per cycle), linear between frames, directions renormalized;
2. **Morphological adaptation** — the normalized posture scaled to the character: root by its
   body size, legs by its own segment lengths (MKM-quad's s1 s2 s3 formula), girdles from its own
   rest geometry, rigid in the body frame;
3. **Ground adaptation** — the body follows the terrain under it (the motion's height above its
   own ground is kept); a foot that touches down gets a footprint on the terrain where it
   lands and stays on it until it lifts (no skating by construction); where a stance leg cannot
   reach its footprint, the girdle comes down: h_bust = min(h_fore legs, h_style) for the fore
   girdle, h_root = min(h_hind legs, h_style) for the hind one (MISSION.md §2); the wrist, elbow
   and phalanx joints are then placed analytically in their stored half-planes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..legs import components, inner, two_sphere, unit, wrist_from_scalars
from ..limbs import LIMBS
from ..normalized import NormalizedMotion, body_frame
from ..pose import to_world

_LEG_CHANNELS = ("leg_direction", "leg_scalars", "plane_leg", "plane_upper", "plane_distal")


@dataclass
class MotionBank:
    """Every motion of a scene in one set of arrays (frames of all motions end to end)."""

    names: tuple[str, ...]
    start: np.ndarray  # (M,) first frame of each motion in the arrays
    length: np.ndarray  # (M,) frames
    fps: np.ndarray  # (M,)
    displacement: np.ndarray  # (3, M) root displacement per cycle, /B (0 when not a loop)
    ground: np.ndarray  # (M,) the motion's own ground height, /B
    root: np.ndarray  # (3, N)
    body: np.ndarray  # (3, 3, N)
    legs: dict[str, np.ndarray]  # channel -> (3, 4, N)
    support: np.ndarray  # (4, N) bool, stance

    @classmethod
    def of(cls, motions: dict[str, NormalizedMotion]) -> MotionBank:
        names = tuple(motions)
        nms = [motions[n] for n in names]
        length = np.array([m.n_frames for m in nms])
        start = np.concatenate([[0], np.cumsum(length)[:-1]])
        cat = {k: np.concatenate([m.arrays[k] for m in nms]) for k in
               ("root_position", "body_rotation", "support") + _LEG_CHANNELS}
        disp = np.array([m.loop["displacement"] if m.loop else [0.0, 0.0, 0.0] for m in nms]).T
        ground = np.array([float(m.ground.get("level", 0.0)) for m in nms])
        body = Rotation.from_quat(cat["body_rotation"]).as_matrix()
        return cls(names, start, length, np.array([m.fps for m in nms]), disp, ground,
                   components(cat["root_position"]), np.ascontiguousarray(body.transpose(1, 2, 0)),
                   {k: components(cat[k]) for k in _LEG_CHANNELS}, cat["support"].T == 1)


@dataclass
class CrowdPose:
    """One step's result (component-major)."""

    root: np.ndarray  # (3, C)
    shoulder: np.ndarray  # (3, 4, C) shoulders/hips
    elbow: np.ndarray
    wrist: np.ndarray
    phalanx: np.ndarray  # (phalanx joint; the extremity where a leg has none)
    extremity: np.ndarray
    stance: np.ndarray  # (4, C)
    clamped: np.ndarray  # (4, C) legs that could not reach


class Crowd:
    """Characters as arrays; `step` is one vectorized update of all of them."""

    def __init__(self, bank: MotionBank, lengths: np.ndarray, girdles: np.ndarray,
                 body_size: np.ndarray, terrain, motion: np.ndarray | None = None,
                 start_s: np.ndarray | None = None, position: np.ndarray | None = None,
                 heading_deg: np.ndarray | None = None):
        c = len(body_size)
        self.bank, self.terrain = bank, terrain
        self.lengths = np.asarray(lengths, float)  # (4 segments, 4 legs, C)
        self.girdles = np.asarray(girdles, float)  # (3, 4, C), body frame, character units
        self.size = np.asarray(body_size, float)  # (C,)
        self.motion = np.zeros(c, np.int64) if motion is None else np.asarray(motion)
        self.start_s = np.zeros(c) if start_s is None else np.asarray(start_s, float)
        self.position = np.zeros((3, c)) if position is None else np.asarray(position, float)
        a = np.radians(np.zeros(c) if heading_deg is None else np.asarray(heading_deg, float))
        cos, sin, zero, one = np.cos(a), np.sin(a), np.zeros(c), np.ones(c)
        self.heading = np.array([[cos, zero, sin], [zero, one, zero], [-sin, zero, cos]])
        self.footprint = np.zeros((3, 4, c))
        self.planted = np.zeros((4, c), bool)
        l4 = self.lengths
        self.upper, self.distal = l4[0] + l4[1], l4[2] + l4[3]

    @classmethod
    def of(cls, bank: MotionBank, targets, terrain, **kw) -> Crowd:
        """A crowd of reconstruction `Target`s (their generic legs and rest girdles)."""
        lengths = np.array([[t.generic.legs[k].lengths for k in LIMBS] for t in targets])
        girdles, sizes = [], []
        for t in targets:
            g = t.generic
            rb = body_frame(t.rest[None], g)[0]
            root = t.rest[g.root]
            girdles.append([rb.T @ (t.rest[g.legs[k].joints[0]] - root) for k in LIMBS])
            sizes.append(g.body_size)
        return cls(bank, lengths.transpose(2, 1, 0), np.array(girdles).transpose(2, 1, 0),
                   np.array(sizes), terrain, **kw)

    def step(self, t: float) -> CrowdPose:
        b, size = self.bank, self.size
        m = self.motion
        local = np.maximum(t - self.start_s, 0.0) * b.fps[m]
        n = b.length[m]
        cycles = np.floor(local / n)
        f = local - cycles * n
        i0 = np.floor(f).astype(np.int64)
        w = f - i0
        g0, g1 = b.start[m] + i0, b.start[m] + (i0 + 1) % n

        def lerp(a):
            return a[..., g0] * (1 - w) + a[..., g1] * w

        # Root: the motion's height above its own ground, over the terrain under the body.
        root_n = lerp(b.root) + cycles * b.displacement[:, m]
        root = to_world(self.heading, root_n * size) + self.position
        root[1] += self.terrain(root[0], root[2]) - b.ground[m] * size - self.position[1]
        body = to_world(self.heading, lerp(b.body))  # (3, 3, C): columns turned by heading
        shoulder = root[:, None] + to_world(body, self.girdles)
        legs = {k: lerp(b.legs[k]) for k in _LEG_CHANNELS}
        stance = b.support[:, g0]

        def world(v):
            return to_world(body, v)

        s = np.minimum(legs["leg_scalars"], 1.0)
        rigid = self.lengths[3] == 0.0
        s[1] = np.where(rigid, 1.0, s[1])
        leg_dir, plane_leg = unit(world(legs["leg_direction"]))[0], world(legs["plane_leg"])
        wrist, ext, _ = wrist_from_scalars(shoulder, leg_dir, plane_leg, self.upper,
                                           self.distal, s)
        foot = ext - wrist  # the distal part's shape, kept while the foot is planted
        # Footprints: set on touchdown on the terrain where the foot comes down, dropped on lift.
        landing = stance & ~self.planted
        if landing.any():
            ground_y = self.terrain(ext[0], ext[2])
            spot = np.stack([ext[0], ground_y, ext[2]])
            self.footprint = np.where(landing, spot, self.footprint)
        self.planted = stance.copy()
        ext = np.where(stance, self.footprint, ext)
        wrist = np.where(stance, ext - foot, wrist)
        # h_bust / h_root: lower each girdle until its stance legs reach their wrists.
        up = np.array([0.0, 1.0, 0.0])[:, None, None]
        v = shoulder - wrist
        vu = v[1]
        horiz2 = np.maximum(inner(v, v) - vu * vu, 0.0)
        reach2 = self.upper * self.upper
        need = np.where(stance & (horiz2 <= reach2), vu - np.sqrt(np.maximum(reach2 - horiz2,
                                                                              0.0)), 0.0)
        need = np.maximum(need, 0.0)
        drop = np.stack([need[:2].max(axis=0), need[2:].max(axis=0)])  # fore, hind (2, C)
        lowering = up * drop[[0, 0, 1, 1]][None]
        shoulder = shoulder - lowering
        root = root - np.array([0.0, 1.0, 0.0])[:, None] * drop[1][None]
        swing = ~stance  # a swinging leg comes down with its girdle
        wrist = np.where(swing, wrist - lowering, wrist)
        ext = np.where(swing, ext - lowering, ext)
        # Swing feet stay above the terrain.
        low = np.minimum(ext[1] - self.terrain(ext[0], ext[2]), 0.0)
        lift = np.where(stance, 0.0, -low)
        ext = ext + up * lift[None]
        wrist = wrist + up * lift[None]
        v, d = unit(wrist - shoulder)
        clamped = d > self.upper * (1 + 1e-9)
        wrist = np.where(clamped, shoulder + v * self.upper, wrist)
        elbow, c1 = two_sphere(shoulder, wrist, self.lengths[0], self.lengths[1],
                               world(legs["plane_upper"]))
        plane_d = world(legs["plane_distal"])
        has = np.any(plane_d != 0.0, axis=0)
        phalanx, _ = two_sphere(wrist, ext, self.lengths[2], self.lengths[3],
                                np.where(has, plane_d, plane_leg))
        phalanx = np.where(rigid, ext, phalanx)
        return CrowdPose(root, shoulder, elbow, wrist, phalanx, ext, stance,
                         (clamped | c1) & stance)
