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

import numpy as np

from ..core.limbs import LIMBS
from ..core.workspace import Workspace, count
from . import kernel as _kernel
from .adaptation import NO_NEED, RAISED_MIN_LEGLEN, Adaptation, CrowdPose, _turn
from .bank import _LEG_CHANNELS, MotionBank, frames_to_touchdown
from .blending import DELTA_P, EPSILON, PARTS, Blending, blend_weights, phi
from .contacts import FootContacts
from .ground import GROUND_WINDOW, Ground, widths
from .pose import JointRotations
from .sampling import Sampling
from .stance import stance_levels

__all__ = ["DELTA_P", "EPSILON", "EXTRA_ACTIONS", "PARTS", "RAISED_MIN_LEGLEN", "Crowd", "CrowdPose",
           "MotionBank", "blend_weights", "frames_to_touchdown", "phi", "_LEG_CHANNELS", "_turn"]

#: Concurrent actions a character can hold besides its locomotion.
EXTRA_ACTIONS = 3


class Crowd(Sampling, Blending, Adaptation, Ground):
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
        self.motion = np.zeros(c, np.int64) if motion is None else np.array(motion, np.int64)
        start = np.zeros(c) if start_s is None else np.asarray(start_s, float)
        self.phase = -start * bank.fps[self.motion]  # frames into the motion (< 0: not yet)
        self.rate = np.ones(c)
        self.next_motion = np.full(c, -1)
        self.next_phase = np.zeros(c)
        self.next_rate = np.ones(c)  # the incoming motion's (`change_gait`)
        #: Per leg, how many frames ahead of the motion's phase its channels are sampled
        #: (0: with the trunk; `engine.drive` stretches and shortens stances with it), for
        #: the motion and for a gait change's incoming motion.
        self.lead = np.zeros((4, c))
        self.next_lead = np.zeros((4, c))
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
        # the blend weights depend on these only: recomputed by the first step after a change
        # (`set_priority`, `add_action`, `remove_action`; write them through these methods)
        self._weights_stale = True
        l4 = self.lengths
        self.upper, self.distal = l4[0] + l4[1], l4[2] + l4[3]
        # Constants of the step, and the arrays it works in (reused: a step allocates nothing).
        self._rigid = l4[3] == 0.0  # legs without a phalanx segment
        self._reach2 = self.upper * self.upper
        self._reach_max = self.upper * (1 + 1e-9)
        self._raised_min = RAISED_MIN_LEGLEN * (self.upper + self.distal)
        self._length_f = bank.length.astype(float)
        self._ws = Workspace()
        #: Per motion and character, the girdle levels and the feet's stance heights that put
        #: the retargeted motion's stance feet on the ground (`engine.stance`, (M, 6, C)).
        self.stance_table = np.ascontiguousarray(stance_levels(bank, self.lengths, self.girdles,
                                                               self.size))
        self._index = np.arange(c)
        self.contacts = FootContacts(c, self.upper + self.distal)
        self._dt = 0.0
        self._drop = np.zeros((2, c))  # the girdles' drop (fore, hind) and its rate
        self._drop_v = np.zeros((2, c))
        self._raw_need = np.full((4, c), NO_NEED)  # each leg's signed need, last step
        self._ground = np.zeros((2, 4, c))  # the ground each girdle meets, and its slope
        self._ground_v = np.zeros((2, 4, c))  # along the heading, followed (`engine.ground`)
        self._heading = np.zeros((2, c))  # the body's heading on the ground plane (x, z)
        self._window = GROUND_WINDOW * (self.upper + self.distal)
        self._width = widths(self.girdles)
        #: The compiled stages (`engine.kernel`), or None: the numpy stages, the reference.
        #: Set it to None to step this crowd with numpy (the agreement tests do).
        self.kernel = _kernel.load()
        self._terrain_spec = _kernel.terrain_spec(terrain)
        if self._terrain_spec is None:  # a terrain the kernel does not know
            self.kernel = None
        self._posture_kernel = None  # the posture stage's packed bank and outputs (first use)
        #: Speed and heading control (`engine.drive.Drive`), or None: every character plays
        #: its motion at its rate.
        self.drive = None
        #: The local joint rotations stage (engine.pose), for a crowd made of skeletons (`of`).
        self.joint_rotations: JointRotations | None = None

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
        crowd = cls(bank, lengths.transpose(2, 1, 0), np.array(girdles).transpose(2, 1, 0),
                    np.array(sizes), terrain, **kw)
        crowd.joint_rotations = JointRotations.of(targets)
        return crowd

    @property
    def workspace_bytes(self) -> int:
        """Memory of the arrays the step works in (allocated by the first steps, then reused)."""
        return self._ws.nbytes

    # ---- commands (between steps)

    def set_rate(self, who, rate: float) -> None:
        """Playback rate of the characters ``who`` (1 = the motion's own timing, 0 = stand),
        and of a gait change's incoming motion."""
        self.rate[who] = max(float(rate), 0.0)
        self.next_rate[who] = self.rate[who]

    def set_priority(self, who: int, priorities, motion: int | None = None) -> None:
        """Priorities (one per part of PARTS, or one for all) of character ``who``'s locomotion,
        or of its concurrent action playing ``motion``."""
        p = np.broadcast_to(np.asarray(priorities, float), (len(PARTS),))
        slot = self._slot(who, motion) if motion is not None else None
        self._weights_stale = True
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
        self._weights_stale = True
        self.extra_motion[k, who] = motion
        self.extra_phase[k, who] = 0.0
        self.extra_priority[k, :, who] = np.broadcast_to(np.asarray(priorities, float),
                                                         (len(PARTS),))

    def remove_action(self, who: int, motion: int) -> bool:
        slot = self._slot(who, motion)
        if slot is not None:
            self._weights_stale = True
            self.extra_motion[slot, who] = -1
        return slot is not None

    def _slot(self, who: int, motion: int) -> int | None:
        hit = np.flatnonzero(self.extra_motion[:, who] == motion)
        return int(hit[0]) if len(hit) else None

    def change_gait(self, who: int, motion: int, t: float, entry_frame: int,
                    switch_in_s: float, blend_s: float, rate: float | None = None) -> None:
        """Start motion ``motion`` for character ``who``: ``switch_in_s`` from ``t`` (when the
        old gait reaches its break or exit state) the new motion is at ``entry_frame`` (its
        entry state) and takes over the posture over ``blend_s``; the support states are the
        old gait's before the switch and the new gait's after it. The new motion plays at
        ``rate`` (default: the old one's)."""
        fps = self.bank.fps[motion]
        self.next_rate[who] = self.rate[who] if rate is None else max(float(rate), 0.0)
        self.next_motion[who] = motion
        self.next_phase[who] = entry_frame - switch_in_s * fps * self.next_rate[who]
        self.blend_from[who] = t + switch_in_s
        self.blend_to[who] = t + switch_in_s + max(blend_s, 1e-6)

    # ---- the step
    #
    # Every array of a step lives in the crowd's workspace (`self._ws`, one named array per
    # intermediate, allocated by the first step): ufuncs write into it with ``out=``, gathers
    # are `np.take(..., out=)`, choices are `np.copyto(..., where=)`. The arithmetic is the one
    # of the plain expressions in the comments, in the same order.

    def step(self, t: float) -> CrowdPose:
        """All characters at scenario time ``t`` (steps must come in increasing time). The
        result's arrays are overwritten by the next step."""
        dt = 0.0 if self.t is None else t - self.t
        self.t, self._dt = t, dt
        drive = self.drive
        if drive is not None:  # speeds, headings, gaits, rates and each leg's lead
            drive.before(t, dt)
        velocity, height, body, legs, stance = self._posture(t, dt)
        if drive is not None:  # the root at the character's speed, the legs' sweeps
            drive.after(t, dt, velocity, legs, stance)
        root, body, shoulder = self._place(velocity, height, body, legs["stance_level"])
        pose = self._legs(root, body, shoulder, legs, stance)
        if self.joint_rotations is not None:
            pose.rotations = self.joint_rotations.update(self._ws, pose, self.kernel)
        return pose

    def _posture(self, t: float, dt: float):
        """The normalized posture: the locomotion, a gait change's incoming motion and the
        concurrent actions, advanced by ``dt`` and blended."""
        if self.kernel is not None:
            return self._posture_compiled(t, dt)
        b = self.bank
        ws = self._ws.sub("posture")
        c = len(self.phase)
        before = self._root(ws.sub("before"), self.motion, self.phase)
        self._advance(ws, self.phase, self.motion, dt)
        root_a, body, legs, stance = self._sample(ws.sub("a"), self.motion, self.phase,
                                                  self._leads(self.lead))
        legs["stance_level"] = self._stance_level(ws.sub("a"), self.motion)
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
        self._advance(ws.sub("next"), self.next_phase, incoming, dt, where=pending,
                      rate=self.next_rate)
        on = np.greater_equal(self.extra_motion, 0, out=ws("extra_on", self.extra_motion.shape,
                                                             bool))
        if count(on):
            stance = self._blend_actions(ws.sub("actions"), dt, on, velocity, height, body,
                                         legs, stance)
        return velocity, height, body, legs, stance

    @staticmethod
    def _leads(lead: np.ndarray) -> np.ndarray | None:
        """``lead`` where a leg leads (the numpy sampling then samples each leg apart), else
        None (every leg with the trunk: the same values, sampled once)."""
        return lead if count(lead) else None

    def _posture_compiled(self, t: float, dt: float):
        """`_posture` by the compiled stage (kernel_c/posture.c): the same outputs and state."""
        k = self._posture_kernel
        if k is None:
            k = self._posture_kernel = _PostureKernel(self)
        if self._weights_stale:  # the Φ weights after a command (`_blend_actions`'s; they
            # are computed even with no action on, unlike numpy's, so that this runs once)
            self._action_weights(k.ws, np.greater_equal(self.extra_motion, 0, out=k.on))
        # a driven crowd's `Drive.after` in the same pass (its outputs still in the cache)
        fused = () if self.drive is None else self.drive.fused_after(k.result)
        self.kernel.posture((k.frames, k.motions, self.motion, self.phase, self.rate,
                             self.next_motion, self.next_phase, self.blend_from, self.blend_to,
                             self.extra_motion, self.extra_phase, self.lengths, self.upper,
                             self.distal, k.weights, k.out, k.stance, self.next_rate,
                             self.lead, self.next_lead, self.stance_table), t, dt, *k.sizes,
                            k.binding, *fused)
        if fused:
            self.drive.after_done = True
        return k.result


class _PostureKernel:
    """What the compiled posture stage of one crowd reuses from step to step: the bank packed
    for it (`engine.kernel.posture_bank`), its outputs, the Φ weights' array, the binding of
    its buffers."""

    __slots__ = ("binding", "frames", "motions", "on", "out", "result", "sizes", "stance",
                 "weights", "ws")

    def __init__(self, crowd: Crowd):
        c = len(crowd.phase)
        k_max = crowd.extra_motion.shape[0]
        self.frames, self.motions = _kernel.posture_bank(crowd.bank)
        ws = crowd._ws.sub("posture")
        self.ws = ws.sub("actions")  # where `_blend_actions` keeps its weights
        self.weights = self.ws("weights", (k_max + 1, len(PARTS), c))
        self.on = ws("extra_on", crowd.extra_motion.shape, bool)
        self.out, self.stance, self.result = _kernel.posture_outputs(ws.sub("kernel"), c)
        self.sizes = (c, k_max, len(self.frames), len(self.motions))
        self.binding = crowd.kernel.binding()  # the buffers kept from step to step
