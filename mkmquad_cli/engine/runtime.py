"""The runtime step: a crowd's postures at time t, vectorized over characters (docs/engine.md).

As in ozz-animation, the offline side prepares compact arrays (`MotionBank.of`, `Crowd.of`);
`Crowd.step(t)` only gathers, scales and adapts, over arrays of every character at once
(component-major: vectors (3, ...), legs (…, 4, C)), with no file access and no allocation
(every array of a step belongs to the crowd's `Workspace`, reused from step to step; the result
is overwritten by the next step). Per character:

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

from ..core.limbs import LIMBS
from ..core.normalized import NormalizedMotion
from ..core.workspace import Workspace, apply, broadcast, count, scratch
from ..encode.joint_rotations import to_world
from ..encode.leg_geometry import components, cross, inner, two_sphere, unit, wrist_from_scalars
from .contacts import FootContacts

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


def phi(p1: np.ndarray, p2: np.ndarray, delta_p: float = DELTA_P, epsilon: float = EPSILON,
        ws: Workspace | None = None) -> np.ndarray:
    """MKM's Φ(P¹, P²): 1 if P¹ ≥ P², 0 if P¹ < P² − ΔP, else exp(ln ε · ((P² − P¹)/ΔP)²)
    (equal priorities weigh alike)."""
    ws = scratch(ws)
    shape = broadcast(np.shape(p1), np.shape(p2))
    gap = np.subtract(p2, p1, out=ws("gap", shape))
    out = np.divide(gap, delta_p, out=ws("phi", shape))
    np.multiply(out, out, out=out)
    out *= np.log(epsilon)
    np.exp(out, out=out)
    mask = ws("mask", shape, bool)
    np.copyto(out, 0.0, where=np.greater(gap, delta_p, out=mask))
    np.copyto(out, 1.0, where=np.less_equal(gap, 0, out=mask))
    return out if shape else out[()]


def blend_weights(priorities: np.ndarray, active: np.ndarray, ws: Workspace | None = None
                  ) -> np.ndarray:
    """Normalized weights (actions, ...) of active actions from their priorities (actions,
    ...): each action's weight is the product of Φ against every other active action, so an
    action is weighed down by those above it and ignored when far below; the weights of a part
    sum to 1."""
    ws = scratch(ws)
    priorities, active = np.asarray(priorities, float), np.asarray(active, bool)
    k = len(priorities)
    shape = broadcast(priorities.shape, active.shape)
    w = ws("w", shape)
    np.copyto(w, active)  # 1 active, 0 not
    inactive = apply(np.not_equal, active, True, ws("inactive", shape, bool))
    for j in range(k):
        for q in range(k):
            if q != j:
                f = phi(priorities[j], priorities[q], ws=ws.sub("phi"))
                np.copyto(f, 1.0, where=inactive[q])
                w[j] *= f
    total = np.sum(w, axis=0, out=ws("total", shape[1:]))
    positive = np.greater(total, 0, out=ws("positive", shape[1:], bool))
    np.copyto(total, 1.0, where=np.logical_not(positive, out=positive))
    return apply(np.divide, w, total, w)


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
    to_touchdown: np.ndarray | None = None  # (4, N) frames from each frame to the next stance

    def __post_init__(self):
        if self.to_touchdown is None:
            self.to_touchdown = np.zeros(self.support.shape)
            for s0, n in zip(self.start, self.length, strict=True):
                self.to_touchdown[:, s0:s0 + n] = frames_to_touchdown(self.support[:, s0:s0 + n])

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


def frames_to_touchdown(support: np.ndarray) -> np.ndarray:
    """Per leg and frame of a cyclic support (4, n), the frames until the leg is next down
    (0 where it is down; a leg never down: n)."""
    n = support.shape[1]
    out = np.full(support.shape, float(n))
    for j in range(4):
        down = np.flatnonzero(support[j])
        if len(down):
            nxt = np.concatenate([down, down + n])
            k = np.searchsorted(nxt, np.arange(n))
            out[j] = nxt[k] - np.arange(n)
    return out


def _turn(v: np.ndarray, axis: np.ndarray, cos: np.ndarray, sin: np.ndarray,
          ws: Workspace) -> np.ndarray:
    """Vectors ``v`` (3, C) turned in place about unit ``axis`` (3, C) by the angles whose
    cosines and sines are given (C,): Rodrigues' formula v·c + (k × v)·s + k (k·v)(1 − c),
    written out because scipy's `Rotation` builds new objects and arrays at every call, and
    the engine's step allocates nothing."""
    c = v.shape[1]
    along = inner(axis, v, ws=ws.sub("along"))
    along *= np.subtract(1.0, cos, out=ws("1-cos", (c,)))
    side = cross(axis, v, out=ws("side", (3, c)), ws=ws)
    apply(np.multiply, side, sin, side)
    apply(np.multiply, v, cos, v)
    v += side
    v += apply(np.multiply, axis, along, side)
    return v


