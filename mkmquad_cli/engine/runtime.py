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

from ..legs import components, cross, inner, two_sphere, unit, wrist_from_scalars
from ..limbs import LIMBS
from ..normalized import NormalizedMotion
from ..pose import to_world

_LEG_CHANNELS = ("leg_direction", "leg_scalars", "plane_leg", "plane_upper", "plane_distal")
#: Body parts that carry their own priorities: the root (trajectory and trunk), then each leg.
PARTS = ("root",) + LIMBS
#: MKM's blending parameters: an action more than DELTA_P below another is negligible; at
#: DELTA_P below it, its weight has fallen to EPSILON.
DELTA_P = 1.0
EPSILON = 0.01
#: A raised joint of a planted foot stands at least this high (leg lengths) over the tip.
RAISED_MIN_LEGLEN = 0.08
#: Concurrent actions a character can hold besides its locomotion.
EXTRA_ACTIONS = 3


def phi(p1: np.ndarray, p2: np.ndarray, delta_p: float = DELTA_P, epsilon: float = EPSILON
        ) -> np.ndarray:
    """MKM's Φ(P¹, P²): 1 if P¹ ≥ P², 0 if P¹ < P² − ΔP, else exp(ln ε · ((P² − P¹)/ΔP)²)
    (equal priorities weigh alike)."""
    gap = np.asarray(p2, float) - np.asarray(p1, float)
    out = np.exp(np.log(epsilon) * (gap / delta_p) ** 2)
    return np.where(gap <= 0, 1.0, np.where(gap > delta_p, 0.0, out))


