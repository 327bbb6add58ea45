"""Foot contacts that hold through every transition (docs/engine.md, "Contacts").

The sampled (and blended) motion proposes, per foot, a tip position and a support flag; this
layer decides where the tip really is, for a crowd at once (arrays (…, 4, C)):

- **Planted.** A foot that touches down gets a footprint on the terrain where it is and stays
  there until it lifts, whatever state the automaton (or a blend of two) is in: the motion no
  longer supports it *and* its support lasted MIN_STANCE_S or its tip has left the ground
  (above the contact height, or LEAVE_LEGLEN from the footprint); or, whatever the flag, when
  its leg is stretched to STRETCH of its length (foreseen STRETCH_AHEAD_S ahead) and stretching
  further, or beyond its whole length (it steps rather than slide; one that lands within reach
  but stretched ahead has its body coming over it, and one put down where its motion's foot is
  too may be LANDED_BEYOND past it).
- **Swing, planned.** At lift-off the foot's swing is planned: it starts from the footprint, its
  duration is the time the motion gives to its next touchdown (at the character's rate, at
  least MIN_SWING_S). Along the swing, with s its progress (0…1), m the minimum-jerk profile
  10u³ − 15u⁴ + 6u⁵ of u = (s − RISE)/(1 − 2·RISE) clipped to 0…1 (zero velocity and
  acceleration at both ends), the tip's ground-plane position is (1 − m)·footprint + m·(the
  motion's tip) and its height over the terrain the larger of m·(the motion's own clearance)
  and CLEARANCE_LEGLEN·sin²(πs) leg lengths: it leaves the ground without velocity, rises
  before it moves (it is above the contact height before u > 0) and comes down vertically
  on the motion's own footfall.
- **Touchdown when the plan says so.** A swing ends on the frame the motion puts the foot
  down (or its tip touches: within CONTACT_LEGLEN of its ground) with the swing done and the
  tip within the contact height. A foot the motion puts down otherwise (a gait change cut its
  swing short, or its tip is still high) lands by a planned *landing*: from its position and
  velocity at that frame, the ground-plane velocity falls as (1 − u)³ to zero (it is nearly
  still before the tip is low) and the height is a
  cubic Hermite to the ground with zero end velocity, over the swing's remaining time (between
  LAND_MIN_S and LAND_MAX_S): no jump of position, a bounded change of velocity.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..core.workspace import Workspace, count

#: The swing's least clearance over the terrain at mid-swing (leg lengths).
CLEARANCE_LEGLEN = 0.06
#: A landing the motion asks for lasts between these times (seconds).
LAND_MIN_S = 0.10
LAND_MAX_S = 0.25
#: Within this height (leg lengths) a swinging foot of the motion touches the ground.
CONTACT_LEGLEN = 0.02
#: A planted foot whose motion tip has gone this far from it (leg lengths) lifts.
LEAVE_LEGLEN = 0.35
#: A planned swing's acceleration stays under this (leg lengths per second²).
ACCEL_LEGLEN = 100.0
#: A planted foot farther than this share of its leg's length from its shoulder or hip, and
#: farther than at the last frame (or beyond the leg's whole length), lifts (a step), whatever
#: the support flag: the leg would otherwise be stretched past its length.
STRETCH = 0.98
#: ... but one just put down where its motion's foot is too (within STEP_LEGLEN) steps at once
#: only beyond this share of its whole length: an accelerating walk puts a fore foot down ahead
#: a little past it (a horse's 0.7%), the body coming over it; stepped again at once, it made a
#: second footfall 7 mm on and classify read the walk as a trot. (One the motion has left
#: behind steps at once: a cat's hind paw landed late 0.53 leg lengths behind its motion's,
#: its girdle came down to reach it.)
LANDED_BEYOND = 1.01
#: ... judged on its stretch foreseen this far ahead (seconds) at the rate it grows: a galloping
#: body crosses a short stance's leg in a few frames, and the girdle came down 4 cm in two to
#: let it reach before the foot lifted (a captured trot -> gallop's fore girdle).
STRETCH_AHEAD_S = 1.0 / 30.0
#: A planted foot the motion has left this far behind (its tip this far from the footprint,
#: leg lengths; a blend moved the support) steps to it by a planned swing, even while the
#: motion still supports it (after MIN_STANCE_S): the body would otherwise travel away from
#: the footprint and the girdle come down to let the leg reach. A step lands on the plan
#: only (the motion's tip, down or touching), never by a planned landing: if the motion lifts
#: the foot meanwhile, the step goes on as the motion's own swing.
STEP_LEGLEN = 0.25
#: ... or will be within this time (seconds), its tip going on at its last frame's velocity.
STEP_AHEAD_S = 0.05
#: A support that ends after lasting this long lifts the foot at once (seconds).
MIN_STANCE_S = 0.1
#: ... and so does one whose motion tip has risen this many contact heights above the ground
#: its stance stands on and goes on rising, its flag still on (a captured clip's support
#: flags end some frames after the paw has left the ground: held planted until then, the
#: foot skimmed the ground as it caught up with the motion's swing).
LIFT_CONTACTS = 2.0
#: A swing lasts at least this long (seconds).
MIN_SWING_S = 0.15
#: The times above are for legs this long (metres: the cat's) and longer; a shorter leg's are
#: shorter by √(leg / TIME_LEG_M) (`FootContacts.set_leg_metres`).
TIME_LEG_M = 0.25
#: The share of a planned swing at its start where the tip only rises, and the progress from
#: which it lands by plan where its motion's foot is down or far from coming down (`_touch_down`).
RISE = 0.15
LAND_AT = 0.7
#: A support flag that comes on before this share of a following swing is done (a flicker
#: of the blended flags) does not cut the swing short.
ASK_AFTER = 0.5
#: A planned swing's least clearance at mid-swing (leg lengths).
PLANNED_CLEARANCE_LEGLEN = 0.15
#: In its second half, a swing that ends on the motion's tip (a following swing, a step) keeps
#: SKIM_CONTACTS contact heights over the ground while its tip moves faster than this over the
#: ground (leg lengths per second; less, by a smoothstep of its speed): the motion's own tip
#: may skim the ground as it comes down (a captured trot's hind paw, 1 cm up at 3 m/s for three
#: frames), which the foot would skid into contact along. The touchdown is judged on the
#: height without it.
SKIM_LEGLEN_S = 0.1
SKIM_CONTACTS = 1.2
#: A planned landing keeps 1.2 contact heights until its last quarter, by the smoothstep of its
#: start's ground-plane speed over this (leg lengths per second): a foot that arrives still has
#: no glide to wait for (held up, it hovered for 0.1 s).
LAND_GLIDE_LEGLEN_S = 1.0
#: A motion's foot is down (for a planned swing to land by plan) where it is supported and its
#: tip moves slower than this over the ground (leg lengths per second): a blend's flag may be on
#: while its tip still swings (3 m/s), and a horse's hind hoof stopped 0.23 m short of the
#: motion's footfall, stepped again and read as a short stance.
STILL_LEGLEN_S = 1.0

#: (LANDED_BEYOND²)
_LANDED2 = LANDED_BEYOND * LANDED_BEYOND
#: (the step's gap² over leave²)
_STEP2 = (STEP_LEGLEN / LEAVE_LEGLEN) ** 2
#: The constants the compiled twin reads (kernel_c/contacts.c's CONSTANTS), by name.
CONSTANTS = {"RISE": RISE, "LAND_AT": LAND_AT, "ASK_AFTER": ASK_AFTER, "STEP2": _STEP2,
             "LIFT_CONTACTS": LIFT_CONTACTS, "SKIM_SPEED": SKIM_LEGLEN_S / CONTACT_LEGLEN,
             "SKIM_CONTACTS": SKIM_CONTACTS, "GLIDE_SPEED": LAND_GLIDE_LEGLEN_S / CONTACT_LEGLEN,
             "STRETCH_AHEAD": STRETCH_AHEAD_S, "LANDED2": _LANDED2,
             "STILL_SPEED": STILL_LEGLEN_S / CONTACT_LEGLEN}


@dataclass(eq=False)
class ContactsJob:
    """One step of every foot's contact as a job (ozz-animation's: plain fields by name,
    `validate()` says what is wrong before `run()`), run by numpy (`FootContacts._step`, the
    reference) or by its compiled twin (kernel_c/contacts.c, which reads `fields()` by name,
    the FootContacts state and the inputs alike, and checks each): the same job either way.

    ``ext`` (3, 4, C) the motion's tips, moved in place to where the contacts put them;
    ``stance`` (4, C) its support flags; ``swing_s`` (4, C) the time it gives each foot to its
    next touchdown; ``base`` (4, C) the ground each foot's motion stands on (the level its
    heights are measured from: `engine.stance`, `engine.ground`); ``changing`` (C,) the
    characters whose motion is changing (a gait change, concurrent actions: their swings are
    planned, the others follow the motion); ``shoulder`` (3, 4, C) the girdle joints, or None
    (no stretched-leg rule); ``kernel`` (`engine.kernel`) and ``spec`` (the terrain as it reads
    it) run it compiled."""

    feet: FootContacts
    dt: float
    ext: np.ndarray
    stance: np.ndarray
    swing_s: np.ndarray
    base: np.ndarray
    changing: np.ndarray
    terrain: object
    shoulder: np.ndarray | None = None
    kernel: object = None
    spec: tuple | None = None

    #: The inputs: name, dtype kind, shape from (legs, characters).
    INPUTS = (("ext", "f", "3"), ("stance", "b", "4"), ("swing_s", "f", "4"),
              ("base", "f", "4"), ("changing", "b", "C"), ("shoulder", "f", "3"))

    def validate(self) -> str | None:
        """What is wrong with the job (None: it can run): every array of the shape, type and
        layout the step reads, a finite step, a terrain to read."""
        c = self.feet.planted.shape[1]
        shapes = {"3": (3, 4, c), "4": (4, c), "C": (c,)}
        for name, kind, shape in self.INPUTS:
            a = getattr(self, name)
            if a is None and name == "shoulder":
                continue
            if not isinstance(a, np.ndarray):
                return f"{name} is {type(a).__name__}, not an array"
            want = np.bool_ if kind == "b" else np.float64
            if a.dtype != want or a.shape != shapes[shape] or not a.flags.c_contiguous:
                return (f"{name} is a {a.dtype} array of shape {a.shape}"
                        f"{'' if a.flags.c_contiguous else ', not contiguous'}; expected "
                        f"{np.dtype(want)} of shape {shapes[shape]}, contiguous")
        if not self.ext.flags.writeable:
            return "ext is read-only (the contacts move its tips in place)"
        if not (np.isfinite(self.dt) and self.dt >= 0.0):
            return f"the step's dt is {self.dt}"
        if not callable(self.terrain):
            return "terrain is not a height function"
        if self.kernel is not None and self.spec is None:
            return "a compiled run needs the terrain's spec (engine.kernel.terrain_spec)"
        return None

    def fields(self, ground: np.ndarray) -> dict:
        """The arrays the compiled twin reads, by name: the FootContacts state, the inputs and
        the terrain under every tip it writes (``ground``)."""
        f = self.feet._fields
        for name, _, _ in self.INPUTS:
            f[name] = getattr(self, name)
        f["tip_ground"] = ground
        return f

    def run(self, ws: Workspace) -> np.ndarray:
        """Move the tips, update the state; the planted mask (the state's array)."""
        feet = self.feet
        if self.kernel is None:
            return feet._step(ws, self)
        ground = ws("tip_ground", self.stance.shape)
        if feet._binding is None:
            feet._binding = self.kernel.binding()
        self.kernel.contacts(self.fields(ground), self.dt, feet.started, self.spec, CONSTANTS,
                             feet._binding)
        feet.tip_ground = ground
        feet.started = True
        return feet.planted


class Tips(NamedTuple):
    """The motion's tips this frame, as the contacts' decisions read them (4, C each): their
    height over the ground their stance stands on, their move since the last frame (3, 4, C;
    metres per frame), whether they are still and whether they touch (`FootContacts._tips`)."""

    clear_m: np.ndarray
    v: np.ndarray
    still: np.ndarray
    touching: np.ndarray


class FootContacts:
    """Per-foot state of a crowd (4, C): planted, footprint, swing progress and landing."""

    def __init__(self, c: int, legs: np.ndarray):
        shape = (4, c)
        self.planted = np.zeros(shape, bool)
        self.footprint = np.zeros((3,) + shape)
        self.progress = np.ones(shape)  # swing progress s (1: no swing under way)
        self.rate = np.zeros(shape)  # swing progress per second
        self.clear = CLEARANCE_LEGLEN * np.asarray(legs, float)  # (4, C)
        self.contact = CONTACT_LEGLEN * np.asarray(legs, float)
        self.clear_planned = PLANNED_CLEARANCE_LEGLEN * np.asarray(legs, float)
        self.leave2 = (LEAVE_LEGLEN * np.asarray(legs, float)) ** 2
        self.stretch2 = (STRETCH * np.asarray(legs, float)) ** 2
        self.full2 = np.asarray(legs, float) ** 2  # a leg's whole length, squared
        self.landing = np.zeros(shape, bool)  # a planned landing is under way
        self.land_from = np.zeros((3,) + shape)  # its start: x, height over the terrain, z
        self.land_v = np.zeros((3,) + shape)  # its start velocity (height rate in [1])
        self.land_u = np.zeros(shape)  # its progress (0…1)
        self.land_rate = np.zeros(shape)
        self.prev_stance = np.zeros(shape, bool)
        self.down_s = np.zeros(shape)  # time since touchdown
        self.prev_tip = np.zeros((3,) + shape)  # the motion's tips at the last frame
        self.prev_speed = np.zeros(shape)  # their ground-plane speed then (metres per frame)
        self.accel = ACCEL_LEGLEN * np.asarray(legs, float)
        self.planned = np.zeros(shape, bool)  # the swing under way is a planned one
        self.offset = np.zeros((3,) + shape)  # a following swing's start: footprint − tip
        self.prev = np.zeros((3,) + shape)  # last frame's tips, and their heights
        self.prev_h = np.zeros(shape)
        self.stepped = np.zeros(shape, bool)  # the swing under way is a step
        self.reach2 = np.full(shape, np.inf)  # a planted foot's reach² at the last frame
        # the contacts' times, each foot's (`set_leg_metres`: a small body's are shorter)
        self.min_stance = np.full(shape, MIN_STANCE_S)
        self.min_swing = np.full(shape, MIN_SWING_S)
        self.land_min = np.full(shape, LAND_MIN_S)
        self.land_max = np.full(shape, LAND_MAX_S)
        self.step_ahead = np.full(shape, STEP_AHEAD_S)
        self.started = False
        # the state arrays by name, as the compiled twin reads them (updated in place; the
        # job adds its inputs), its binding (made by the first compiled call: it keeps their
        # buffers between calls) and the crowd's job (`update`)
        self._fields = {name: getattr(self, name) for name in self._STATE}
        self._binding = None
        self._job: ContactsJob | None = None

    #: The state arrays (kernel_c/contacts.c reads them by these names).
    _STATE = ("planted", "footprint", "progress", "rate", "clear", "contact", "clear_planned",
              "leave2", "stretch2", "full2", "landing", "land_from", "land_v", "land_u", "land_rate",
              "prev_stance", "down_s", "prev_tip", "prev_speed", "accel", "planned", "offset", "prev",
              "prev_h", "stepped", "reach2", "min_stance", "min_swing", "land_min", "land_max",
              "step_ahead")

    def set_leg_metres(self, leg_m) -> None:
        """Each foot's leg length in metres (4, C): the contacts' times (MIN_STANCE_S,
        MIN_SWING_S, LAND_MIN_S, LAND_MAX_S, STEP_AHEAD_S) are those of legs of TIME_LEG_M and
        longer; a shorter leg's scale as its own time, √(leg / TIME_LEG_M) (dynamic
        similarity: a 3 cm mouse's walk swings in 0.07 s, and a 0.15 s minimum kept its feet
        down 15% of its stride instead of 60%)."""
        k = np.sqrt(np.minimum(np.asarray(leg_m, float) / TIME_LEG_M, 1.0))
        for name, base in (("min_stance", MIN_STANCE_S), ("min_swing", MIN_SWING_S),
                           ("land_min", LAND_MIN_S), ("land_max", LAND_MAX_S),
                           ("step_ahead", STEP_AHEAD_S)):
            np.multiply(k, base, out=getattr(self, name))  # in place: the job holds them

    def put_down(self, legs: np.ndarray, who: int) -> None:
        """Character ``who``'s feet ``legs`` (4,) that are in the air but no higher than the
        contact height (one just lifted) are planted again where they are: a settle holds
        their legs in stance (`Drive._begin_settle`). State only, between steps: both twins
        read it."""
        k = legs & ~self.planted[:, who] & (self.prev_h[:, who] <= self.contact[:, who])
        if not k.any():
            return
        for i in (0, 2):
            self.footprint[i, k, who] = self.prev[i, k, who]
        self.footprint[1, k, who] = self.prev[1, k, who] - self.prev_h[k, who]
        self.planted[k, who] = True
        self.landing[k, who] = self.planned[k, who] = self.stepped[k, who] = False
        self.progress[k, who] = 1.0
        self.down_s[k, who] = self.min_stance[k, who]  # (settled: its stance went on)
        self.reach2[k, who] = np.inf

    def retime(self, legs: np.ndarray, who: int, seconds: np.ndarray) -> None:
        """Character ``who``'s feet ``legs`` (4,) in a swing on the plan end it in ``seconds``
        (4,; at least LAND_MIN_S, scaled): a settle lands their legs at a pace of its own
        (`Drive._begin_settle`), which the swing's time at lift-off did not know. State only,
        between steps."""
        k = legs & ~self.planted[:, who] & ~self.landing[:, who]
        if not k.any():
            return
        left = np.maximum(np.asarray(seconds, float)[k], self.land_min[k, who])
        self.rate[k, who] = (1.0 - self.progress[k, who]) / left

    def update(self, ws: Workspace, dt: float, ext: np.ndarray, stance: np.ndarray,
               swing_s: np.ndarray, terrain, base: np.ndarray, changing: np.ndarray,
               shoulder: np.ndarray | None = None, kernel=None, spec=None) -> np.ndarray:
        """One step of every foot (`ContactsJob`, its fields named as these arguments): moves
        the tips ``ext`` in place, returns the planted mask. The crowd's job is kept from step
        to step (its fields set anew: they are the same arrays); the first step validates it
        (a wrong array is a ValueError saying which, before anything is run)."""
        job = self._job
        if job is None:
            job = self._job = ContactsJob(self, dt, ext, stance, swing_s, base, changing,
                                          terrain, shoulder, kernel, spec)
            reason = job.validate()
            if reason is not None:
                self._job = None
                raise ValueError(f"contacts: {reason}")
        else:
            job.dt, job.ext, job.stance, job.swing_s, job.base = dt, ext, stance, swing_s, base
            job.changing, job.terrain, job.shoulder, job.kernel, job.spec = (
                changing, terrain, shoulder, kernel, spec)
        return job.run(ws)

    def _step(self, ws: Workspace, job: ContactsJob) -> np.ndarray:
        """`ContactsJob.run` in numpy (the reference of kernel_c/contacts.c): every foot of the
        crowd as masks over (4, C) arrays, in a fixed order — lift-offs, swings and landings,
        touchdowns."""
        # the first call runs every branch once, so that each allocates its workspace arrays
        # then and no later step allocates (with masks that change nothing)
        warm = not self.started
        ext, shape = job.ext, job.stance.shape
        clear_m = np.subtract(ext[1], job.base, out=ws("clear_m", shape))
        tip_v = np.subtract(ext, self.prev_tip, out=ws("tip_v", ext.shape))  # × dt
        self.prev_tip[...] = ext
        tips = self._tips(ws, clear_m, tip_v, job.dt)
        self._lift_off(ws, job, tips, warm)
        height, ground, touch_h = self._move_swings(ws, job, tips, warm)
        self._touch_down(ws, job, tips, height, ground, touch_h, warm)
        self.tip_ground = ground  # the terrain under every tip, for the caller
        self.prev[...] = ext
        self.prev_h[...] = height
        self.started = True
        return self.planted

    def _lift_off(self, ws, job, tips: Tips, warm) -> None:
        """The planted feet that lift this step (``planted`` cleared, their swings begun)."""
        ext, stance, dt, shape = job.ext, job.stance, job.dt, job.stance.shape
        clear_m, tip_v = tips.clear_m, tips.v
        planted, s = self.planted, self.progress
        # Lift-off: a planted foot lifts when the motion no longer supports it and its tip has
        # left the ground (risen above the contact height, or gone LEAVE_LEGLEN from the
        # footprint): a flag that flickers during a gait change lifts nothing.
        # lifting = planted & ~stance & (clear_m > contact | |ext − footprint|² > leave²)
        lifting = np.greater(clear_m, self.contact, out=ws("lifting", shape, bool))
        gap = ws("gap", shape)
        np.subtract(ext[0], self.footprint[0], out=gap)
        np.multiply(gap, gap, out=gap)
        gap_z = np.subtract(ext[2], self.footprint[2], out=ws("gap_z", shape))
        gap += np.multiply(gap_z, gap_z, out=gap_z)
        lifting |= np.greater(gap, self.leave2, out=ws("far", shape, bool))
        # ... or its support ended after a stance of at least MIN_STANCE_S (a flag that
        # flickers on for a frame or two during a gait change lifts nothing)
        settled = np.greater_equal(self.down_s, self.min_stance, out=ws("settled", shape, bool))
        settled &= self.prev_stance
        lifting |= settled
        lifting &= planted
        lifting &= np.logical_not(stance, out=ws("up", shape, bool))
        # ... or, still supported, the motion has left it STEP_LEGLEN behind, or will within
        # STEP_AHEAD_S: a planned step. ahead² = |ext + tip_v · STEP_AHEAD_S / dt − footprint|²
        # (ground plane); stepping = planted & stance & down_s ≥ MIN_STANCE_S &
        # max(ahead², gap²) > leave² (STEP/LEAVE)²
        frames = np.divide(self.step_ahead, max(dt, 1e-9), out=ws("ahead_frames", shape))
        ahead = ws("ahead", shape)
        along = ws("along", shape)
        for i, term in ((0, ahead), (2, along)):
            np.multiply(tip_v[i], frames, out=term)
            term += ext[i]
            term -= self.footprint[i]
            term *= term
        ahead += along
        np.maximum(ahead, gap, out=ahead)
        behind = np.multiply(self.leave2, _STEP2, out=ws("behind", shape))
        stepping = np.greater(ahead, behind, out=ws("stepping", shape, bool))
        stepping &= np.greater_equal(self.down_s, self.min_stance, out=settled)
        stepping &= stance
        stepping &= planted
        lifting |= stepping
        # ... or, its flag still on after MIN_STANCE_S, the motion's tip has risen
        # LIFT_CONTACTS contact heights and goes on rising: the motion's own lift-off
        raised = np.greater(clear_m, np.multiply(self.contact, LIFT_CONTACTS,
                                                 out=ws("raised_h", shape)),
                            out=ws("raised", shape, bool))
        raised &= np.greater(tip_v[1], 0.0, out=ws("rising", shape, bool))
        raised &= np.greater_equal(self.down_s, self.min_stance, out=settled)
        raised &= stance
        raised &= planted
        lifting |= raised
        # (a foot in the air has no reach to compare with: the first frame it is down, none)
        np.copyto(self.reach2, np.inf, where=np.logical_not(planted, out=ws("aloft", shape,
                                                                             bool)))
        if job.shoulder is not None:  # a leg stretched to its length steps, whatever the flag
            reach = np.subtract(self.footprint, job.shoulder, out=ws("reach", ext.shape))
            np.multiply(reach, reach, out=reach)
            d2 = np.add(reach[0], reach[1], out=ws("reach2", shape))
            d2 += reach[2]
            # foreseen: d2 + max(d2 − reach2 (the last frame's), 0) · STRETCH_AHEAD_S / dt
            # (a foot down since this frame has no last one: reach2 is +inf)
            ahead2 = np.subtract(d2, self.reach2, out=ws("ahead2", shape))
            np.maximum(ahead2, 0.0, out=ahead2)
            ahead2 *= STRETCH_AHEAD_S / max(dt, 1e-9)
            ahead2 += d2
            stretched = np.greater(ahead2, self.stretch2, out=ws("stretched", shape, bool))
            stretched &= planted
            # ... and stretching further, or past the leg's whole length: a foot that lands
            # within reach but stretched ahead has its body coming over it (stepping at once
            # tapped the ground and hopped 0.15 leg lengths up: a preset horse's fast trot read
            # as a gallop); one beyond reach steps at once (waiting, a captured gallop's
            # girdles dropped to reach it: trunk jumps 1.8 -> 3.3 leg lengths/s)
            growing = np.greater(d2, self.reach2, out=ws("stretching", shape, bool))
            # (beyond: on the frame it is put down with its motion's tip within STEP_LEGLEN,
            # by more than LANDED_BEYOND of its length)
            full2 = np.multiply(self.full2, _LANDED2, out=ws("full2", shape))
            later = np.isfinite(self.reach2, out=ws("later", shape, bool))
            later |= np.greater(gap, behind, out=ws("left", shape, bool))
            np.copyto(full2, self.full2, where=later)
            growing |= np.greater(d2, full2, out=ws("beyond", shape, bool))
            stretched &= growing
            np.copyto(self.reach2, d2, where=planted)
            lifting |= stretched
            # (still supported, it is a step: to the motion's tip, landing on the plan)
            stepping |= np.logical_and(stretched, stance, out=stretched)
        if warm or count(lifting):
            np.copyto(s, 0.0, where=lifting)
            r = np.maximum(job.swing_s, self.min_swing, out=ws("swing_s", shape))
            np.copyto(self.planned, np.broadcast_to(job.changing, shape), where=lifting)
            # (the motion's own lift, flagged late, follows the motion: its swing's time is not
            # known yet, a plan would land before the motion's foot does)
            raised &= np.logical_not(stepping, out=ws("not_stepping", shape, bool))
            self.planned &= np.logical_not(raised, out=raised)
            self.planned |= stepping
            np.copyto(self.stepped, stepping, where=lifting)
            if warm or count(self.planned):
                self._stretch(ws.sub("stretch"), dt, ext, tip_v, r)
            np.divide(1.0, r, out=r)
            np.copyto(self.rate, r, where=lifting)
            np.copyto(planted, False, where=lifting)
            # the gap from the motion's tip of the last frame (its lift began then): the
            # foot moves, and rises, on its first swing frame as the motion's tip did
            gap = np.subtract(self.footprint, ext, out=ws("offset", ext.shape))
            gap += tip_v
            np.subtract(tip_v[1], clear_m, out=gap[1])  # height over the terrain: from 0
            np.copyto(self.offset, gap, where=lifting)

    def _move_swings(self, ws, job, tips: Tips, warm):
        """The swinging feet's tips this step (a landing the motion no longer asks for given up;
        swings on the plan advanced, landings landing): their heights over the terrain, the
        terrain under them and the heights a touchdown is judged on."""
        ext, stance, dt, shape = job.ext, job.stance, job.dt, job.stance.shape
        clear_m, tip_v = tips.clear_m, tips.v
        # A landing begun because the motion put the foot down (a following swing's, or a
        # step's that was over) is given up when the motion lifts the foot again: the foot
        # follows the motion's swing from where it is (landing on, it touched down behind the
        # motion, for a frame, as the motion's tip went on). So is a planned landing while the
        # motion's tip rises, unflagged: the motion's foot is in the air, the foot follows it
        # and lands when the motion does (landing on, it touched down 0.2 m behind the
        # motion's tip and lifted at the motion's speed the next frame: dog_ramp's pop 14.4 ->
        # 7.9; the sweep 174 -> 218 cells of 760 against the flag's fall alone).
        resume = np.logical_or(np.logical_not(self.planned, out=ws("following", shape, bool)),
                               self.stepped, out=ws("resume", shape, bool))
        resume |= np.greater(tip_v[1], 0.0, out=ws("rising", shape, bool))
        resume &= self.landing
        resume &= np.logical_not(stance, out=ws("up", shape, bool))
        if warm or count(resume):
            self._resume(ws.sub("resume"), resume, ext, tip_v, clear_m, job.swing_s)
        swinging = np.logical_not(self.planted, out=ws("swinging", shape, bool))
        free = np.logical_not(self.landing, out=ws("free", shape, bool))
        free &= swinging  # swinging on the plan, not landing
        step = np.multiply(self.rate, dt, out=ws("step", shape))
        np.copyto(step, 0.0, where=np.logical_not(free, out=ws("fixed", shape, bool)))
        s = self.progress
        s += step
        np.minimum(s, 1.0, out=s)
        height = ws("h", shape)  # each tip's height over the terrain
        height.fill(0.0)
        ground = ws("tip_ground", shape)  # and the terrain under it
        if warm or count(swinging):
            out = self._swing(ws, ext, s, job, height, ground)
            touch_h = ws("touch_h", shape)  # the height a touchdown is judged on
            touch_h[...] = height
            self._skim(ws.sub("skim"), dt, out, s, height, ground)
            if warm or count(self.landing):
                self._land(ws.sub("land"), dt, out, height, job.terrain, ground)
            np.copyto(ext, out, where=swinging)
        else:
            touch_h = height
        return height, ground, touch_h

    def _tips(self, ws, clear_m, tip_v, dt) -> Tips:
        """The motion's tips still (under STILL_LEGLEN_S over the ground) and those touching:
        low (within the contact height) and still or stopping within the frame at their
        present deceleration (2 |v| − |v_prev| under the same): a captured pace's hind tip came
        down two frames before its flag at 4 leg lengths/s, and a foot planted there put the
        footfall early. (Each tip's speed is kept for the next frame.)"""
        shape = clear_m.shape
        speed = _ground_length(tip_v[0], tip_v[2], ws("tip_speed", shape), ws("tmp", shape))
        lim = np.multiply(self.contact, STILL_LEGLEN_S / CONTACT_LEGLEN, out=ws("lim", shape))
        lim *= dt
        still = np.less_equal(speed, lim, out=ws("still", shape, bool))
        ahead = np.multiply(speed, 2.0, out=ws("speed_ahead", shape))
        ahead -= self.prev_speed
        touching = np.less_equal(ahead, lim, out=ws("touching", shape, bool))
        touching |= still
        touching &= np.less_equal(clear_m, self.contact, out=ws("low_tip", shape, bool))
        self.prev_speed[...] = speed
        return Tips(clear_m, tip_v, still, touching)

    def _touch_down(self, ws, job, tips: Tips, height, ground, touch_h, warm) -> None:
        """The swinging feet that touch down this step (on the plan, or a landing over) or
        begin a landing; the planted feet on their footprints."""
        ext, stance, dt, shape = job.ext, job.stance, job.dt, job.stance.shape
        clear_m, tip_v, still, touching = tips
        planted, s = self.planted, self.progress
        swinging, free = ws("swinging", shape, bool), ws("free", shape, bool)
        low = np.less_equal(touch_h, self.contact, out=ws("low", shape, bool))
        done = np.greater_equal(s, 1.0 - 1e-9, out=ws("done", shape, bool))
        # Touchdown on the plan: the swing done, the tip low, the motion down or touching.
        touch = np.logical_or(touching, stance, out=ws("touch", shape, bool))
        touch &= done
        # ... or, in the second half of a following swing, the motion's tip and the foot both
        # touch: it is planted there (a captured clip's tip may come down before its flag, and
        # skim the ground the while)
        touching &= np.greater_equal(s, ASK_AFTER, out=ws("second_half", shape, bool))
        touching &= np.logical_not(self.planned, out=ws("following", shape, bool))
        touch |= touching
        touch &= low
        touch &= free
        # The motion puts down a foot its plan cannot land now: a planned landing begins.
        ask = np.logical_and(free, stance, out=ws("ask", shape, bool))
        ask &= np.logical_not(self.planned, out=ws("following", shape, bool))
        ask &= np.greater_equal(s, ASK_AFTER, out=ws("half", shape, bool))
        ask &= np.less_equal(tip_v[1], 0.0, out=ws("not_rising", shape, bool))  # (no lift)
        # A planned swing lands by plan from LAND_AT of its progress, still high, where the
        # motion's foot is down or is to come down more than LAND_MAX_S after the plan's end;
        # else it swings on to the motion's footfall (landing from LAND_AT, a horse's hind
        # hoof in a trot -> gallop change came down 0.55 m short of it and stepped again).
        # late = s ≥ LAND_AT & (down | swing_s > (1 − s) / max(rate, 1e-9) + land_max)
        # (down: supported, its tip under STILL_LEGLEN_S over the ground)
        late = np.greater_equal(s, LAND_AT, out=ws("late", shape, bool))
        after = np.subtract(1.0, s, out=ws("plan_left", shape))
        after /= np.maximum(self.rate, 1e-9, out=ws("plan_rate", shape))
        after += self.land_max
        later = np.greater(job.swing_s, after, out=ws("motion_later", shape, bool))
        down = np.logical_and(still, stance, out=ws("down", shape, bool))
        late &= np.logical_or(later, down, out=later)
        late &= self.planned
        late &= free
        late &= np.logical_not(self.stepped, out=ws("not_step", shape, bool))
        ask |= late
        # A step whose plan is over with its tip still high (the motion's tip above the
        # ground it stands on) lands by a planned landing: no touchdown waits for ever.
        over = np.logical_and(done, self.stepped, out=ws("step_over", shape, bool))
        over &= free
        over &= stance
        # ... unless its motion's tip, coming down, will touch sooner than the landing's least
        # time at its present descent: (clear_m − contact) + tip_v_y · land_min / dt > 0 lands
        # (a captured pace's fore paw was flagged 1.7 contact heights up at 1.4 m/s down, and
        # the landing put it down three frames after its motion's)
        soon = np.subtract(clear_m, self.contact, out=ws("above", shape))
        descent = np.multiply(tip_v[1], self.land_min, out=ws("descent", shape))
        descent /= max(dt, 1e-9)
        soon += descent
        over &= np.greater(soon, 0.0, out=ws("not_soon", shape, bool))
        over &= still  # (a tip flying in its blend's flagged stance: the motion brings it down)
        ask |= over
        ask &= np.logical_not(touch, out=ws("not_touch", shape, bool))
        if warm:  # nothing to land yet: the branch runs on an empty mask
            none = ws("none", shape, bool)
            none.fill(False)
            self._begin_landing(ws.sub("begin"), dt, none, ext, height)
        elif count(ask):
            self._begin_landing(ws.sub("begin"), dt, ask, ext, height)
        # Landings that are over touch down too.
        over = np.greater_equal(self.land_u, 1.0 - 1e-9, out=ws("over", shape, bool))
        over &= self.landing
        touch |= over
        if not self.started:  # the first frame: the motion's supports are down
            touch |= np.logical_and(swinging, stance, out=ws("first", shape, bool))
        if warm or count(touch):  # (touching feet are swinging: their ground is known)
            np.copyto(self.footprint[0], ext[0], where=touch)
            np.copyto(self.footprint[1], ground, where=touch)
            np.copyto(self.footprint[2], ext[2], where=touch)
            planted |= touch
            np.copyto(self.landing, False, where=touch)
            np.copyto(s, 1.0, where=touch)
        self.prev_stance[...] = stance
        self.down_s += dt
        # (the first frame's feet are in the middle of their stances: settled)
        np.copyto(self.down_s, 0.0 if self.started else self.min_stance, where=touch)
        np.copyto(ext, self.footprint, where=planted)
        np.copyto(height, 0.0, where=planted)
        np.copyto(ground, self.footprint[1], where=planted)

    def _resume(self, ws, resume, ext, tip_v, clear_m, swing_s) -> None:
        """The feet ``resume`` (landing) follow the motion's swing again from where they are
        (the last frame's tip, and its height): a following swing whose gap (from the motion's
        tip of the last frame) fades out over the time the motion gives to its next
        touchdown, starting from there (its footprint's ground-plane place)."""
        shape = resume.shape
        np.copyto(self.landing, False, where=resume)
        np.copyto(self.planned, False, where=resume)
        np.copyto(self.stepped, False, where=resume)
        np.copyto(self.progress, 0.0, where=resume)
        r = np.maximum(swing_s, self.min_swing, out=ws("swing_s", shape))
        np.copyto(self.rate, np.divide(1.0, r, out=r), where=resume)
        gap = np.subtract(self.prev, ext, out=ws("offset", ext.shape))
        gap += tip_v
        np.subtract(self.prev_h, clear_m, out=gap[1])  # the height over the terrain
        gap[1] += tip_v[1]
        np.copyto(self.offset, gap, where=resume)
        for i in (0, 2):  # where this swing starts (its lift-off's hold is about it)
            np.copyto(self.footprint[i], self.prev[i], where=resume)

    def _swing(self, ws, ext, s, job, height, ground) -> np.ndarray:
        """The swing tips (3, 4, C), their heights over the terrain into ``height``. A
        *following* swing (the motion is not changing) is the motion's own tip plus the gap
        it had at lift-off (footprint − tip), fading out by the minimum-jerk m(s): exactly
        the motion once the gap is closed, so a steady gait plays as captured. A *planned*
        swing (started during a change) goes from the footprint to the motion's tip by
        m((s − RISE)/(1 − 2·RISE)): it rises before it moves and comes down vertically. Both
        keep at least CLEARANCE_LEGLEN·sin²(πs) over the terrain."""
        base, shape = job.base, s.shape
        m = _min_jerk(s, ws("m", shape))
        keep = np.subtract(1.0, m, out=ws("keep", shape))
        out = ws("out", ext.shape)
        for i in (0, 2):  # following: ext + (1 − m) · offset
            np.multiply(self.offset[i], keep, out=out[i])
            out[i] += ext[i]
        h = np.subtract(ext[1], base, out=height)  # the motion's own clearance
        h += np.multiply(self.offset[1], keep, out=ws("term", shape))
        if not self.started or count(self.planned):
            u = np.subtract(s, RISE, out=ws("u", shape))
            u /= LAND_AT - RISE
            np.clip(u, 0.0, 1.0, out=u)
            mp = _min_jerk(u, ws("mp", shape))
            kp = np.subtract(1.0, mp, out=ws("kp", shape))
            plan = ws("plan", shape)
            for i in (0, 2):  # planned: (1 − m') · footprint + m' · ext
                np.multiply(self.footprint[i], kp, out=plan)
                plan += np.multiply(ext[i], mp, out=ws("term", shape))
                np.copyto(out[i], plan, where=self.planned)
            np.subtract(ext[1], base, out=plan)
            plan *= mp
            np.copyto(h, plan, where=self.planned)
        arc = np.multiply(s, np.pi, out=ws("arc", shape))
        np.sin(arc, out=arc)
        np.multiply(arc, arc, out=arc)
        floor = ws("floor", shape)
        floor[...] = self.clear
        np.copyto(floor, self.clear_planned, where=self.planned)
        arc *= floor
        np.maximum(h, arc, out=h)
        # In its first half a following swing leaves the ground before it moves: it rises to
        # LIFT_CONTACTS contact heights by m(s / RISE) at least (the arc keeps it at
        # SKIM_CONTACTS from s ≈ 0.22 on), and its ground-plane position goes from the
        # footprint to the following path by m((h − contact) / ((LIFT_CONTACTS − 1) contact)),
        # not before it is above the contact height: the motion's own tip may drag along the
        # ground as it lifts (a captured pace's fore paw, within 1 cm for 5 frames at 3 m/s)
        early = np.less(s, 0.5, out=ws("early", shape, bool))
        early &= np.logical_not(self.planned, out=ws("following", shape, bool))
        up = np.divide(s, RISE, out=ws("up", shape))
        np.minimum(up, 1.0, out=up)
        up = _min_jerk(up, ws("lift", shape))
        up *= self.contact
        up *= LIFT_CONTACTS
        np.copyto(h, np.maximum(h, up, out=up), where=early)
        rise = np.subtract(h, self.contact, out=ws("rise", shape))
        rise /= self.contact
        rise /= LIFT_CONTACTS - 1.0
        np.clip(rise, 0.0, 1.0, out=rise)
        g = np.multiply(rise, -2.0, out=ws("g", shape))  # 3u² − 2u³
        g += 3.0
        g *= rise
        g *= rise
        for i in (0, 2):  # footprint + (path − footprint) · g
            d = np.subtract(out[i], self.footprint[i], out=ws("d", shape))
            d *= g
            d += self.footprint[i]
            np.copyto(out[i], d, where=early)
        ground[...] = job.terrain(out[0], out[2], ws=ws.sub("terrain"))
        np.add(ground, h, out=out[1])
        return out

    def _skim(self, ws, dt, out, s, height, ground) -> None:
        """No skid into contact (in place on the swing tips ``out`` and their ``height``):
        in the second half of a swing (they end on the motion's tip: following, a step, or
        planned and not landing by plan; a landing's tip is `_land`'s), the tip keeps
        SKIM_CONTACTS contact heights × m(v / SKIM_LEGLEN_S) over the ground, v its
        ground-plane speed since the last frame, m the smoothstep of it clipped to 0…1."""
        shape = s.shape
        dx = np.subtract(out[0], self.prev[0], out=ws("dx", shape))
        dz = np.subtract(out[2], self.prev[2], out=ws("dz", shape))
        u = _ground_length(dx, dz, dx, dz)
        ref = np.multiply(self.contact, SKIM_LEGLEN_S / CONTACT_LEGLEN, out=ws("ref", shape))
        ref *= max(dt, 1e-9)
        u /= ref
        np.clip(u, 0.0, 1.0, out=u)
        skim = np.multiply(u, -2.0, out=ws("skim", shape))  # 3u² − 2u³
        skim += 3.0
        skim *= u
        skim *= u
        skim *= self.contact
        skim *= SKIM_CONTACTS
        late = np.greater_equal(s, 0.5, out=ws("late", shape, bool))
        np.copyto(height, np.maximum(height, skim, out=skim), where=late)
        np.add(ground, height, out=ws("y", shape))
        np.copyto(out[1], ws("y", shape), where=late)

    def _stretch(self, ws, dt, ext, tip_v, duration) -> None:
        """Planned swings last long enough for their travel (in place on ``duration``,
        where planned): a minimum-jerk move over D in T peaks at 5.77·D/T² of acceleration,
        so T ≥ √(5.77·D/ACCEL), D the gap from the footprint to the motion's tip plus the
        tip's travel over the predicted swing."""
        shape = duration.shape
        dz = np.subtract(ext[2], self.footprint[2], out=ws("dz", shape))
        d = _ground_length(np.subtract(ext[0], self.footprint[0], out=ws("d", shape)), dz,
                           ws("d", shape), dz)
        v = _ground_length(tip_v[0], tip_v[2], ws("v", shape), dz)
        v *= duration
        v /= max(dt, 1e-9)
        d += v
        d *= 5.77
        d /= self.accel
        np.sqrt(d, out=d)
        np.copyto(duration, np.maximum(duration, d, out=d), where=self.planned)

    def _begin_landing(self, ws, dt, ask, ext, height) -> None:
        """Landings for the feet ``ask``: from their tips now (``ext``, this frame's swing
        position) and their velocity since the last frame, over the swing's remaining time."""
        shape = ask.shape
        np.copyto(self.land_from[0], ext[0], where=ask)
        np.copyto(self.land_from[1], height, where=ask)
        np.copyto(self.land_from[2], ext[2], where=ask)
        v = ws("v", (3,) + shape)
        for i in (0, 2):
            np.subtract(ext[i], self.prev[i], out=v[i])
        np.subtract(height, self.prev_h, out=v[1])
        v /= max(dt, 1e-9)
        np.copyto(self.land_v, v, where=ask)
        rest = np.subtract(1.0, self.progress, out=ws("rest", shape))
        rest /= np.maximum(self.rate, 1e-9, out=ws("rate", shape))
        np.clip(rest, self.land_min, self.land_max, out=rest)
        np.copyto(self.land_rate, np.divide(1.0, rest, out=rest), where=ask)
        np.copyto(self.land_u, 0.0, where=ask)
        self.landing |= ask

    def _land(self, ws, dt, out, height, terrain, ground) -> None:
        """The landing tips (in ``out`` and ``height``, where landing): with T its duration
        and u its progress, ground plane p0 + v0·T·(1 − (1 − u)⁴)/4 (velocity v0 (1 − u)³),
        height h0·(2u³ − 3u² + 1) + w0·T·(u³ − 2u² + u) (a cubic Hermite to the ground
        with zero end velocity), kept above the contact height until u = 0.75."""
        shape = self.land_u.shape
        u = self.land_u
        step = np.multiply(self.land_rate, dt, out=ws("step", shape))
        np.copyto(step, 0.0, where=np.logical_not(self.landing, out=ws("idle", shape, bool)))
        u += step
        np.minimum(u, 1.0, out=u)
        span = np.divide(1.0, np.maximum(self.land_rate, 1e-9, out=ws("span", shape)),
                         out=ws("span", shape))
        u2 = np.multiply(u, u, out=ws("u2", shape))
        glide = np.subtract(1.0, u, out=ws("glide", shape))
        glide *= glide  # (1 − u)⁴ as two squarings: np.power is SIMD code on some CPUs
        glide *= glide
        np.subtract(1.0, glide, out=glide)
        glide *= span
        glide /= 4.0  # T (1 − (1 − u)⁴) / 4
        x = ws("x", (3,) + shape)
        for i in (0, 2):
            np.multiply(self.land_v[i], glide, out=x[i])
            x[i] += self.land_from[i]
        u3 = np.multiply(u2, u, out=ws("u3", shape))
        h00 = np.multiply(u3, 2.0, out=ws("h00", shape))
        h00 -= np.multiply(u2, 3.0, out=ws("tmp", shape))
        h00 += 1.0
        h10 = np.subtract(u3, np.multiply(u2, 2.0, out=ws("tmp", shape)), out=ws("h10", shape))
        h10 += u
        h10 *= span
        h = np.multiply(self.land_from[1], h00, out=ws("h", shape))
        h += np.multiply(self.land_v[1], h10, out=h10)
        # ... kept above the contact height until its last quarter (the glide is over by
        # then): h = max(h, 1.2 · contact · (1 − m((u − 0.75) / 0.25)) · g), g the smoothstep
        # of its start's ground-plane speed over LAND_GLIDE_LEGLEN_S
        late = np.subtract(u, 0.75, out=ws("late", shape))
        late /= 0.25
        np.clip(late, 0.0, 1.0, out=late)
        floor = _min_jerk(late, ws("floor", shape))
        np.subtract(1.0, floor, out=floor)
        floor *= self.contact
        floor *= 1.2
        g = _ground_length(self.land_v[0], self.land_v[2], ws("g", shape), ws("tmp", shape))
        g /= np.multiply(self.contact, LAND_GLIDE_LEGLEN_S / CONTACT_LEGLEN, out=ws("ref", shape))
        np.clip(g, 0.0, 1.0, out=g)
        m = np.multiply(g, -2.0, out=ws("m", shape))  # 3g² − 2g³
        m += 3.0
        m *= g
        m *= g
        floor *= m
        np.maximum(h, floor, out=h)
        x[1] = terrain(x[0], x[2], ws=ws.sub("terrain"))
        np.copyto(ground, x[1], where=self.landing)
        x[1] += h
        np.copyto(out, x, where=self.landing)
        np.copyto(height, h, where=self.landing)


def _ground_length(x: np.ndarray, z: np.ndarray, out: np.ndarray, tmp: np.ndarray
                   ) -> np.ndarray:
    """√(x² + z²) into ``out`` (``tmp`` a scratch array; either may be an input). Not np.hypot:
    numpy runs it (and np.power, exp, arcsin …) as SIMD code on AVX-512 CPUs, whose last bit
    differs from the C library's; + − × ÷ √ are exact everywhere, so the compiled twin
    (contacts.c) gives the same bits on every CPU."""
    np.multiply(z, z, out=tmp)
    np.multiply(x, x, out=out)
    out += tmp
    return np.sqrt(out, out=out)


def _min_jerk(s: np.ndarray, out: np.ndarray) -> np.ndarray:
    """m(s) = s³ (10 − 15 s + 6 s²), into ``out``."""
    np.multiply(s, 6.0, out=out)
    out -= 15.0
    out *= s
    out += 10.0
    out *= s
    out *= s
    out *= s
    return out
