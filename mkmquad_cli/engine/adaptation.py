"""Morphological and ground adaptation: the body placed over the terrain, the legs by the
MKM-quad formula, the contacts, girdle lowering and the analytic joints (docs/engine.md)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.workspace import Workspace, apply, count
from ..encode.joint_rotations import to_world
from ..encode.leg_geometry import cross, inner, two_sphere, unit, wrist_from_scalars
from .contacts import LAND_AT

#: A raised joint of a planted foot stands at least this high (leg lengths) over the tip.
RAISED_MIN_LEGLEN = 0.08
#: A foot whose stance posture is not the motion's (`_stance_foot`) takes it over this time
#: after touchdown (seconds), and gives it back over this share of its swing after lift-off.
FOOT_EASE_S = 0.1
FOOT_RELEASE = 0.25
#: The girdles' drop returns to what the stance legs need as a critically damped follower of
#: this angular frequency (rad/s): settled in ~5/ω, a velocity change per frame of at most
#: ~(ω² x + 2ω v)·dt.
GIRDLE_OMEGA = 20.0
#: ... towards the need foreseen this far ahead at the rate it rises (seconds): a stance leg's
#: need climbs steeply as its wrist nears the upper leg's reach (the end of a captured trot's
#: stance: 0 to 2.3 cm in a frame, and on), and a drop that waited for it to bind jumped with
#: it (the trunk's velocity by 1.5 m/s in a frame).
GIRDLE_AHEAD_S = 0.05
#: A drop still going down when its follower would turn it back (a need let go: its stance
#: leg lifted) slows at most at max(GIRDLE_RELEASE_ACCEL, v² / (2·GIRDLE_RELEASE_OVER)), in
#: upper-leg reaches (the girdle's left leg's) per second² and reaches: it goes on down a
#: little, at most GIRDLE_RELEASE_OVER, rather than turn back in a frame (a dog's walk -> trot
#: let its fore girdle go while it came down at 0.58 m/s, and the trunk's velocity changed by
#: 1.16 leg lengths/s in that frame against the sweep's bound of 0.75; now 0.56).
GIRDLE_RELEASE_ACCEL = 50.0
GIRDLE_RELEASE_OVER = 0.04
#: The raw need of a girdle with no stance leg that can reach (character units).
NO_NEED = -1e9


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
    #: (4, SLOTS, C) local joint rotations (engine.pose), when the crowd has its skeletons
    rotations: np.ndarray | None = None

    def copy(self) -> CrowdPose:
        return CrowdPose(**{k: None if v is None else v.copy() for k, v in self.__dict__.items()})


#: The contacts read a swing's time left at no less than this share of its motion's own pace: a
#: settling character's playback is frozen (rate 0), and a foot it lifted then swung for ever
#: (a dog stopped from a trot stood with a paw unplanted; legs.c has the same floor).
SWING_RATE_FLOOR = 0.25


class Adaptation:
    """Adaptation for `runtime.Crowd` (its bodies: lengths, girdles, size, heading, position,
    pattern, terrain, contacts and workspace)."""

    #: The workspace arrays the compiled stages write and their bindings (`_compiled_outputs`).
    _kernel_outputs: tuple | None = None

    def _place(self, velocity, height, body, level):
        """Root, body frame and girdles in the world: the root integrated from the velocity,
        at the motion's height over the terrain under it; the blended frame made orthonormal;
        the girdles brought down (or up) by ``level`` (6, C: `engine.stance`), so that the
        body stands on its stance feet. Also the ground each foot's stance stands on
        (``_stance_ground``, (4, C): the terrain under the root plus the foot's stance height)."""
        if self.kernel is not None:
            out = self._kernel_outputs or self._compiled_outputs()
            place = out[0]
            self.kernel.place(self._place_arrays(velocity, height, body, level),
                              self._terrain_spec, self._dt, out[3][0])
            self._base, self._stance_ground, self._leg_frame = place[3], place[4], place[5]
            return place[:3]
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
        body = to_world(self.heading, frame, out=ws("body", (3, 3, c)), ws=ws)
        girdles = to_world(body, self.girdles, out=ws("girdles", (3, 4, c)), ws=ws)
        girdles[0] += root[0]
        girdles[2] += root[2]
        # the ground each girdle meets (`engine.ground`): the root over the hind one's
        ground = self._follow_ground(ws.sub("follow"),
                                     self._girdle_grounds(ws.sub("ground"), girdles, body),
                                     moved)[0]
        base = np.add(ground[2], ground[3], out=ws("base", (c,)))
        base *= 0.5
        self._base = base
        np.add(base, np.multiply(height, self.size, out=ws("lift", (c,))), out=root[1])
        girdles[1] += root[1]
        # the trunk and the legs tilt with the ground (the stance feet sweep along it)
        self._tilt(ws.sub("tilt"), root, body, girdles, ground, base)
        self._leg_frame = ws("leg_frame", (3, 3, c))
        self._leg_frame[...] = body
        # the girdles to the body's stance levels: the legs keep their directions (the sweep
        # does not tilt with a body whose fore legs are shorter)
        self._lower_rigidly(ws.sub("level"), root, body, girdles, level)
        self._stance_ground = np.add(ground, level[2:], out=ws("stance_ground", (4, c)))
        return root, body, girdles

    def _place_arrays(self, velocity, height, body, level) -> tuple:
        """The compiled place stage's arrays (legs.c's P_*): the posture's, the crowd's, its
        outputs."""
        out = self._kernel_outputs or self._compiled_outputs()
        return ((velocity, height, body, self.heading, self.size, self.girdles, self.position,
                 level, self._window, self._width, self._ground, self._ground_v) + out[0]
                + (self._heading,))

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
        if self.kernel is not None:
            return self._legs_compiled(root, body, shoulder, legs, stance)
        ws = self._ws.sub("legs")
        shape = stance.shape  # (4, C)
        vec = (3,) + shape

        def world(name, v, frame=body):
            return to_world(frame, v, out=ws(name, vec), ws=ws)

        s = np.minimum(legs["leg_scalars"], 1.0, out=ws("scalars", vec))
        np.copyto(s[1], 1.0, where=self._rigid)
        leg_frame = self._leg_frame  # the body's frame before its girdles' levels (`_place`)
        leg_dir = unit(world("leg_direction", legs["leg_direction"], leg_frame),
                       ws.sub("leg_direction"))[0]
        leg_dir = self._shifted_leg(ws.sub("shift"), legs["girdle_shift"], leg_frame, leg_dir, s)
        plane_leg = world("plane_leg", legs["plane_leg"], leg_frame)
        wrist, ext, _ = wrist_from_scalars(shoulder, leg_dir, plane_leg, self.upper, self.distal,
                                           s, ws.sub("leg"))
        # the posture is changing: a gait change blending (from its switch on) or actions
        changing = np.isfinite(self.blend_from, out=ws("changing", (shape[1],), bool))
        changing &= np.less_equal(self.blend_from, self.t, out=ws("begun", (shape[1],), bool))
        for k in range(self.extra_motion.shape[0]):
            changing |= np.greater_equal(self.extra_motion[k], 0, out=ws("acting", (shape[1],),
                                                                         bool))
        if count(changing):  # their wrist planes are blends (`blending._coherence`)
            self._blended_wrist(ws.sub("blended"), shoulder, leg_dir, plane_leg, wrist,
                                changing)
        foot = self._stance_foot(np.subtract(ext, wrist, out=ws("foot", vec)))
        # Contacts (engine.contacts): planted feet stay on their footprints until the motion
        # lifts them; swings are planned from the footprint to the motion's footfall. The whole
        # distal part follows its tip: wrist += (tip − the motion's tip).
        moved = ws("moved_tip", vec)
        moved[...] = ext
        motion, rate = self._swing_clock(ws.sub("clock"))
        fps = np.take(self.bank.fps, motion, out=ws("fps", (shape[1],)), mode="clip")
        fps *= np.maximum(rate, SWING_RATE_FLOOR, out=ws("swing_rate", (shape[1],)))
        np.maximum(fps, 1e-9, out=fps)
        swing_s = apply(np.divide, legs["to_touchdown"], fps, ws("swing_s", shape))
        # the ground each foot's motion stands on, under its tip (`engine.ground`, `stance`)
        base = self._tip_ground(ws.sub("tip_ground"), ext, shoulder)
        planted = self.contacts.update(ws.sub("contacts"), self._dt, ext, stance, swing_s,
                                       self.terrain, base, changing, shoulder, self.kernel,
                                       self._terrain_spec)
        # the motion's leg (hip, wrist, tip), for the planned swings' fold
        planned = np.logical_and(self.contacts.planned,
                                 np.logical_not(planted, out=ws("swinging", shape, bool)),
                                 out=ws("planned", shape, bool))
        folding = bool(count(planned))
        if folding:
            leg_m = ws("leg_m", (3,) + vec)
            leg_m[0], leg_m[1], leg_m[2] = shoulder, wrist, moved
        np.subtract(ext, moved, out=moved)
        wrist += moved
        stance = planted
        if count(self.pattern):  # stance postures that are not the motion's: eased
            foot = self._eased_foot(ws.sub("ease"), ws("foot", vec), foot, planted, wrist)
        np.copyto(wrist, np.subtract(ext, foot, out=foot), where=stance)
        self._lower_girdles(ws.sub("girdles"), root, body, shoulder, wrist, ext, stance)
        # Swing feet stay above the terrain: lift = where(stance, 0, -min(ext_y − ground, 0)).
        # (the contacts know the terrain under every tip: the girdles moved none)
        lift = np.subtract(self.contacts.tip_ground, ext[1], out=ws("lift", shape))
        np.maximum(lift, 0.0, out=lift)
        np.copyto(lift, 0.0, where=stance)
        ext[1] += lift
        wrist[1] += lift
        if folding:
            self._planned_fold(ws.sub("fold"), leg_m, shoulder, wrist, ext, planned)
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

    def _shifted_leg(self, ws, shift, frame, leg_dir, s) -> np.ndarray:
        """The leg's direction and extension (``s[2]``, in place) reaching where the motion's
        paw was from the body's rigid girdle: the leg (upper + distal)·s3 along ``leg_dir``
        plus the girdle's shift (`bank.girdle_shift`, in the body ``frame``, times the body
        size), its extension at most 1."""
        vec = leg_dir.shape
        offset = to_world(frame, shift, out=ws("offset", vec), ws=ws)
        apply(np.multiply, offset, self.size, offset)
        limb = np.add(self.upper, self.distal, out=ws("limb", vec[1:]))
        limb *= s[2]
        v = apply(np.multiply, leg_dir, limb, ws("leg", vec))
        v += offset
        shifted, n = unit(v, ws.sub("unit"))
        np.divide(n, np.add(self.upper, self.distal, out=limb), out=s[2])
        np.minimum(s[2], 1.0, out=s[2])
        return shifted

    def _swing_clock(self, ws) -> tuple[np.ndarray, np.ndarray]:
        """The motion and playback rate (C,) whose frames the legs' ``to_touchdown`` counts:
        during a gait change's blend the incoming motion's (its supports and times to
        touchdown are the legs', `blending`), else the character's own; a rate of 0 read as 1.
        (Timed by the outgoing motion's rate, a dog's swing lifted in a walk-cycle switch was
        planned 0.23 s where its motion swung 0.28 s, and landed 0.15 m short of the motion's
        footfall.)"""
        c = len(self.motion)
        blending = np.isfinite(self.blend_from, out=ws("blending", (c,), bool))
        blending &= np.less_equal(self.blend_from, self.t, out=ws("begun", (c,), bool))
        motion = ws("motion", (c,), np.int64)
        motion[...] = self.motion
        rate = ws("rate", (c,))
        rate[...] = self.rate
        if count(blending):
            np.copyto(motion, self.next_motion, where=blending)
            np.copyto(rate, self.next_rate, where=blending)
        # a frozen playback (a settle, a stand) swings its legs at the motion's own pace
        # (`Drive._begin_settle`); read at SWING_RATE_FLOOR's, a stopping horse's fore foot
        # lifted in the settle hovered for 0.5 s over where its leg had landed
        np.copyto(rate, 1.0, where=np.less_equal(rate, 0.0, out=ws("frozen", (c,), bool)))
        return motion, rate

    def _legs_compiled(self, root, body, shoulder, legs, stance) -> CrowdPose:
        """`_legs` by the compiled stages (engine/kernel_c/legs.c) around the contacts."""
        _, before, after, bind, contacts_ws = self._kernel_outputs or self._compiled_outputs()
        wrist, ext, foot, moved, plane_leg, swing_s, changing, _ = before
        k = self.kernel
        clock = self._swing_clock(self._ws.sub("legs").sub("clock"))
        k.legs_before((self._leg_frame, shoulder, legs["leg_scalars"], legs["leg_direction"],
                       legs["plane_leg"], legs["to_touchdown"], self._rigid, self.upper,
                       self.distal, self._raised_min, self.pattern, self.bank.fps, *clock,
                       self.blend_from, self.extra_motion, legs["girdle_shift"],
                       self.size, self._stance_ground, self._heading, self._ground) + before,
                      self.t, bind[1])
        planted = self.contacts.update(contacts_ws, self._dt, ext, stance, swing_s,
                                       self.terrain, before[-1], changing, shoulder, k,
                                       self._terrain_spec)
        k.legs_after((root, body, shoulder, wrist, ext, moved, foot, planted,
                      self.contacts.tip_ground, self._drop, self._drop_v, self._reach2,
                      self._reach_max, self.upper, self.lengths, self.girdles, self._rigid,
                      legs["plane_upper"], legs["plane_distal"], plane_leg, self.distal,
                      self.contacts.planned, self.contacts.progress, self.contacts.landing,
                      self.contacts.land_u, self.pattern, self.contacts.down_s,
                      self._raw_need) + after,
                     self._dt, len(self.size), LAND_AT,
                     bind[2])
        return CrowdPose(root, body, shoulder, after[0], wrist, after[1], ext, planted,
                         after[2])

    def _compiled_outputs(self) -> tuple:
        """The workspace arrays the compiled stages write, the ones numpy's stages return
        (taken once: the workspace hands out the same arrays at every step), and a binding
        per stage (the kernel keeps the buffers of the arrays that come back); the contacts'
        workspace."""
        c = len(self.size)
        vec, shape = (3, 4, c), (4, c)
        ws, legs = self._ws.sub("place"), self._ws.sub("legs")
        place = (ws("root", (3, c)), ws("body", (3, 3, c)), ws("girdles", vec),
                 ws("base", (c,)), ws("stance_ground", shape), ws("leg_frame", (3, 3, c)))

        def joint(name):  # two_sphere's result
            return legs.sub(name).sub("plane").sub("u")("unit", vec)

        before = (legs.sub("leg").sub("wrist").sub("plane").sub("u")("unit", vec),
                  legs.sub("leg")("extremity", vec), legs("foot", vec), legs("moved_tip", vec),
                  legs("plane_leg", vec), legs("swing_s", shape), legs("changing", (c,), bool),
                  legs.sub("tip_ground")("base", shape))
        after = (joint("elbow"), joint("phalanx"), legs("clamped", shape, bool))
        bind = tuple(self.kernel.binding() for _ in range(3))
        self._kernel_outputs = (place, before, after, bind, legs.sub("contacts"))
        return self._kernel_outputs

    def _eased_foot(self, ws, motion_foot, stance_foot, planted, wrist) -> np.ndarray:
        """The stance posture (`_stance_foot`) eased in and out: the wrist-to-tip vector a
        foot keeps is the motion's plus β (the posture's − the motion's), β rising by a
        smoothstep over FOOT_EASE_S after touchdown and falling back over the first
        FOOT_RELEASE of its swing; a swinging wrist (``wrist``, translated with its tip, in
        place) moves by −β (the posture's − the motion's). Returns the planted feet's vectors
        (in ``stance_foot``'s array). Applied at once, the posture moved the wrist in one
        frame at every touchdown and lift-off (a bear's own walk: its hocks, 20–23 leg
        lengths/s at its knees)."""
        c = self.contacts
        shape = planted.shape
        # β = where(planted, m(down_s / FOOT_EASE_S), min(1 − m(progress / FOOT_RELEASE),
        # m(down_s / FOOT_EASE_S))), m the smoothstep 3u² − 2u³ of u clipped to 0…1: down_s
        # counts on through the swing, so a stance shorter than FOOT_EASE_S releases from the
        # β it reached, not from 1 (a one-frame stance jumped a dog's elbow 19.4 leg lengths/s)
        u = np.divide(c.down_s, FOOT_EASE_S, out=ws("u", shape))
        np.clip(u, 0.0, 1.0, out=u)
        beta = np.multiply(u, -2.0, out=ws("beta", shape))
        beta += 3.0
        beta *= u
        beta *= u
        u = np.divide(c.progress, FOOT_RELEASE, out=u)
        np.clip(u, 0.0, 1.0, out=u)
        away = np.multiply(u, -2.0, out=ws("away", shape))
        away += 3.0
        away *= u
        away *= u
        np.subtract(1.0, away, out=away)
        np.minimum(away, beta, out=away)
        np.copyto(beta, away, where=np.logical_not(planted, out=ws("swinging", shape, bool)))
        shift = np.subtract(stance_foot, motion_foot, out=ws("shift", stance_foot.shape))
        apply(np.multiply, shift, beta, shift)
        np.subtract(wrist, shift, out=ws("moved", wrist.shape))
        np.copyto(wrist, ws("moved", wrist.shape),
                  where=np.broadcast_to(np.logical_not(planted, out=ws("swinging", shape, bool)),
                                        wrist.shape))
        return np.add(motion_foot, shift, out=stance_foot)

    def _blended_wrist(self, ws, shoulder, leg_dir, plane_leg, wrist, where) -> None:
        """Where the posture is a blend (``where`` (C,)), the wrist brought nearer its leg's axis
        by the blend's coherence (in place): its height over the axis y times q = |plane_leg|
        (`blending._coherence`: 1 where the blended motions' wrists lie on one side, 0 where
        they cancel), so that a blend of wrists on opposite sides passes by the axis, as their
        positions' blend does, rather than turning round it in the few frames the blended plane
        takes to swing over."""
        shape = wrist.shape[1:]
        off = np.subtract(wrist, shoulder, out=ws("off", wrist.shape))
        along = inner(off, leg_dir, ws=ws.sub("along"))
        # the part of the wrist off the axis: off − (off · axis) axis
        off -= apply(np.multiply, leg_dir, along, ws("along", wrist.shape))
        q = np.sqrt(inner(plane_leg, plane_leg, ws=ws.sub("q")), out=ws("q", shape))
        # wrist −= off · (1 − min(q, 1)), where blending
        np.minimum(q, 1.0, out=q)
        np.subtract(1.0, q, out=q)
        np.copyto(q, 0.0, where=np.logical_not(np.broadcast_to(where, shape),
                                                out=ws("still", shape, bool)))
        wrist -= apply(np.multiply, off, q, off)

    def _planned_fold(self, ws, leg_m, shoulder, wrist, ext, planned) -> None:
        """The wrists of planned swings (``planned`` (4, C), in place): the motion's leg
        triangle (hip, wrist, tip: ``leg_m``) scaled onto the leg's hip and tip as they now
        are (its sides r1, r2 times k = |tip − hip| / the motion's, at most the segments'
        lengths), mixed in by sin²(π p), p the swing's progress with its landing (0 at lift-off
        and touchdown, where the wrist is the translated one the stance legs continue). A
        planned swing holds its tip back while the motion's leg folds and the girdle lowers:
        translated with its tip, the wrist would near the hip (horse_slowdown: 0.99 → 0.16 of
        its reach in five frames) and the knee, on the short hip–wrist axis, spin round (32.9
        leg lengths/s)."""
        c = self.contacts
        shape = planned.shape
        hip_m, wrist_m, tip_m = leg_m
        side = np.subtract(wrist_m, hip_m, out=ws("side", wrist.shape))
        r1 = np.sqrt(inner(side, side, ws=ws.sub("r1")), out=ws("r1", shape))
        tmp = np.subtract(tip_m, wrist_m, out=ws("tmp", wrist.shape))
        r2 = np.sqrt(inner(tmp, tmp, ws=ws.sub("r2")), out=ws("r2", shape))
        axis, d_m = unit(np.subtract(tip_m, hip_m, out=tmp), ws.sub("axis"))
        # the plane: the wrist's side off the motion's own axis (a side off the new axis
        # would flip where the motion's upper leg lies along it)
        side -= apply(np.multiply, axis, inner(side, axis, ws=ws.sub("along")),
                      ws("along", wrist.shape))
        tmp = np.subtract(ext, shoulder, out=ws("tmp", wrist.shape))
        scale = np.sqrt(inner(tmp, tmp, ws=ws.sub("d")), out=ws("scale", shape))
        scale /= np.maximum(d_m, 1e-300, out=d_m)
        r1 *= scale
        np.minimum(r1, self.upper, out=r1)
        r2 *= scale
        np.minimum(r2, self.distal, out=r2)
        fold, _ = two_sphere(shoulder, ext, r1, r2, side, ws.sub("fold"))
        # the weight sin²(π p), p = s, or LAND_AT + (1 − LAND_AT)·u while landing
        p = np.multiply(c.land_u, 1.0 - LAND_AT, out=ws("p", shape))
        p += LAND_AT
        np.copyto(p, c.progress, where=np.logical_not(c.landing, out=ws("free", shape, bool)))
        p *= np.pi
        np.sin(p, out=p)
        np.multiply(p, p, out=p)
        # wrist + (fold − wrist) · weight, where planned
        fold -= wrist
        apply(np.multiply, fold, p, fold)
        fold += wrist
        np.copyto(wrist, fold, where=planned)

    def _follow_drop(self, ws, need: np.ndarray, raw: np.ndarray) -> np.ndarray:
        """The girdles' drop (2, C: fore, hind) follows the stance legs' ``need`` without a
        jump of velocity: never less than the need (a stance leg always reaches its
        footprint), and otherwise a critically damped follower, x'' = ω²(target − x) − 2ω x'
        (ω = GIRDLE_OMEGA), from the position and velocity it had, of the target: the need
        foreseen GIRDLE_AHEAD_S ahead, max(need, the girdle's legs' raw + max(raw −
        raw_before, 0) / dt · GIRDLE_AHEAD_S), ``raw`` (4, C) each leg's signed need (below 0
        before it binds; NO_NEED for a leg not standing, or not about to), its rate 0 on the
        step it comes in: it starts down before the need binds and returns to it when the
        need falls (a stretched leg lifts), going on down a little first if it was still
        coming down (GIRDLE_RELEASE_ACCEL, GIRDLE_RELEASE_OVER); while the need binds, it
        moves with it. In place
        on the crowd's state (``_drop``, ``_drop_v``, ``_raw_need``); returns the drop."""
        x, v, dt = self._drop, self._drop_v, self._dt
        before = self._raw_need
        if dt <= 0.0:
            np.copyto(x, need)
            v.fill(0.0)
            np.copyto(before, raw)
            return x
        w = GIRDLE_OMEGA
        # per leg raw + rate · ahead, rate = max(raw − before, 0) / dt where both are needs
        # (else 0); target = max(need, the girdle's largest)
        rate = np.subtract(raw, before, out=ws("rate_ahead", raw.shape))
        np.maximum(rate, 0.0, out=rate)
        rate /= dt
        known = np.greater(raw, 0.5 * NO_NEED, out=ws("known", raw.shape, bool))
        known &= np.greater(before, 0.5 * NO_NEED, out=ws("known_before", raw.shape, bool))
        np.copyto(rate, 0.0, where=np.logical_not(known, out=known))
        rate *= GIRDLE_AHEAD_S
        rate += raw
        target = ws("target", x.shape)
        np.max(rate[:2], axis=0, out=target[0])
        np.max(rate[2:], axis=0, out=target[1])
        np.maximum(need, target, out=target)
        np.copyto(before, raw)
        prev = ws("prev", x.shape)
        prev[...] = x
        # a = ω² (target − x) − 2ω v; semi-implicit Euler: v += a dt, x += v dt
        a = np.subtract(target, x, out=ws("a", x.shape))
        a *= w * w
        a -= np.multiply(v, 2.0 * w, out=ws("damp", x.shape))
        # a drop going down slows at most at max(RELEASE_ACCEL, v² / (2 RELEASE_OVER)) reaches
        reach = np.sqrt(self._reach2[::2], out=ws("girdle_reach", x.shape))  # LF's, LH's
        slow = np.multiply(v, v, out=ws("slow", x.shape))
        slow /= np.multiply(reach, 2.0 * GIRDLE_RELEASE_OVER, out=ws("over", x.shape))
        np.maximum(slow, np.multiply(reach, GIRDLE_RELEASE_ACCEL, out=reach), out=slow)
        np.negative(slow, out=slow)
        going = np.greater(v, 0.0, out=ws("going", x.shape, bool))
        going &= np.less(a, slow, out=ws("turned", x.shape, bool))
        np.copyto(a, slow, where=going)
        a *= dt
        v += a
        x += np.multiply(v, dt, out=a)
        # the floor: a stance leg's need binds (the drop moves with it)
        binds = np.less(x, need, out=ws("binds", x.shape, bool))
        np.copyto(x, need, where=binds)
        rate = np.subtract(need, prev, out=ws("rate", x.shape))
        rate /= dt
        np.copyto(v, rate, where=binds)
        # and never above the body's rest height: no negative drop
        low = np.less(x, 0.0, out=ws("low", x.shape, bool))
        np.copyto(x, 0.0, where=low)
        np.copyto(v, 0.0, where=low)
        return x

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
        reach = np.less_equal(horiz2, self._reach2, out=ws("reach", shape, bool))
        near = np.logical_and(reach, stance, out=ws("near", shape, bool))
        need = np.subtract(self._reach2, horiz2, out=ws("need", shape))
        np.sqrt(np.maximum(need, 0.0, out=need), out=need)
        np.subtract(vu, need, out=need)
        # the girdles' signed need (foreseen by the follower): the stance legs', and those of
        # swings in their second half, which come down where the leg may not reach
        landing = np.greater_equal(self.contacts.progress, 0.5, out=ws("landing", shape, bool))
        landing |= stance
        reach &= landing
        foreseen = ws("foreseen", shape)
        foreseen[...] = need
        np.copyto(foreseen, NO_NEED, where=np.logical_not(reach, out=reach))
        np.copyto(need, 0.0, where=np.logical_not(near, out=near))
        drop = ws("drop", (2, c))
        np.max(need[:2], axis=0, out=drop[0])  # fore
        np.max(need[2:], axis=0, out=drop[1])  # hind
        np.maximum(drop, 0.0, out=drop)
        # (a foot that touches down changes its leg at once: no rate across it)
        fresh = np.less_equal(self.contacts.down_s, 0.0, out=ws("fresh", shape, bool))
        fresh &= stance
        np.copyto(self._raw_need, NO_NEED, where=fresh)
        drop = self._follow_drop(ws.sub("follow"), drop, foreseen)
        if count(np.greater(drop, 0.0, out=ws("dropping", (2, c), bool))):
            self._lower_rigidly(ws, root, body, shoulder, drop)

    def _lower_rigidly(self, ws, root, body, shoulder, drop) -> None:
        """The body brought down rigidly by ``drop`` (2, C: fore, hind; negative: up), in
        place: the hind girdle (and the root) by translation, the fore girdle by a pitch about
        the hind one; the girdles (``shoulder``) put back on the moved body."""
        c = root.shape[1]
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
        axis = ws("axis", (3, c))
        axis[...] = body[:, 2]  # the body's right axis: a positive turn lifts the nose
        root[1] -= drop[1]
        self._turn_body(ws, root, body, shoulder, hind, axis, sin)

    def _turn_body(self, ws, root, body, girdles, pivot, axis, sin) -> None:
        """The body turned rigidly about the unit ``axis`` through ``pivot`` by the angle
        whose sine is ``sin`` (root and frame in place; (3, C), (C,)), the girdles put back on
        it (swinging tips keep the place their swing plan gives them)."""
        c = root.shape[1]
        cos = np.sqrt(np.subtract(1.0, np.multiply(sin, sin, out=ws("cos", (c,))),
                                  out=ws("cos", (c,))), out=ws("cos", (c,)))
        offset = np.subtract(root, pivot, out=ws("offset", (3, c)))
        np.add(pivot, _turn(offset, axis, cos, sin, ws.sub("turn")), out=root)
        for i in range(3):
            column = ws("column", (3, c))
            column[...] = body[:, i]
            body[:, i] = _turn(column, axis, cos, sin, ws.sub("turn"))
        moved = to_world(body, self.girdles, out=ws("moved", girdles.shape), ws=ws)
        apply(np.add, moved, root[:, None], moved)
        girdles[...] = moved