def blend_weights(priorities: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Normalized weights (actions, ...) of active actions from their priorities (actions,
    ...): each action's weight is the product of Φ against every other active action, so an
    action is weighed down by those above it and ignored when far below; the weights of a part
    sum to 1."""
    k = len(priorities)
    w = np.where(active, 1.0, 0.0)
    for j in range(k):
        for q in range(k):
            if q != j:
                w[j] = w[j] * np.where(active[q], phi(priorities[j], priorities[q]), 1.0)
    total = w.sum(axis=0)
    return w / np.where(total > 0, total, 1.0)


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
        cat = {k: np.concatenate([m.arrays[k] for m in nms]) for k in ("support",) + _LEG_CHANNELS}
        # Each motion in its own travel frame: it starts at the origin and travels along +x,
        # so that motions can follow one another and a character's heading decides the way.
        roots, bodies, disps = [], [], []
        for mo in nms:
            r = mo.root_position
            d = np.array(mo.loop["displacement"]) if mo.loop else r[-1] - r[0]
            yaw = np.arctan2(-d[2], d[0]) if np.hypot(d[0], d[2]) > 1e-12 else 0.0
            turn = Rotation.from_rotvec([0.0, -yaw, 0.0])
            roots.append(turn.apply(r - r[0] * [1.0, 0.0, 1.0]))
            bodies.append((turn * Rotation.from_quat(mo.body_rotation)).as_matrix())
            disps.append(turn.apply(d) if mo.loop else np.zeros(3))
        ground = np.array([float(m.ground.get("level", 0.0)) for m in nms])
        body = np.concatenate(bodies)
        return cls(names, start, length, np.array([m.fps for m in nms]), np.array(disps).T,
                   ground, components(np.concatenate(roots)),
                   np.ascontiguousarray(body.transpose(1, 2, 0)),
                   {k: components(cat[k]) for k in _LEG_CHANNELS}, cat["support"].T == 1)


def _turn(v: np.ndarray, axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Vectors (3, C) turned by ``angle`` (C,) about unit ``axis`` (3, C)."""
    return Rotation.from_rotvec((axis * angle).T).apply(v.T).T


@dataclass
class CrowdPose:
    """One step's result (component-major)."""

    root: np.ndarray  # (3, C)
    body: np.ndarray  # (3, 3, C) body frames (columns forward, up, right)
    shoulder: np.ndarray  # (3, 4, C) shoulders/hips
    elbow: np.ndarray
    wrist: np.ndarray
    phalanx: np.ndarray  # (phalanx joint; the extremity where a leg has none)
    extremity: np.ndarray
    stance: np.ndarray  # (4, C)
    clamped: np.ndarray  # (4, C) legs that could not reach


class Crowd:
    """Characters as arrays; `step` is one vectorized update of all of them.

    Each character plays one motion (layer A) and, during a gait change, also the next one
    (layer B) with a blend weight that rises from 0 to 1 over the change (`change_gait`). Time
    advances by ``rate`` × the motion's own frame rate (`set_rate`); the root is integrated
    from the blended root velocity, so a change of motion never makes the body jump."""

    def __init__(self, bank: MotionBank, lengths: np.ndarray, girdles: np.ndarray,
                 body_size: np.ndarray, terrain, motion: np.ndarray | None = None,
                 start_s: np.ndarray | None = None, position: np.ndarray | None = None,
                 heading_deg: np.ndarray | None = None):
        c = len(body_size)
        self.bank, self.terrain = bank, terrain
        self.lengths = np.asarray(lengths, float)  # (4 segments, 4 legs, C)
        self.girdles = np.asarray(girdles, float)  # (3, 4, C), body frame, character units
        self.size = np.asarray(body_size, float)  # (C,)
        self.motion = np.zeros(c, np.int64) if motion is None else np.asarray(motion).copy()
        start = np.zeros(c) if start_s is None else np.asarray(start_s, float)
        self.phase = -start * bank.fps[self.motion]  # frames into the motion (< 0: not yet)
        self.rate = np.ones(c)
        self.next_motion = np.full(c, -1)
        self.next_phase = np.zeros(c)
        self.blend_from = np.full(c, np.inf)
        self.blend_to = np.full(c, np.inf)
        self.position = np.zeros((3, c)) if position is None else np.asarray(position, float)
        self.position = self.position.copy()
        a = np.radians(np.zeros(c) if heading_deg is None else np.asarray(heading_deg, float))
        cos, sin, zero, one = np.cos(a), np.sin(a), np.zeros(c), np.ones(c)
        self.heading = np.array([[cos, zero, sin], [zero, one, zero], [-sin, zero, cos]])
        self.footprint = np.zeros((3, 4, c))
        self.planted = np.zeros((4, c), bool)
        self.t = None
        #: Per character, the foot posture its supports take: 0 keep the motion's, 1
        #: plantigrade (metapodials flat), 2 digitigrade or 3 unguligrade (metapodials raised).
        self.pattern = np.zeros(c, np.int64)
        # The locomotion's priorities per part, and up to EXTRA_ACTIONS concurrent actions.
        self.priority = np.ones((len(PARTS), c))
        self.extra_motion = np.full((EXTRA_ACTIONS, c), -1)
        self.extra_phase = np.zeros((EXTRA_ACTIONS, c))
        self.extra_priority = np.zeros((EXTRA_ACTIONS, len(PARTS), c))
        l4 = self.lengths
        self.upper, self.distal = l4[0] + l4[1], l4[2] + l4[3]

    @classmethod
    def of(cls, bank: MotionBank, targets, terrain, **kw) -> Crowd:
        """A crowd of reconstruction `Target`s (their generic legs and rest girdles)."""
        lengths = np.array([[t.generic.legs[k].lengths for k in LIMBS] for t in targets])
        girdles, sizes = [], []
        for t in targets:
            g = t.generic
            ref, rb = t.reference_pose  # the body's own typical pose, and its body frame
            girdles.append([rb.T @ (ref[g.legs[k].joints[0]] - ref[g.root]) for k in LIMBS])
            sizes.append(g.body_size)
        return cls(bank, lengths.transpose(2, 1, 0), np.array(girdles).transpose(2, 1, 0),
                   np.array(sizes), terrain, **kw)

    # ---- commands (between steps)

    def set_rate(self, who, rate: float) -> None:
        """Playback rate of the characters ``who`` (1 = the motion's own timing, 0 = stand)."""
        self.rate[who] = max(float(rate), 0.0)

    def set_priority(self, who: int, priorities, motion: int | None = None) -> None:
        """Priorities (one per part of PARTS, or one for all) of character ``who``'s locomotion,
        or of its concurrent action playing ``motion``."""
        p = np.broadcast_to(np.asarray(priorities, float), (len(PARTS),))
        slot = self._slot(who, motion) if motion is not None else None
        if slot is None:
            self.priority[:, who] = p
        else:
            self.extra_priority[slot, :, who] = p

    def add_action(self, who: int, motion: int, priorities) -> None:
        """Play ``motion`` alongside character ``who``'s locomotion, blended by priorities."""
        free = np.flatnonzero(self.extra_motion[:, who] < 0)
        if not len(free):
            raise ValueError(f"at most {EXTRA_ACTIONS} concurrent actions per character")
        k = int(free[0])
        self.extra_motion[k, who] = motion
        self.extra_phase[k, who] = 0.0
        self.extra_priority[k, :, who] = np.broadcast_to(np.asarray(priorities, float),
                                                         (len(PARTS),))

    def remove_action(self, who: int, motion: int) -> bool:
        slot = self._slot(who, motion)
        if slot is not None:
            self.extra_motion[slot, who] = -1
        return slot is not None

    def _slot(self, who: int, motion: int) -> int | None:
        hit = np.flatnonzero(self.extra_motion[:, who] == motion)
        return int(hit[0]) if len(hit) else None

    def change_gait(self, who: int, motion: int, t: float, entry_frame: int,
                    switch_in_s: float, blend_s: float) -> None:
        """Start motion ``motion`` for character ``who``: ``switch_in_s`` from ``t`` (when the
        old gait reaches its break or exit state) the new motion is at ``entry_frame`` (its
        entry state) and takes over the posture over ``blend_s``; the support states are the
        old gait's before the switch and the new gait's after it."""
        fps = self.bank.fps[motion]
        self.next_motion[who] = motion
        self.next_phase[who] = entry_frame - switch_in_s * fps * self.rate[who]
        self.blend_from[who] = t + switch_in_s
        self.blend_to[who] = t + switch_in_s + max(blend_s, 1e-6)

    # ---- the step

    def _frames(self, motion: np.ndarray, phase: np.ndarray):
        """Where ``phase`` (frames) falls in ``motion``: the two frames around it in the bank,
        the weight of the second, and the cycles done (and a fraction at the seam)."""
        b = self.bank
        n = b.length[motion]
        ph = np.maximum(phase, 0.0)
        cycles = np.floor(ph / n)
        f = ph - cycles * n
        i0 = np.floor(f).astype(np.int64)
        w = f - i0
        # Between a cycle's last frame and the next cycle's first, the root has moved on by
        # one displacement: interpolating to the stored first frame would pull it back.
        cycles = cycles + np.where(i0 + 1 >= n, w, 0.0)
        return b.start[motion] + i0, b.start[motion] + (i0 + 1) % n, w, cycles

    def _root(self, motion: np.ndarray, phase: np.ndarray) -> np.ndarray:
        """The normalized root of ``motion`` at ``phase``, per character (cycles added)."""
        g0, g1, w, cycles = self._frames(motion, phase)
        root = self.bank.root
        return root[:, g0] * (1 - w) + root[:, g1] * w + cycles * self.bank.displacement[:, motion]

    def _sample(self, motion: np.ndarray, phase: np.ndarray):
        """Normalized channels of ``motion`` at ``phase`` (frames), per character."""
        b = self.bank
        g0, g1, w, cycles = self._frames(motion, phase)

        def lerp(a):
            return a[..., g0] * (1 - w) + a[..., g1] * w

        root = lerp(b.root) + cycles * b.displacement[:, motion]
        return root, lerp(b.body), {k: lerp(b.legs[k]) for k in _LEG_CHANNELS}, \
            b.support[:, g0]

    def _blend_actions(self, dt, velocity, height, body, legs, stance):
        """The locomotion and the concurrent actions blended part by part with Φ weights:
        the root part weighs the trajectory, height and trunk, each leg part its leg's channels;
        a leg's support comes from the action that weighs most on it."""
        b = self.bank
        active = np.concatenate([np.ones((1, self.extra_motion.shape[1]), bool),
                                 self.extra_motion >= 0])  # (K + 1, C)
        pri = np.concatenate([self.priority[None], self.extra_priority])  # (K + 1, parts, C)
        w = blend_weights(pri, np.broadcast_to(active[:, None], pri.shape))
        samples = []
        for k in range(self.extra_motion.shape[0]):
            on = self.extra_motion[k] >= 0
            if not on.any():
                samples.append(None)
                continue
            m = np.where(on, self.extra_motion[k], 0)
            before = self._root(m, self.extra_phase[k])
            self.extra_phase[k] = np.where(on, self.extra_phase[k] + dt * b.fps[m] * self.rate,
                                           self.extra_phase[k])
            root_k, body_k, legs_k, stance_k = self._sample(m, self.extra_phase[k])
            samples.append((root_k - before, root_k[1] - b.ground[m], body_k, legs_k, stance_k))
        wr = w[0, 0]
        velocity, height, body = velocity * wr, height * wr, body * wr
        legs = {c: legs[c] * w[0, 1:] for c in _LEG_CHANNELS}
        best, strongest = w[0, 1:].copy(), stance.copy()
        for k, smp in enumerate(samples, start=1):
            if smp is None:
                continue
            vel_k, h_k, body_k, legs_k, st_k = smp
            velocity = velocity + vel_k * w[k, 0]
            height = height + h_k * w[k, 0]
            body = body + body_k * w[k, 0]
            for c in _LEG_CHANNELS:
                legs[c] = legs[c] + legs_k[c] * w[k, 1:]
            more = w[k, 1:] > best
            strongest = np.where(more, st_k, strongest)
            best = np.maximum(best, w[k, 1:])
        return velocity, height, body, legs, strongest

    def step(self, t: float) -> CrowdPose:
        """All characters at scenario time ``t`` (steps must come in increasing time)."""
        dt = 0.0 if self.t is None else t - self.t
        self.t = t
        velocity, height, body, legs, stance = self._posture(t, dt)
        root, body, shoulder = self._place(velocity, height, body)
        return self._legs(root, body, shoulder, legs, stance)

    def _posture(self, t: float, dt: float):
        """The normalized posture: the locomotion, a gait change's incoming motion and the
        concurrent actions, advanced by ``dt`` and blended."""
        b = self.bank
        before = self._root(self.motion, self.phase)
        self.phase = self.phase + dt * b.fps[self.motion] * self.rate
        root_a, body, legs, stance = self._sample(self.motion, self.phase)
        velocity = root_a - before  # the normalized root's motion over this step
        height = root_a[1] - b.ground[self.motion]
        blending = np.isfinite(self.blend_from) & (t >= self.blend_from)
        if blending.any():
            nm_ = np.where(blending, self.next_motion, self.motion)
            before_b = self._root(nm_, self.next_phase)
            self.next_phase = np.where(blending, self.next_phase + dt * b.fps[nm_] * self.rate,
                                       self.next_phase)
            root_b, body_b, legs_b, stance_b = self._sample(nm_, self.next_phase)
            with np.errstate(invalid="ignore"):  # inf - inf where no change is pending
                span = np.where(blending, self.blend_to - self.blend_from, 1.0)
            w = np.clip((t - np.where(blending, self.blend_from, t)) / span, 0.0, 1.0)
            w = np.where(blending, w * w * (3 - 2 * w), 0.0)  # smoothstep
            velocity = velocity * (1 - w) + (root_b - before_b) * w
            height = height * (1 - w) + (root_b[1] - b.ground[nm_]) * w
            body = body * (1 - w) + body_b * w
            for k in _LEG_CHANNELS:
                legs[k] = legs[k] * (1 - w) + legs_b[k] * w
            stance = np.where(blending, stance_b, stance)
            done = blending & (t >= self.blend_to)
            if done.any():  # the new motion is now the only one
                self.motion = np.where(done, self.next_motion, self.motion)
                self.phase = np.where(done, self.next_phase, self.phase)
                self.next_motion = np.where(done, -1, self.next_motion)
                self.blend_from = np.where(done, np.inf, self.blend_from)
                self.blend_to = np.where(done, np.inf, self.blend_to)
        pending = (self.next_motion >= 0) & ~blending
        self.next_phase = np.where(pending, self.next_phase + dt * b.fps[np.maximum(
            self.next_motion, 0)] * self.rate, self.next_phase)
        if (self.extra_motion >= 0).any():
            velocity, height, body, legs, stance = self._blend_actions(
                dt, velocity, height, body, legs, stance)
        return velocity, height, body, legs, stance

    def _place(self, velocity, height, body):
        """Root, body frame and girdles in the world: the root integrated from the velocity,
        at the motion's height over the terrain under it; the blended frame made orthonormal."""
        f = unit(body[:, 0])[0]
        up = unit(body[:, 1] - inner(body[:, 1], f) * f)[0]
        body = np.stack([f, up, cross(f, up)], axis=1)
        moved = to_world(self.heading, velocity * self.size)
        moved[1] = 0.0
        self.position = self.position + moved
        root = self.position.copy()
        root[1] = self.terrain(root[0], root[2]) + height * self.size
        body = to_world(self.heading, body)  # (3, 3, C): columns turned by heading
        return root, body, root[:, None] + to_world(body, self.girdles)

    def _stance_foot(self, foot: np.ndarray) -> np.ndarray:
        """The wrist-to-extremity vector (3, 4, C) a planted foot keeps: the motion's, except
        that a plantigrade character lays its metapodial flat and a digitigrade or unguligrade
        one raises it at least RAISED_MIN_LEGLEN leg lengths (the posture rule of retarget)."""
        if not self.pattern.any():
            return foot
        length = np.sqrt(inner(foot, foot))
        flat = np.stack([foot[0], np.zeros_like(foot[1]), foot[2]])
        horizontal = np.sqrt(inner(flat, flat))
        direction = flat / np.where(horizontal > 0, horizontal, 1.0)
        least = np.minimum(RAISED_MIN_LEGLEN * (self.upper + self.distal), 0.95 * length)
        rise = np.maximum(-foot[1], least)  # the wrist above the tip
        reach = np.sqrt(np.maximum(length * length - rise * rise, 0.0))
        raised = np.stack([direction[0] * reach, -rise, direction[2] * reach])
        laid = direction * length
        pattern = self.pattern[None]
        return np.where(pattern == 1, laid, np.where(pattern >= 2, raised, foot))

    def _legs(self, root, body, shoulder, legs, stance) -> CrowdPose:
        """The legs by the MKM-quad formula, then on the ground: footprints, girdle lowering,
        swing feet above the terrain, the elbow and phalanx joints in their half-planes."""
        def world(v):
            return to_world(body, v)

        s = np.minimum(legs["leg_scalars"], 1.0)
        rigid = self.lengths[3] == 0.0
        s[1] = np.where(rigid, 1.0, s[1])
        leg_dir, plane_leg = unit(world(legs["leg_direction"]))[0], world(legs["plane_leg"])
        wrist, ext, _ = wrist_from_scalars(shoulder, leg_dir, plane_leg, self.upper,
                                           self.distal, s)
        foot = self._stance_foot(ext - wrist)  # the distal part's shape while planted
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
        if np.any(drop > 0):
            # The body stays rigid: the hind girdle (and the root) come down by translating
            # the body, the fore girdle by pitching it about the hind girdle.
            hind = 0.5 * (shoulder[:, 2] + shoulder[:, 3]) - up[:, 0] * drop[1]
            fore = 0.5 * (shoulder[:, 0] + shoulder[:, 1])
            trunk = np.sqrt(inner(fore - hind, fore - hind))
            extra = drop[0] - drop[1]  # how much more the fore girdle must come down
            angle = -np.arcsin(np.clip(extra / np.maximum(trunk, 1e-12), -0.5, 0.5))
            axis = body[:, 2]  # the body's right axis: a positive turn lifts the nose
            root = root - up[:, 0] * drop[1]
            root = hind + _turn(root - hind, axis, angle)
            body = np.stack([_turn(body[:, i], axis, angle) for i in range(3)], axis=1)
            moved = root[:, None] + to_world(body, self.girdles) - shoulder
            shoulder = shoulder + moved
            swing = ~stance  # a swinging leg comes down with its girdle
            wrist = np.where(swing, wrist + moved, wrist)
            ext = np.where(swing, ext + moved, ext)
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
        return CrowdPose(root, body, shoulder, elbow, wrist, phalanx, ext, stance,
                         (clamped | c1) & stance)