@dataclass
class CrowdPose:
    """One step's result (component-major). Its arrays are the crowd's own: the next step
    overwrites them; `copy` what must be kept."""

    root: np.ndarray  # (3, C)
    body: np.ndarray  # (3, 3, C) body frames (columns forward, up, right)
    shoulder: np.ndarray  # (3, 4, C) shoulders/hips
    elbow: np.ndarray
    wrist: np.ndarray
    phalanx: np.ndarray  # (phalanx joint; the extremity where a leg has none)
    extremity: np.ndarray
    stance: np.ndarray  # (4, C)
    clamped: np.ndarray  # (4, C) legs that could not reach

    def copy(self) -> CrowdPose:
        return CrowdPose(**{k: v.copy() for k, v in self.__dict__.items()})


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
        # contiguous: the step's operations on strided arrays would take numpy buffers
        self.lengths = np.ascontiguousarray(lengths, float)  # (4 segments, 4 legs, C)
        self.girdles = np.ascontiguousarray(girdles, float)  # (3, 4, C), body frame, char. units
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
        # Constants of the step, and the arrays it works in (reused: a step allocates nothing).
        self._rigid = l4[3] == 0.0  # legs without a phalanx segment
        self._reach2 = self.upper * self.upper
        self._reach_max = self.upper * (1 + 1e-9)
        self._raised_min = RAISED_MIN_LEGLEN * (self.upper + self.distal)
        self._length_f = bank.length.astype(float)
        self._ws = Workspace()
        self.contacts = FootContacts(c, self.upper + self.distal)
        self._dt = 0.0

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

    @property
    def workspace_bytes(self) -> int:
        """Memory of the arrays the step works in (allocated by the first steps, then reused)."""
        return self._ws.nbytes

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
    #
    # Every array of a step lives in the crowd's workspace (`self._ws`, one named array per
    # intermediate, allocated by the first step): ufuncs write into it with ``out=``, gathers
    # are `np.take(..., out=)`, choices are `np.copyto(..., where=)`. The arithmetic is the one
    # of the plain expressions in the comments, in the same order.

    def _frames(self, ws: Workspace, motion: np.ndarray, phase: np.ndarray):
        """Where ``phase`` (frames) falls in ``motion``: the two frames around it in the bank,
        the weight of the second, and the cycles done (and a fraction at the seam)."""
        b = self.bank
        c = len(phase)
        n = np.take(self._length_f, motion, out=ws("n", (c,)), mode="clip")
        ph = np.maximum(phase, 0.0, out=ws("ph", (c,)))
        cycles = np.floor(np.divide(ph, n, out=ws("cycles", (c,))), out=ws("cycles", (c,)))
        f = np.subtract(ph, np.multiply(cycles, n, out=ws("f", (c,))), out=ws("f", (c,)))
        i0 = np.floor(f, out=ws("i0", (c,)))
        w = np.subtract(f, i0, out=ws("w", (c,)))
        # Between a cycle's last frame and the next cycle's first, the root has moved on by
        # one displacement: interpolating to the stored first frame would pull it back.
        nxt = np.add(i0, 1.0, out=ws("next", (c,)))
        seam = np.greater_equal(nxt, n, out=ws("seam", (c,), bool))
        on_seam = ws("on_seam", (c,))
        on_seam.fill(0.0)
        np.copyto(on_seam, w, where=seam)
        cycles += on_seam  # cycles + where(seam, w, 0)
        np.remainder(nxt, n, out=nxt)
        start = np.take(b.start, motion, out=ws("start", (c,), np.int64), mode="clip")
        g0, g1 = ws("g0", (c,), np.int64), ws("g1", (c,), np.int64)
        np.copyto(g0, i0, casting="unsafe")  # integral floats: exact
        np.copyto(g1, nxt, casting="unsafe")
        g0 += start
        g1 += start
        return g0, g1, w, cycles

    @staticmethod
    def _lerp(ws: Workspace, name: str, a: np.ndarray, g0, g1, w, one_minus_w) -> np.ndarray:
        """``a[..., g0] * (1 - w) + a[..., g1] * w`` for bank arrays (..., N)."""
        shape = a.shape[:-1] + (len(w),)
        out = np.take(a, g0, axis=-1, out=ws(name, shape), mode="clip")
        apply(np.multiply, out, one_minus_w, out)
        second = np.take(a, g1, axis=-1, out=ws(name + ".1", shape), mode="clip")
        out += apply(np.multiply, second, w, second)
        return out

    def _root(self, ws: Workspace, motion: np.ndarray, phase: np.ndarray) -> np.ndarray:
        """The normalized root of ``motion`` at ``phase``, per character (cycles added)."""
        return self._root_and_frames(ws, motion, phase)[0]

    def _root_and_frames(self, ws: Workspace, motion: np.ndarray, phase: np.ndarray):
        g0, g1, w, cycles = self._frames(ws, motion, phase)
        c = len(w)
        one_minus_w = np.subtract(1.0, w, out=ws("1-w", (c,)))
        root = self._lerp(ws, "root", self.bank.root, g0, g1, w, one_minus_w)
        disp = np.take(self.bank.displacement, motion, axis=1, out=ws("disp", (3, c)),
                       mode="clip")
        root += apply(np.multiply, cycles, disp, disp)
        return root, (g0, g1, w, one_minus_w)

    def _sample(self, ws: Workspace, motion: np.ndarray, phase: np.ndarray):
        """Normalized channels of ``motion`` at ``phase`` (frames), per character: root, body
        frame, leg channels, support."""
        b = self.bank
        root, frames = self._root_and_frames(ws, motion, phase)
        body = self._lerp(ws, "body", b.body, *frames)
        legs = {k: self._lerp(ws, k, b.legs[k], *frames) for k in _LEG_CHANNELS}
        support = np.take(b.support, frames[0], axis=1, out=ws("support", (4, len(phase)), bool),
                          mode="clip")
        legs["to_touchdown"] = np.take(b.to_touchdown, frames[0], axis=1,
                                       out=ws("to_touchdown", (4, len(phase))), mode="clip")
        return root, body, legs, support

    def _advance(self, ws: Workspace, phase: np.ndarray, motion: np.ndarray, dt: float,
                 where: np.ndarray | None = None) -> None:
        """``phase += dt · fps[motion] · rate`` in place (only ``where`` given)."""
        step = np.take(self.bank.fps, motion, out=ws("advance", phase.shape), mode="clip")
        step *= dt
        step *= self.rate
        if where is None:
            phase += step
        else:
            np.copyto(phase, np.add(phase, step, out=step), where=where)

    def step(self, t: float) -> CrowdPose:
        """All characters at scenario time ``t`` (steps must come in increasing time). The
        result's arrays are overwritten by the next step."""
        dt = 0.0 if self.t is None else t - self.t
        self.t, self._dt = t, dt
        velocity, height, body, legs, stance = self._posture(t, dt)
        root, body, shoulder = self._place(velocity, height, body)
        return self._legs(root, body, shoulder, legs, stance)

    def _posture(self, t: float, dt: float):
        """The normalized posture: the locomotion, a gait change's incoming motion and the
        concurrent actions, advanced by ``dt`` and blended."""
        b = self.bank
        ws = self._ws.sub("posture")
        c = len(self.phase)
        before = self._root(ws.sub("before"), self.motion, self.phase)
        self._advance(ws, self.phase, self.motion, dt)
        root_a, body, legs, stance = self._sample(ws.sub("a"), self.motion, self.phase)
        velocity = np.subtract(root_a, before, out=ws("velocity", (3, c)))  # this step's motion
        height = np.take(b.ground, self.motion, out=ws("height", (c,)), mode="clip")
        np.subtract(root_a[1], height, out=height)
        blending = np.isfinite(self.blend_from, out=ws("blending", (c,), bool))
        blending &= np.greater_equal(t, self.blend_from, out=ws("flag", (c,), bool))
        if count(blending):
            self._blend_gait_change(ws.sub("change"), t, dt, blending, velocity, height, body,
                                    legs, stance)
        pending = np.greater_equal(self.next_motion, 0, out=ws("pending", (c,), bool))
        pending &= np.logical_not(blending, out=ws("flag", (c,), bool))
        incoming = np.maximum(self.next_motion, 0, out=ws("incoming", (c,), np.int64))
        self._advance(ws.sub("next"), self.next_phase, incoming, dt, where=pending)
        on = np.greater_equal(self.extra_motion, 0, out=ws("extra_on", self.extra_motion.shape,
                                                             bool))
        if count(on):
            stance = self._blend_actions(ws.sub("actions"), dt, on, velocity, height, body,
                                         legs, stance)
        return velocity, height, body, legs, stance

    def _blend_gait_change(self, ws, t, dt, blending, velocity, height, body, legs, stance):
        """During a gait change, the incoming motion takes over the posture (in place) with a
        smoothstep weight; its supports take over at once."""
        b = self.bank
        c = len(blending)
        incoming = ws("motion", (c,), np.int64)  # where(blending, next_motion, motion)
        incoming[...] = self.motion
        np.copyto(incoming, self.next_motion, where=blending)
        before_b = self._root(ws.sub("before"), incoming, self.next_phase)
        self._advance(ws, self.next_phase, incoming, dt, where=blending)
        root_b, body_b, legs_b, stance_b = self._sample(ws.sub("b"), incoming, self.next_phase)
        idle = np.logical_not(blending, out=ws("idle", (c,), bool))
        span = ws("span", (c,))
        with np.errstate(invalid="ignore"):  # inf - inf where no change is pending
            np.subtract(self.blend_to, self.blend_from, out=span)
        np.copyto(span, 1.0, where=idle)
        # w = clip((t - where(blending, blend_from, t)) / span, 0, 1), then smoothstep
        w = ws("weight", (c,))
        w.fill(t)
        np.copyto(w, self.blend_from, where=blending)
        np.subtract(t, w, out=w)
        w /= span
        np.clip(w, 0.0, 1.0, out=w)
        rise = np.multiply(w, 2.0, out=ws("rise", (c,)))
        np.subtract(3.0, rise, out=rise)
        smooth = np.multiply(w, w, out=ws("smooth", (c,)))
        smooth *= rise
        np.copyto(w, smooth)
        np.copyto(w, 0.0, where=idle)
        keep = np.subtract(1.0, w, out=ws("keep", (c,)))
        apply(np.multiply, velocity, keep, velocity)  # velocity (1 - w) + (root_b - before_b) w
        velocity += apply(np.multiply, np.subtract(root_b, before_b, out=before_b), w, before_b)
        height *= keep
        h_b = np.take(b.ground, incoming, out=ws("height", (c,)), mode="clip")
        np.subtract(root_b[1], h_b, out=h_b)
        height += np.multiply(h_b, w, out=h_b)
        apply(np.multiply, body, keep, body)
        body += apply(np.multiply, body_b, w, body_b)
        for k in _LEG_CHANNELS:
            apply(np.multiply, legs[k], keep, legs[k])
            legs[k] += apply(np.multiply, legs_b[k], w, legs_b[k])
        np.copyto(stance, stance_b, where=blending)
        np.copyto(legs["to_touchdown"], legs_b["to_touchdown"], where=blending)
        done = np.greater_equal(t, self.blend_to, out=ws("done", (c,), bool))
        done &= blending
        if count(done):  # the new motion is now the only one
            np.copyto(self.motion, self.next_motion, where=done)
            np.copyto(self.phase, self.next_phase, where=done)
            np.copyto(self.next_motion, -1, where=done)
            np.copyto(self.blend_from, np.inf, where=done)
            np.copyto(self.blend_to, np.inf, where=done)

    def _blend_actions(self, ws, dt, on, velocity, height, body, legs, stance):
        """The locomotion and the concurrent actions blended part by part with Φ weights (in
        place): the root part weighs the trajectory, height and trunk, each leg part its leg's
        channels; a leg's support comes from the action that weighs most on it (returned)."""
        b = self.bank
        k_max, c = self.extra_motion.shape
        active = ws("active", (k_max + 1, c), bool)
        active[0] = True
        active[1:] = on
        pri = ws("priorities", (k_max + 1, len(PARTS), c))
        pri[0] = self.priority
        pri[1:] = self.extra_priority
        w = blend_weights(pri, np.broadcast_to(active[:, None], pri.shape), ws.sub("weights"))
        wr = w[0, 0]
        apply(np.multiply, velocity, wr, velocity)
        height *= wr
        apply(np.multiply, body, wr, body)
        for ch in _LEG_CHANNELS:
            apply(np.multiply, legs[ch], w[0, 1:], legs[ch])
        best = ws("best", (4, c))
        best[...] = w[0, 1:]
        more = ws("more", (4, c), bool)
        for k in range(k_max):
            if not count(on[k]):
                continue
            sw = ws.sub(f"action{k}")
            m = sw("motion", (c,), np.int64)  # where(on, extra_motion, 0)
            m.fill(0)
            np.copyto(m, self.extra_motion[k], where=on[k])
            before = self._root(sw.sub("before"), m, self.extra_phase[k])
            self._advance(sw, self.extra_phase[k], m, dt, where=on[k])
            root_k, body_k, legs_k, stance_k = self._sample(sw.sub("sample"), m,
                                                            self.extra_phase[k])
            wk = w[k + 1]
            velocity += apply(np.multiply, np.subtract(root_k, before, out=before), wk[0], before)
            h_k = np.take(b.ground, m, out=sw("height", (c,)), mode="clip")
            np.subtract(root_k[1], h_k, out=h_k)
            height += np.multiply(h_k, wk[0], out=h_k)
            body += apply(np.multiply, body_k, wk[0], body_k)
            for ch in _LEG_CHANNELS:
                legs[ch] += apply(np.multiply, legs_k[ch], wk[1:], legs_k[ch])
            apply(np.greater, wk[1:], best, more)
            np.copyto(stance, stance_k, where=more)
            np.copyto(legs["to_touchdown"], legs_k["to_touchdown"], where=more)
            apply(np.maximum, best, wk[1:], best)
        return stance

    def _place(self, velocity, height, body):
        """Root, body frame and girdles in the world: the root integrated from the velocity,
        at the motion's height over the terrain under it; the blended frame made orthonormal."""
        ws = self._ws.sub("place")
        c = velocity.shape[1]
        f = unit(body[:, 0], ws.sub("forward"))[0]
        # up = unit(body[:, 1] - inner(body[:, 1], f) * f)
        up = apply(np.multiply, inner(body[:, 1], f, ws=ws.sub("along")), f, ws("up", (3, c)))
        apply(np.subtract, body[:, 1], up, up)
        up = unit(up, ws.sub("up"))[0]
        frame = ws("frame", (3, 3, c))
        frame[:, 0] = f
        frame[:, 1] = up
        cross(f, up, out=frame[:, 2], ws=ws)
        moved = to_world(self.heading, apply(np.multiply, velocity, self.size, ws("scaled", (3, c))),
                         out=ws("moved", (3, c)), ws=ws)
        moved[1] = 0.0
        self.position += moved
        root = ws("root", (3, c))
        root[...] = self.position
        ground = self.terrain(root[0], root[2], ws=ws.sub("terrain"))
        np.add(ground, np.multiply(height, self.size, out=ws("lift", (c,))), out=root[1])
        body = to_world(self.heading, frame, out=ws("body", (3, 3, c)), ws=ws)
        girdles = to_world(body, self.girdles, out=ws("girdles", (3, 4, c)), ws=ws)
        apply(np.add, girdles, root[:, None], girdles)
        return root, body, girdles

    def _stance_foot(self, foot: np.ndarray) -> np.ndarray:
        """The wrist-to-extremity vector (3, 4, C) a planted foot keeps: the motion's, except
        that a plantigrade character lays its metapodial flat and a digitigrade or unguligrade
        one raises it at least RAISED_MIN_LEGLEN leg lengths (the posture rule of retarget)."""
        if not count(self.pattern):
            return foot
        ws = self._ws.sub("foot")
        shape = foot.shape[1:]
        length = np.sqrt(inner(foot, foot, ws=ws.sub("length")), out=ws("length", shape))
        flat = ws("flat", foot.shape)
        flat[...] = foot
        flat[1] = 0.0
        horizontal = np.sqrt(inner(flat, flat, ws=ws.sub("horizontal")),
                             out=ws("horizontal", shape))
        # direction = flat / where(horizontal > 0, horizontal, 1)
        upright = np.greater(horizontal, 0.0, out=ws("upright", shape, bool))
        np.logical_not(upright, out=upright)  # no horizontal extent
        np.copyto(horizontal, 1.0, where=upright)
        direction = apply(np.divide, flat, horizontal, flat)
        least = np.minimum(self._raised_min, np.multiply(length, 0.95, out=ws("least", shape)),
                           out=ws("least", shape))
        rise = np.maximum(np.negative(foot[1], out=ws("rise", shape)), least,
                          out=ws("rise", shape))  # the wrist above the tip
        # reach = sqrt(max(length² − rise², 0))
        reach = np.multiply(length, length, out=ws("reach", shape))
        reach -= np.multiply(rise, rise, out=least)
        np.sqrt(np.maximum(reach, 0.0, out=reach), out=reach)
        out = ws("stance_foot", foot.shape)
        out[...] = foot
        raised = np.greater_equal(self.pattern, 2, out=ws("raised", self.pattern.shape, bool))
        np.copyto(out[0], np.multiply(direction[0], reach, out=ws("row", shape)), where=raised)
        np.copyto(out[1], np.negative(rise, out=rise), where=raised)
        np.copyto(out[2], np.multiply(direction[2], reach, out=ws("row", shape)), where=raised)
        laid = np.equal(self.pattern, 1, out=raised)
        np.copyto(out, apply(np.multiply, direction, length, direction), where=laid)
        return out

    def _legs(self, root, body, shoulder, legs, stance) -> CrowdPose:
        """The legs by the MKM-quad formula, then on the ground: footprints, girdle lowering,
        swing feet above the terrain, the elbow and phalanx joints in their half-planes."""
        ws = self._ws.sub("legs")
        shape = stance.shape  # (4, C)
        vec = (3,) + shape

        def world(name, v):
            return to_world(body, v, out=ws(name, vec), ws=ws)

        s = np.minimum(legs["leg_scalars"], 1.0, out=ws("scalars", vec))
        np.copyto(s[1], 1.0, where=self._rigid)
        leg_dir = unit(world("leg_direction", legs["leg_direction"]), ws.sub("leg_direction"))[0]
        plane_leg = world("plane_leg", legs["plane_leg"])
        wrist, ext, _ = wrist_from_scalars(shoulder, leg_dir, plane_leg, self.upper, self.distal,
                                           s, ws.sub("leg"))
        foot = self._stance_foot(np.subtract(ext, wrist, out=ws("foot", vec)))
        # Contacts (engine.contacts): planted feet stay on their footprints until the motion
        # lifts them; swings are planned from the footprint to the motion's footfall. The whole
        # distal part follows its tip: wrist += (tip − the motion's tip).
        moved = ws("moved_tip", vec)
        moved[...] = ext
        fps = np.take(self.bank.fps, self.motion, out=ws("fps", (shape[1],)), mode="clip")
        fps *= self.rate
        np.maximum(fps, 1e-9, out=fps)
        swing_s = apply(np.divide, legs["to_touchdown"], fps, ws("swing_s", shape))
        base = self.terrain(root[0], root[2], ws=ws.sub("base"))
        # the posture is changing: a gait change blending (from its switch on) or actions
        changing = np.isfinite(self.blend_from, out=ws("changing", (shape[1],), bool))
        changing &= np.less_equal(self.blend_from, self.t, out=ws("begun", (shape[1],), bool))
        for k in range(EXTRA_ACTIONS):
            changing |= np.greater_equal(self.extra_motion[k], 0, out=ws("acting", (shape[1],),
                                                                         bool))
        planted = self.contacts.update(ws.sub("contacts"), self._dt, ext, stance, swing_s,
                                       self.terrain, base, changing)
        np.subtract(ext, moved, out=moved)
        wrist += moved
        stance = planted
        np.copyto(wrist, np.subtract(ext, foot, out=foot), where=stance)
        self._lower_girdles(ws.sub("girdles"), root, body, shoulder, wrist, ext, stance)
        # Swing feet stay above the terrain: lift = where(stance, 0, -min(ext_y − ground, 0)).
        ground = self.terrain(ext[0], ext[2], ws=ws.sub("terrain"))
        lift = np.subtract(ground, ext[1], out=ground)
        np.maximum(lift, 0.0, out=lift)
        np.copyto(lift, 0.0, where=stance)
        ext[1] += lift
        wrist[1] += lift
        v, d = unit(np.subtract(wrist, shoulder, out=ws("reach", vec)), ws.sub("reach"))
        clamped = np.greater(d, self._reach_max, out=ws("clamped", shape, bool))
        apply(np.multiply, v, self.upper, v)
        np.copyto(wrist, np.add(shoulder, v, out=v), where=clamped)
        elbow, c1 = two_sphere(shoulder, wrist, self.lengths[0], self.lengths[1],
                               world("plane_upper", legs["plane_upper"]), ws.sub("elbow"))
        plane_d = world("plane_distal", legs["plane_distal"])
        given = np.not_equal(plane_d, 0.0, out=ws("given", vec, bool))
        has = np.logical_or(given[0], given[1], out=ws("has", shape, bool))
        has |= given[2]
        np.copyto(plane_d, plane_leg, where=np.logical_not(has, out=has))
        phalanx, _ = two_sphere(wrist, ext, self.lengths[2], self.lengths[3], plane_d,
                                ws.sub("phalanx"))
        np.copyto(phalanx, ext, where=self._rigid)
        clamped |= c1
        clamped &= stance
        return CrowdPose(root, body, shoulder, elbow, wrist, phalanx, ext, stance, clamped)

    def _lower_girdles(self, ws, root, body, shoulder, wrist, ext, stance) -> None:
        """h_bust / h_root (in place): lower each girdle until its stance legs reach their
        wrists. The body stays rigid: the hind girdle (and the root) come down by translating
        the body, the fore girdle by pitching it about the hind girdle; swinging tips stay
        where their swing puts them (engine.contacts)."""
        shape = stance.shape
        c = shape[1]
        v = np.subtract(shoulder, wrist, out=ws("v", (3,) + shape))
        vu = v[1]
        # need = max(where(stance & (horiz² ≤ reach²), vu − √max(reach² − horiz², 0), 0), 0)
        horiz2 = inner(v, v, out=ws("horiz2", shape), ws=ws)
        horiz2 -= np.multiply(vu, vu, out=ws("need", shape))
        np.maximum(horiz2, 0.0, out=horiz2)
        near = np.less_equal(horiz2, self._reach2, out=ws("near", shape, bool))
        near &= stance
        need = np.subtract(self._reach2, horiz2, out=ws("need", shape))
        np.sqrt(np.maximum(need, 0.0, out=need), out=need)
        np.subtract(vu, need, out=need)
        np.copyto(need, 0.0, where=np.logical_not(near, out=near))
        np.maximum(need, 0.0, out=need)
        drop = ws("drop", (2, c))
        np.max(need[:2], axis=0, out=drop[0])  # fore
        np.max(need[2:], axis=0, out=drop[1])  # hind
        if not count(np.greater(drop, 0.0, out=ws("dropping", (2, c), bool))):
            return
        hind = apply(np.add, shoulder[:, 2], shoulder[:, 3], ws("hind", (3, c)))
        hind *= 0.5
        hind[1] -= drop[1]
        fore = apply(np.add, shoulder[:, 0], shoulder[:, 1], ws("fore", (3, c)))
        fore *= 0.5
        trunk = np.subtract(fore, hind, out=fore)
        length = np.sqrt(inner(trunk, trunk, ws=ws.sub("trunk")), out=ws("trunk", (c,)))
        # angle = −arcsin(clip((drop_fore − drop_hind) / max(trunk, 1e-12), −0.5, 0.5))
        sin = np.subtract(drop[0], drop[1], out=ws("sin", (c,)))
        sin /= np.maximum(length, 1e-12, out=length)
        np.clip(sin, -0.5, 0.5, out=sin)
        np.negative(sin, out=sin)
        cos = np.sqrt(np.subtract(1.0, np.multiply(sin, sin, out=ws("cos", (c,))),
                                  out=ws("cos", (c,))), out=ws("cos", (c,)))
        axis = ws("axis", (3, c))
        axis[...] = body[:, 2]  # the body's right axis: a positive turn lifts the nose
        root[1] -= drop[1]
        offset = np.subtract(root, hind, out=ws("offset", (3, c)))
        np.add(hind, _turn(offset, axis, cos, sin, ws.sub("turn")), out=root)
        for i in range(3):
            column = ws("column", (3, c))
            column[...] = body[:, i]
            body[:, i] = _turn(column, axis, cos, sin, ws.sub("turn"))
        moved = to_world(body, self.girdles, out=ws("moved", (3,) + shape), ws=ws)
        apply(np.add, moved, root[:, None], moved)
        shoulder[...] = moved  # swinging tips keep the place their swing plan gives them
