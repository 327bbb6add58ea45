"""Characters driven by speed and heading (docs/engine.md, "Driven by speed and heading").

A driven character has a target speed it accelerates to (bounded acceleration) and a target
heading it turns to (at a bounded turn rate); the locomotion model (`gait.locomotion`) decides,
from its body (hip height, class) and its current speed, the gait it moves in — with the
model's hysteresis, through the automata's transitions (`engine.changes`) — and the stride
length, frequency and duty factors it plays the gait's loop with:

* the loop's **frequency** is the model's: its playback rate is f(v) / the loop's own stride
  frequency;
* each leg's **stance** is stretched or shortened to the model's duty factor: the leg's channels
  are sampled ahead of or behind the trunk's frame (`Crowd.lead`), so that in the model's time
  the stance lasts β(v) of the stride and the swing the rest (a piecewise-linear map of the
  stride's phase, continuous at touchdown and lift-off);
* the **stride length** is the model's λ(v): the root travels at v whatever the loop's own
  speed, and each leg's fore-aft sweep in the body frame is scaled about its stance's middle so
  that the stance covers λ·β (what the body travels while the foot is down). Across a gait's
  band λ·β stays near 0.8 hip heights (λ grows with speed mostly by a longer swing), so one loop
  per gait serves its whole band with sweeps within ~20% of its own.

``stop`` slows the character down to a standing posture: at the slowest walk, each leg in
stance stays where it is (its frame held), each leg in swing finishes its swing at its own pace
and stays down where it lands; the character stands on four planted feet. ``start`` sets off
from there: a held leg lets go when the stride's own timing comes back to where it was held.
A character stands like this from the beginning of a scene until it is started.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.workspace import Workspace
from ..gait.locomotion import (
    GAIT_ROLE,
    ROLES,
    WALK_FLOOR_FROUDE,
    BodyClass,
    gravity,
    speed_at,
    stride_law,
)
from . import elementary
from . import kernel as _kernel
from .changes import gait_change
from .drive_step import HELD, LANDING, LOCKED, SETTLE_FROUDE, SWEEP_LIMITS, DriveStep

__all__ = ["HELD", "LANDING", "LOCKED", "SETTLE_FROUDE", "SWEEP_LIMITS", "Drive", "LoopTiming"]

#: Default acceleration bound, in g (a dog reaches a trot in about a second, a gallop in two),
#: and the deceleration of a stop (a trotting dog stands within a second).
ACCEL_G = 0.25
STOP_G = 0.5
#: Default turn rate (degrees per second) when a turn command gives none.
TURN_RATE_DEG_S = 90.0
#: A scene's loop is played where its sweeps need scaling by no more than these factors; past
#: them (by 10%: the way back comes 10% inside), the model's own cycle for the role takes over.
COVER = (0.75, 1.33)


@dataclass
class LoopTiming:
    """Per bank frame and leg, the stride it is in: the frame of the touchdown that began it,
    of its lift-off and of the next touchdown (motion-local frames, unwrapped so that
    ``td <= frame < ntd``); per motion, its strides per cycle, stride frequency and speed at
    its own rate, and per leg its duty factor and its stance's fore-aft sweep (leg lengths)
    and the sweep's middle, in the body frame."""

    td: np.ndarray  # (4, N)
    lo: np.ndarray
    ntd: np.ndarray
    warpable: np.ndarray  # (4, N) bool: the leg has both stances and swings in its motion
    strides: np.ndarray  # (M,)
    frequency: np.ndarray  # (M,) strides per second at rate 1
    speed: np.ndarray  # (M,) body sizes per second at rate 1
    duty: np.ndarray  # (4, M)
    sweep: np.ndarray  # (4, M) tip's x at touchdown - at lift-off, leg lengths
    centre: np.ndarray  # (4, M)
    floor: np.ndarray  # (4, M) the tip's height in stance (body frame, leg lengths)

    @classmethod
    def of(cls, bank) -> LoopTiming:
        n_all = bank.support.shape[1]
        td, lo, ntd = (np.zeros((4, n_all)) for _ in range(3))
        warpable = np.zeros((4, n_all), bool)
        m_count = len(bank.length)
        strides, duty = np.ones(m_count), np.zeros((4, m_count))
        sweep, centre = np.zeros((4, m_count)), np.zeros((4, m_count))
        floor = np.zeros((4, m_count))
        x = bank.legs["leg_scalars"][2] * bank.legs["leg_direction"][0]  # (4, N) tip's x
        y = bank.legs["leg_scalars"][2] * bank.legs["leg_direction"][1]
        for m in range(m_count):
            s0, n = int(bank.start[m]), int(bank.length[m])
            counts = []
            for j in range(4):
                sup = bank.support[j, s0:s0 + n]
                duty[j, m] = sup.mean()
                counts.append(int(np.count_nonzero(sup & ~np.roll(sup, 1))))  # touchdowns
                t, lift = _strides(sup)
                if t is None:
                    continue
                sl = slice(s0, s0 + n)
                td[j, sl], lo[j, sl], ntd[j, sl] = t, lift, _next(t, n)
                warpable[j, sl] = True
                sweep[j, m], centre[j, m] = _sweep(x[j, sl], sup)
                floor[j, m] = float(np.mean(y[j, sl][sup]))
            strides[m] = max(counts[2] if counts[2] else max(counts), 1)  # LH's touchdowns
        cycle_s = bank.length / np.asarray(bank.fps, float)
        frequency = strides / cycle_s
        speed = np.hypot(bank.displacement[0], bank.displacement[2]) / cycle_s
        return cls(td, lo, ntd, warpable, strides, frequency, speed, duty, sweep, centre,
                   floor)


def _strides(sup: np.ndarray):
    """Per frame of a cyclic support (n,), the touchdown that began its stride and that
    stride's lift-off (unwrapped frames); (None, None) where the leg is always or never down."""
    n = len(sup)
    if sup.all() or not sup.any():
        return None, None
    before = np.roll(sup, 1)
    downs = np.flatnonzero(sup & ~before)
    ups = np.flatnonzero(~sup & before)
    i = np.arange(n)
    k = np.searchsorted(downs, i, side="right") - 1
    td = np.where(k >= 0, downs[np.maximum(k, 0)], downs[-1] - n).astype(float)
    ups_all = np.concatenate([ups - n, ups, ups + n])
    lift = ups_all[np.searchsorted(ups_all, td, side="right")].astype(float)
    return td, lift


def _next(td: np.ndarray, n: int) -> np.ndarray:
    """The next touchdown after each frame, from each frame's stride start ``td``."""
    downs = np.unique(np.mod(td, n))
    i = np.arange(n)
    k = np.searchsorted(downs, i, side="right")
    return np.where(k < len(downs), downs[np.minimum(k, len(downs) - 1)], downs[0] + n)


def _sweep(x: np.ndarray, sup: np.ndarray) -> tuple[float, float]:
    """The tip's mean fore-aft travel over a whole stance (leg lengths) and the mean of its
    stance positions. A stance of m frames lasts m frame intervals (from its touchdown to the
    lift-off), its first and last frames m - 1 apart: the travel between them is stretched by
    m / (m - 1)."""
    n = len(sup)
    before, after = np.roll(sup, 1), np.roll(sup, -1)
    first, last = np.flatnonzero(sup & ~before), np.flatnonzero(sup & ~after)
    # pair each stance's first frame with its last (cyclically)
    k = np.searchsorted(last, first, side="left") % len(last)
    frames = np.mod(last[k] - first, n) + 1
    travel = (x[first] - x[last[k]]) * frames / np.maximum(frames - 1, 1)
    return float(np.mean(travel)), float(np.mean(x[sup])) if n else 0.0


class Drive(DriveStep):
    """Speed and heading control of a `runtime.Crowd` (``crowd.drive``; `Crowd.step` calls
    `before` and `after` around its posture stage). The bodies: ``hip_height`` (C,) in the
    characters' units, ``metres`` (C,) the size of a unit in metres, ``classes`` a
    `BodyClass` per character, ``choices`` (3, K, C) or (3, C) the bank motions each may play
    in each role (walk, run, fast), in order of preference (-1 pads, and where it has none),
    ``gaits`` the gait of each bank motion, ``scene_first`` (3, C) whether the first choice is
    a scene's loop.

    Its per-step arithmetic is `drive_step.DriveStep`'s (numpy) or, when the crowd has the
    compiled stages (``crowd.kernel``), kernel_c/drive.c's; its state arrays are written in
    place (they are rows of a few blocks, `drive_step.STATE`)."""

    def __init__(self, crowd, hip_height, metres, classes: list[BodyClass], choices, gaits,
                 scene_first=None):
        c = len(crowd.phase)
        self.crowd, self.timing = crowd, LoopTiming.of(crowd.bank)
        self.gaits = list(gaits)
        choices = np.asarray(choices, np.int64)
        self._allocate(c, 1 if choices.ndim == 2 else choices.shape[1])
        self._ws = crowd._ws.sub("drive")
        self._compiled = None  # the compiled stage's packed tables and bindings (first use)
        self.after_done = False  # this step's `after` ran in the posture's pass
        #: (3, K, C): the loops each character may play in each role, in order of preference
        #: (-1 pads); (3, C) the first of them
        self.choices[...] = choices[:, None] if choices.ndim == 2 else choices
        self.repertoire = self.choices[:, 0]
        #: (3, C): whether the first choice is a scene's loop (played wherever it covers the
        #: speed, before the model's cycles)
        self.scene_first[...] = False if scene_first is None else np.asarray(scene_first, bool)
        self.hip[...] = np.asarray(hip_height, float)
        self.metres[...] = np.asarray(metres, float)
        self._froude_den[...] = gravity() * self.hip * self.metres
        self._model_params(classes)
        g_units = gravity() / self.metres
        self.accel[...] = ACCEL_G * g_units
        self._stop_accel[...] = STOP_G * g_units
        self._settle_speed[...] = np.sqrt(SETTLE_FROUDE * gravity() * self.hip * self.metres
                                          ) / self.metres
        self.yaw[...] = _yaw_of(crowd.heading)
        self.target_yaw[...] = self.yaw
        self.turn_rate[...] = math.radians(TURN_RATE_DEG_S)
        self.mode[...] = HELD
        self.standing[...] = True
        self.transitions: list[dict] = []  # the gait changes the model asked for
        self.names: list[str] | None = None
        # per leg: the heading when it last touched down (the stance turn of `_turn_tips`)
        self._yaw_down[...] = self.yaw
        self._was_down[...] = True
        self._leg[...] = crowd.upper + crowd.distal
        self._inv_leg[...] = 1.0 / self._leg
        self._tables()
        self._mid[...] = crowd.girdles[0].mean(axis=0)  # the middle of the trunk (x)
        self.cover[...] = self._coverage()  # (2, 3, K, C): the Froude numbers each loop covers
        self.stand_all()

    def _tables(self) -> None:
        """What the step reads of the loops' timing, with its divisions done once: per bank
        frame and leg (4, N) the stride's touchdown, span (frames), 1/span, the loop's duty
        factor β_l and 1/max(1 − β_l, 1e-6), whether the leg has a stride (`_strides_of`);
        per motion and leg (4, M) 1/max(sweep, 1e-6) (`_sweep_factors`)."""
        t_ = self.timing
        span = t_.ntd - t_.td
        span[~t_.warpable] = 1.0  # (no stride: unused)
        duty = (t_.lo - t_.td) / span
        self._stride_tables = (t_.td, span, 1.0 / span, duty,
                               1.0 / np.maximum(1.0 - duty, 1e-6), t_.warpable)
        self._inv_sweep = 1.0 / np.maximum(t_.sweep, 1e-6)

    def _model_params(self, classes: list[BodyClass]) -> None:
        c = len(classes)
        self.up[...] = np.array([bc.up for bc in classes]).T  # (2, C)
        self.down[...] = np.array([bc.down for bc in classes]).T
        self.max_froude = np.array([bc.max_froude for bc in classes])
        band = np.array([[bc.band(r) for r in ROLES] for bc in classes])  # (C, 3, 2)
        self.band = np.maximum(band.transpose(1, 2, 0), WALK_FLOOR_FROUDE)  # (3, 2, C)
        self.duty_ends[...] = np.array([[bc.duty[r] for r in ROLES] for bc in classes]
                                       ).transpose(1, 2, 0)  # (3, 2, C)
        self.fore_extra[...] = np.array([bc.fore_duty_extra for bc in classes])
        self.has[...] = np.array([[bool(bc.gaits[r]) for r in ROLES] for bc in classes]).T
        self.stride_a, self.stride_b, _ = stride_law()
        # the duty factor's law in log Fr across each role's band (`_model_duty`)
        lo, hi = self.band[:, 0], self.band[:, 1]
        with np.errstate(invalid="ignore"):  # (a role the class lacks has no band: NaN)
            self._log_lo[...] = elementary.log(lo)
            self._span[...] = elementary.log(np.maximum(hi / lo, 1.0 + 1e-12))
        # a role the class lacks (a graviportal's gallop), played all the same (a gait named
        # by a command): the duty factors of its fastest role (were NaN, and so its legs' leads)
        for r in (1, 2):
            lacks = ~self.has[r]
            for a in (self._log_lo, self._span):
                a[r][lacks] = a[r - 1][lacks]
            self.duty_ends[r][:, lacks] = self.duty_ends[r - 1][:, lacks]
        assert self.up.shape == (2, c)

    def _coverage(self) -> np.ndarray:
        """(2, 3, K, C): per role, choice and character, the Froude numbers (lo, hi) over which
        that loop plays without its legs' sweeps scaled past COVER (the model's λ·β over the
        loop's own sweep); a role with one choice covers everything."""
        crowd, t_ = self.crowd, self.timing
        _, k_max, c = self.choices.shape
        out = np.empty((2, 3, k_max, c))
        out[0], out[1] = np.inf, np.inf
        leg = crowd.upper + crowd.distal  # (4, C)
        a, b, _ = stride_law()
        for r in range(3):
            for i in range(c):
                picks = self.choices[r, :, i]
                n = int(np.count_nonzero(picks >= 0))
                if n == 0:  # a role its class lacks (a graviportal's gallop): no band
                    continue
                if n == 1:
                    out[:, r, 0, i] = (0.0, np.inf)
                    continue
                lo, hi = self.band[r, 0, i], self.band[r, 1, i]
                fr = np.geomspace(lo / 2, min(hi * 2, 50.0), 400)
                d0, d1 = self.duty_ends[r, :, i]
                s = np.clip(np.log(fr / lo) / np.log(max(hi / lo, 1 + 1e-12)), 0, 1)
                want = self.hip[i] * a * fr ** b * (d0 + (d1 - d0) * s)  # character units
                for j in range(n):
                    m = int(picks[j])
                    k = want / np.mean(leg[:, i] * np.maximum(t_.sweep[:, m], 1e-6))
                    ok = fr[(k >= COVER[0]) & (k <= COVER[1])]
                    if len(ok):
                        out[:, r, j, i] = (ok.min(), ok.max())
        return out

    # ---- commands (between steps)

    def set_speed(self, who: int, speed: float, accel: float | None = None) -> None:
        """Character ``who`` accelerates (or slows) to ``speed`` (units/s; at most its
        `top_speed`) and the model picks its gait from there on; from standing, it sets off."""
        crowd = self.crowd
        if not (self.driven[who] or self.standing[who]):  # it played a motion at its own
            # timing: on from its speed now
            m = int(crowd.motion[who])
            self.speed[who] = self.timing.speed[m] * crowd.size[who] * crowd.rate[who]
            self.role[who] = self._role_of_motion(who, m)
            self._unlock(who)
        self.driven[who] = True
        self.held_gait[who] = False
        self.stopping[who] = False
        # (no faster than its class's top: past it the model has no gait, and a cat asked for
        # 20 m/s ran at 12.8 with its elbows through its body)
        self.target[who] = min(max(float(speed), 0.0), self.top_speed(who))
        if accel is not None:
            self.accel[who] = float(accel)
        if self.standing[who] and self.target[who] > 0:
            self.standing[who] = False
            self.settling[who] = False
            crowd.next_motion[who] = -1  # (a stand has no pending change)

    def top_speed(self, who: int) -> float:
        """The fastest ``who`` goes (units/s): its class's top Froude number at its hip
        height (`gait.locomotion`); a `set_speed` beyond it is played at it."""
        metres = float(self.metres[who])
        return float(speed_at(self.max_froude[who], self.hip[who] * metres)) / metres

    def cruise(self, who, speed) -> None:
        """Characters ``who`` (an index, a slice or a mask) already moving at ``speed``
        (units/s, one or one each) in the role their motion plays: a crowd set in motion at
        once (benchmarks, tests), where `set_speed` sets off from a stand."""
        idx = np.arange(len(self.speed))[who]
        self.driven[idx] = True
        self.standing[idx] = self.settling[idx] = self.stopping[idx] = False
        self.speed[idx] = self.target[idx] = speed
        for i in np.atleast_1d(idx):
            self.role[i] = self.next_role[i] = self._role_of_motion(int(i),
                                                                    int(self.crowd.motion[i]))
            self._unlock(int(i))

    def stop(self, who: int) -> None:
        """Slow ``who`` down to a stand on four planted feet."""
        if not self.driven[who]:
            self.set_speed(who, self.speed[who])
        self.target[who] = 0.0
        self.stopping[who] = True

    def turn(self, who: int, heading_deg: float, rate_deg_s: float | None = None) -> None:
        """Turn ``who`` to ``heading_deg`` (about the up axis, not wrapped: 360 after 0 is a
        whole turn to the left) at ``rate_deg_s``."""
        self.target_yaw[who] = math.radians(float(heading_deg))
        if rate_deg_s is not None:
            self.turn_rate[who] = math.radians(abs(float(rate_deg_s)))

    def play(self, who: int, motion: int) -> None:
        """``who`` plays ``motion`` at its own timing (a scene's start or gait naming a motion,
        not driven): its legs with the trunk again."""
        self.driven[who] = False
        self.standing[who] = self.stopping[who] = self.settling[who] = False
        self._unlock(who)

    def named_gait(self, who: int, motion: int, t: float) -> dict:
        """A driven ``who`` changes to ``motion`` (a scene's gait command) at its speed, and
        keeps it (no change by speed) until its next speed command; the transition."""
        crowd = self.crowd
        v = self.speed[who] * self.metres[who]
        fr = float(v * v / self._froude_den[who])
        freq = self.speed[who] / max(self._stride_of(who, fr), 1e-12)
        tr = gait_change(crowd, who, motion, t, self.gaits,
                         rate=freq / self.timing.frequency[motion])
        self.held_gait[who] = True
        self.next_role[who] = self._role_of_motion(who, motion)
        return tr

    def stand_all(self) -> None:
        """Every character stands: each leg held where it is in stance at the motion's phase,
        or where its swing will land."""
        c, ws = self.crowd, Workspace()
        ph = np.maximum(c.phase, 0.0)
        frames, n = self._local(ws, c.motion, ph)
        td, lo, ntd, ok = self._stride_at(ws, c.motion, frames, n)
        swinging = ok & (frames[None] >= lo)
        self.hold[...] = ph - _past_stance(frames[None], lo, ok & ~swinging)
        land = ph + (ntd - frames[None])
        np.copyto(self.hold, land, where=swinging)
        self.mode[...] = HELD
        self.standing[:] = True

    def _unlock(self, who: int) -> None:
        self.mode[:, who] = LOCKED
        self.crowd.lead[:, who] = 0.0
        self.crowd.next_lead[:, who] = 0.0

    def best_loops(self, role, fr) -> np.ndarray:
        """The loop each character plays in ``role`` at Froude number ``fr`` (one for all, or
        one each): `DriveStep._best`'s choice (-1: none)."""
        c = self._n
        r = np.array(np.broadcast_to(np.asarray(role, np.int64), (c,)))
        f = np.array(np.broadcast_to(np.asarray(fr, float), (c,)))
        return self._best(Workspace(), r, f, np.empty(c, np.int64)).copy()

    def _role_of_motion(self, who: int, m: int) -> int:
        """The role ``m`` plays for ``who`` (its repertoire's, else its gait's)."""
        hit = np.flatnonzero((self.choices[:, :, who] == m).any(axis=1))
        if len(hit):
            return int(hit[0])
        g = self.gaits[m]
        return ROLES.index(GAIT_ROLE[g]) if g in GAIT_ROLE else int(self.role[who])

    # ---- the step

    def before(self, t: float, dt: float) -> None:
        """Before the posture stage: speeds, headings, the gait the model asks for, the
        playback rates and each leg's lead."""
        if self.crowd.kernel is not None:
            self._before_compiled(t, dt)
            return
        ws, crowd = self._ws, self.crowd
        self._turn(ws, dt)
        if not self._active():
            return
        self._speeds(ws, dt)
        self._detect(ws)
        self._change_gaits(t)
        self._rates(ws)
        for i in np.flatnonzero(self._settle_begins(ws)):
            self._begin_settle(int(i))
        self._settle_done(ws)
        self._leads(ws, dt)
        self._motion_before[...] = crowd.motion

    def _active(self) -> bool:
        return bool(self.driven.any() or self.standing.any())

    #: The compiled `after` runs inside the compiled posture's pass over the characters
    #: (`fused_after`; kernel_c/drive.c's DriveAfter: the same bits, its outputs still in the
    #: cache); False: as a pass of its own (the twins' tests compare that one with numpy's).
    FUSED = True

    def fused_after(self, posture: tuple) -> tuple:
        """The compiled posture's extra arguments that run the compiled `after` in its pass on
        its outputs ``posture`` (`Crowd._posture`'s), or () where `after` runs apart; the
        posture then sets ``after_done`` and this step's `after` call returns at once."""
        if not (self.FUSED and self.crowd.kernel is not None):
            return ()
        k = self._compiled or self._compile()
        velocity, _, _, legs, stance = posture
        return k.after_arrays(self, velocity, legs, stance), k.after_binding

    def after(self, t: float, dt: float, velocity, legs, stance) -> None:
        """After the posture stage: the root travels at the character's speed; each leg's
        sweep scaled to the model's stride; the swing's time to touchdown in the model's
        time."""
        if self.after_done:  # (in the compiled posture's pass: `fused_after`)
            self.after_done = False
            return
        if self.crowd.kernel is not None:
            k = self._compiled or self._compile()
            k.after(k.after_arrays(self, velocity, legs, stance), t, dt, k.after_binding)
        elif self._active():
            self._after_numpy(self._ws, t, dt, velocity, legs, stance)

    def _before_compiled(self, t: float, dt: float) -> None:
        """`before` by kernel_c/drive.c: one call, and a second (and third) for the
        characters it leaves to Python in this step: a gait change (`_change_gaits`), then a
        settle's start (`_begin_settle`)."""
        k = self._compiled or self._compile()
        arrays = k.before_arrays(self)
        left = k.before(arrays, t, dt, 0, k.before_binding)
        if left & 1:
            self._change_gaits(t)
            left |= k.before(arrays, t, dt, 1, k.before_binding)
        if left & 2:
            for i in np.flatnonzero(self._resume == 2):
                self._begin_settle(int(i))
            k.before(arrays, t, dt, 2, k.before_binding)

    def _compile(self):
        self._compiled = _kernel.DriveKernel(self)
        return self._compiled

    def _change_gaits(self, t: float) -> None:
        """The gait changes `_detect` found (``_change_to``), through the automata
        (`engine.changes.gait_change`) at the model's frequency: from one loop of a role to
        another first, then into new roles, each in the characters' order."""
        changing = np.flatnonzero(self._change_to >= 0)
        if not len(changing):
            return
        new_role = self._change_role[changing] >= 0
        for i in np.concatenate([changing[~new_role], changing[new_role]]):
            i = int(i)
            m_new, fr = int(self._change_to[i]), float(self._fr[i])
            freq = self.speed[i] / max(self._stride_of(i, fr), 1e-12)
            tr = gait_change(self.crowd, i, m_new, t, self.gaits,
                             rate=freq / self.timing.frequency[m_new])
            tr["character"] = self.names[i] if self.names else str(i)
            tr["froude"], tr["speed"] = fr, float(self.speed[i])
            self.transitions.append(tr)
            if self._change_role[i] >= 0:
                self.next_role[i] = self._change_role[i]
            self._change_to[i] = -1

    def _stride_of(self, i: int, fr: float) -> float:
        return float(self.hip[i] * self.stride_a * max(fr, 1e-12) ** self.stride_b)

    def _begin_settle(self, i: int) -> None:
        """A stopping character at the slowest walk settles: its phase stops, its stance legs
        are held, its swinging legs land at their own pace; on four held legs, it stands."""
        crowd, ws = self.crowd, Workspace()
        crowd.next_motion[i] = -1  # a pending change is dropped: the walk stops where it is
        crowd.blend_from[i] = crowd.blend_to[i] = np.inf
        self.next_role[i] = self.role[i]
        self.settling[i] = True
        m = crowd.motion[i:i + 1]
        ph = crowd.phase[i:i + 1]
        lead, bl, _, _ = (a[:, 0] for a in self._warp_values(ws, m, ph, self._duty[0][:, i:i + 1]))
        bl = bl.copy()
        frames, n = self._local(ws.sub("here"), m, ph)
        td, lo, ntd, ok = (a[:, 0] for a in self._stride_at(ws.sub("here"), m, frames, n))
        at = frames[0] + lead
        swinging = ok & (at >= lo)
        self.hold[:, i] = ph[0] + lead - _past_stance(at, lo, ok & ~swinging)
        self.mode[:, i] = np.where(swinging, LANDING, HELD)
        crowd.contacts.put_down(~swinging, i)  # (a held leg's foot that has only just lifted)
        # a landing leg's pace: the loop's swing frames over the model's swing time, at no
        # less than the loop's own pace (an animal's swing time changes little with speed: at
        # the slowest walk's, a horse's last trot swing took 0.85 s and it stood after 1.5 s)
        fps = crowd.bank.fps[m[0]]
        bm = self._duty[0][:, i]
        self.own_rate[:, i] = fps * max(crowd.rate[i], 1.0) * (1 - bl) / np.maximum(1 - bm,
                                                                                      1e-3)
        self._land_at[:, i] = ph[0] + (ntd - frames[0])
        # (the contacts' swings of the landing legs end when the legs land)
        left = (self._land_at[:, i] - self.hold[:, i]) / np.maximum(self.own_rate[:, i], 1e-9)
        crowd.contacts.retime(swinging, i, left)


def _past_stance(at: np.ndarray, lo: np.ndarray, held: np.ndarray) -> np.ndarray:
    """How far the ``held`` legs' frames ``at`` are past their stance's last frame (lift-off
    ``lo`` − 1; 0 elsewhere): a leg held there samples its motion between the stance's last
    frame and the swing's first, its support the nearest frame's. (Held at 0.54 of that frame,
    a stopping horse's hind hoof stood 9 mm up, flagged in swing, its swing frozen with the
    trunk's timing: 0.7 s to stand.)"""
    return np.where(held, np.maximum(at - (lo - 1.0), 0.0), 0.0)


def _yaw_of(heading: np.ndarray) -> np.ndarray:
    """The angle about the up axis of heading matrices (3, 3, C) (`Crowd.heading`)."""
    return np.arctan2(heading[0, 2], heading[0, 0])
