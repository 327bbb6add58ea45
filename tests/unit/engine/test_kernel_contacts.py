"""The compiled contacts (engine/kernel_c/contacts.c) against their numpy reference,
`FootContacts.update`: the tips, the planted mask, the terrain under every tip and every state
array the same (decisions exactly, values within TOL), in the benchmark's scene
(tests/engine_twins.py) and on hand-made inputs that reach every branch (each lift-off rule,
planned and following swings and landings, a landing given up, the touchdown on the plan, the
first frame)."""

from __future__ import annotations

import numpy as np
import pytest
from engine_twins import Twins, needs_kernel, terrains
from tiers import tiered

from mkmquad_cli.core.workspace import Workspace
from mkmquad_cli.engine import kernel
from mkmquad_cli.engine.contacts import (
    _STEP2,
    CONSTANTS,
    LIFT_CONTACTS,
    ContactsJob,
    FootContacts,
)

pytestmark = needs_kernel
DT = 1.0 / 60.0


#: How far the compiled contacts may differ from numpy's, relative to the value (or 1): both do
#: the same + − × ÷ √ in the same order, and call sin, which numpy may run as SIMD code of its
#: own on some CPUs (its last bit then differs from the C library's; on the CPUs measured, AVX2
#: and AVX-512, it does not and the two are the same bits). Every decision is compared exactly.
TOL = 1e-12


def assert_close(a: np.ndarray, b: np.ndarray, what: str) -> None:
    """``a`` (compiled) is ``b`` (numpy): the same dtype, shape and NaNs; decisions (bool,
    int) the same, floats within TOL."""
    assert a.dtype == b.dtype and a.shape == b.shape, what
    if a.dtype.kind == "f":
        np.testing.assert_allclose(a, b, rtol=TOL, atol=TOL, err_msg=what)
    else:
        assert np.array_equal(a, b), what


def assert_same(fc: FootContacts, fn: FootContacts, what: str) -> None:
    """Every state array of the compiled side ``fc`` equal to numpy's ``fn`` (`assert_close`)."""
    for name in FootContacts._STATE + ("tip_ground",):
        assert_close(getattr(fc, name), getattr(fn, name), f"{what}: {name} differs")
    assert fc.started == fn.started


def far_step(fn: FootContacts, ext, dt) -> np.ndarray:
    """The feet the motion has left STEP_LEGLEN behind, or will within STEP_AHEAD_S (before
    the update)."""
    ahead = ext + (ext - fn.prev_tip) * (fn.step_ahead / max(dt, 1e-9))
    gap = [(p[0] - fn.footprint[0]) ** 2 + (p[2] - fn.footprint[2]) ** 2 for p in (ext, ahead)]
    return np.maximum(*gap) > fn.leave2 * _STEP2


class Events:
    """What the numpy side's feet did at each call (counted over a run)."""

    KINDS = ("lift high", "lift far", "lift settled", "lift stretched", "step", "lift raised",
             "planned swing", "following swing", "planned landing", "following landing",
             "step over, landing", "landing given up", "landing over", "touchdown on the plan",
             "step on the plan", "first frame")

    def __init__(self):
        self.n = dict.fromkeys(self.KINDS, 0)

    def around(self, fn: FootContacts, update, *args):
        """``update(*args)`` (fn's update and its arguments), counting what each foot did."""
        _, _, ext, stance, _, _, base, _, shoulder = args[:9]
        shoulder = np.inf if shoulder is None else shoulder  # (no stretch rule)
        started, planted, landing = fn.started, fn.planted.copy(), fn.landing.copy()
        high = ext[1] - base > fn.contact
        far = (ext[0] - fn.footprint[0]) ** 2 + (ext[2] - fn.footprint[2]) ** 2 > fn.leave2
        settled = (fn.down_s >= fn.min_stance) & fn.prev_stance
        stretched = ((fn.footprint - shoulder) ** 2).sum(axis=0) > fn.stretch2
        behind = far_step(fn, ext, args[1]) & (fn.down_s >= fn.min_stance)
        rising = (ext[1] - base > fn.contact * LIFT_CONTACTS) & (ext[1] > fn.prev_tip[1])
        stepped = fn.stepped.copy()
        out = update(*args)
        lifted = planted & ~fn.planted
        up = lifted & ~stance
        n = self.n
        n["lift high"] += np.sum(up & high)
        n["lift far"] += np.sum(up & far & ~high)
        n["lift settled"] += np.sum(up & settled & ~high & ~far)
        n["lift stretched"] += np.sum(lifted & stretched & stance & ~behind)
        n["step"] += np.sum(lifted & stance & behind)
        n["lift raised"] += np.sum(lifted & stance & rising & settled & ~stretched & ~behind)
        n["planned swing"] += np.sum(lifted & fn.planned)
        n["following swing"] += np.sum(lifted & ~fn.planned)
        begun = ~landing & fn.landing
        n["planned landing"] += np.sum(begun & fn.planned & ~fn.stepped)
        n["following landing"] += np.sum(begun & ~fn.planned)
        n["step over, landing"] += np.sum(begun & fn.stepped)
        n["landing given up"] += np.sum(landing & ~fn.landing & ~fn.planted)
        down = ~planted & fn.planted
        if not started:
            n["first frame"] += np.sum(down)
        else:
            n["landing over"] += np.sum(down & landing)
            n["touchdown on the plan"] += np.sum(down & ~landing)
            n["step on the plan"] += np.sum(down & stepped)
        return out


def gait_inputs(c: int, frames: int, terrain, seed: int):
    """Per frame the motion's tips (3, 4, c), support flags, time to touchdown, the terrain
    under the roots, the changing flags and the shoulders: a gait of unit legs whose stride
    fits its stance at some characters and slides at others, supports that flicker on late in
    some swings or end late (the tip already rising), stances held above the ground the feet
    stand on at some feet, stances with no flag at all now and then at some characters, the
    ground of each foot's stance a little off the root's,
    shoulders low enough that some legs stretch, and motions that change."""
    rng = np.random.default_rng(seed)
    freq = rng.uniform(0.8, 2.0, c)  # strides per second
    duty = rng.uniform(0.4, 0.75, c)
    stride = rng.uniform(0.3, 0.9, c)
    speed = stride * freq / duty * rng.choice([1.0, 1.0, 0.6, 1.5], c)  # 1: no slide
    lift = rng.uniform(0.0, 0.3, c)  # the swing's height (0: a shuffle, flat on the ground)
    shoulder_h = rng.uniform(0.85, 1.0, c)
    offset = rng.uniform(0, 1, (4, c))
    hip = np.array([0.5, 0.5, -0.5, -0.5])[:, None] * np.ones(c)
    side = np.array([0.2, -0.2, 0.2, -0.2])[:, None] * np.ones(c)
    z0 = rng.uniform(0, 20, c)
    x0 = rng.uniform(0, 10, c)
    level = rng.uniform(-0.01, 0.01, (4, c))  # each foot's stance height (engine.stance)
    hover = np.where(rng.random((4, c)) < 0.3, 0.05, 0.0)  # a stance tip held up
    late = np.where(np.arange(c) % 4 == 2, 0.08, 0.0)  # flags ending this share late
    for f in range(frames):
        t = f * DT
        phi = (t * freq + offset) % 1.0
        stance = phi < duty
        # supports flickering on (for 1 to 3 frames) late in a swing, at some characters
        flicker = (~stance & ((phi - duty) / (1 - duty) > 0.55) & (rng.random((4, c)) < 0.15)
                   & (np.arange(c) % 3 == 0))
        stance = stance | flicker | ((phi >= duty) & (phi < duty + late))
        # a stance with no flag at all now and then, at some characters (a tip down and still
        # plants the foot; with no flag, a shuffling tip's foot lifts as it goes far)
        stride_no = np.floor(t * freq + offset).astype(int)
        unflagged = ((stride_no * 7 + np.arange(4)[:, None]) % 5 == 0) & (np.arange(c) % 6 == 5)
        stance &= ~unflagged
        saw = np.where(phi < duty, 0.5 - phi / duty, -0.5 + (phi - duty) / (1 - duty))
        root_x = x0 + speed * t
        ext = np.empty((3, 4, c))
        ext[0] = root_x + hip + stride * saw
        ext[2] = z0 + side + 0.02 * np.sin(7 * t + offset)
        swing_u = np.clip((phi - duty) / (1 - duty), 0, 1)
        base = terrain(root_x, z0) + level
        ext[1] = base + np.where(phi < duty, hover, lift * np.sin(np.pi * swing_u) ** 2)
        swing_s = (1.0 - phi) / freq
        changing = (np.arange(c) % 2 == 1) & ((t * 0.7 + z0) % 2.0 < 1.2)
        shoulder = np.stack(np.broadcast_arrays(root_x + hip, base + shoulder_h, z0 + side))
        base = np.ascontiguousarray(base)
        yield ext, stance, swing_s, base, changing, shoulder


@pytest.mark.parametrize("name", tiered(sorted(terrains()), fast=1))
def test_update_on_hand_made_inputs_reaches_every_branch_and_agrees(name):
    terrain = terrains()[name]
    spec, k = kernel.terrain_spec(terrain), kernel.load()
    c = 24
    legs = np.random.default_rng(1).uniform(0.9, 1.1, (4, c))
    fn, fc = FootContacts(c, legs), FootContacts(c, legs)
    for feet_ in (fn, fc):  # a quarter of the characters small: times of their own
        feet_.set_leg_metres(legs * np.where(np.arange(c) % 4 == 3, 0.12, 1.0))
    wn, wc, events = Workspace(), Workspace(), Events()
    for f, (ext, stance, swing_s, base, changing, shoulder) in enumerate(
            gait_inputs(c, 600, terrain, seed=3)):
        shoulder = None if f % 50 == 7 else shoulder  # some frames without the stretch rule
        en, ec = ext.copy(), ext.copy()
        pn = events.around(fn, fn.update, wn, DT, en, stance, swing_s, terrain, base, changing,
                           shoulder)
        pc = fc.update(wc, DT, ec, stance, swing_s, terrain, base, changing, shoulder, k, spec)
        assert pc is fc.planted and np.array_equal(pc, pn), f
        assert_close(ec, en, f"frame {f}: the tips differ")
        assert_same(fc, fn, f"frame {f}")
    missed = [kind for kind, n in events.n.items() if n == 0]
    assert not missed, events.n


def test_a_wrong_call_is_a_python_error():
    """The compiled stage reads the job's fields by name: a missing, misnamed, mis-sized,
    mistyped or non-contiguous one is a Python error naming it, never a crash (and a bound
    array replaced by a wrong one too)."""
    c = 3
    fc = FootContacts(c, np.ones((4, c)))
    spec, k = kernel.terrain_spec(terrains()["flat"]), kernel.load()
    job = ContactsJob(fc, DT, np.zeros((3, 4, c)), np.zeros((4, c), bool), np.zeros((4, c)),
                      np.zeros((4, c)), np.zeros(c, bool), terrains()["flat"], None, k, spec)
    assert job.validate() is None
    fields = dict(job.fields(np.zeros((4, c))))
    binding = k.binding()
    k.contacts(fields, DT, False, spec, CONSTANTS)
    k.contacts(fields, DT, False, spec, CONSTANTS, binding)
    for name, bad in (("ext", np.zeros((3, 4, c + 1))), ("stance", np.zeros((4, c))),
                      ("changing", np.zeros((3, 4))), ("tip_ground", np.zeros((4, c))[:, ::-1]),
                      ("planted", np.zeros((4, c))), ("progress", np.zeros((4, c), bool)),
                      ("progress", "x"), ("shoulder", np.zeros((3, 4, c), bool))):
        wrong = dict(fields, **{name: bad})
        for b in (None, binding):  # (a bound array replaced by a wrong one too)
            with pytest.raises((ValueError, TypeError), match=f"'{name}'|{name}"):
                k.contacts(wrong, DT, False, spec, CONSTANTS, b)
    for name in ("base", "stepped"):
        with pytest.raises(ValueError, match=f"no field '{name}'"):
            k.contacts({n: a for n, a in fields.items() if n != name}, DT, False, spec,
                       CONSTANTS)
    with pytest.raises(ValueError, match="no constant 'RISE'"):
        k.contacts(fields, DT, False, spec, {n: v for n, v in CONSTANTS.items() if n != "RISE"})
    with pytest.raises(TypeError):
        k.contacts(tuple(fields.values()), DT, False, spec, CONSTANTS)
    k.contacts(fields, DT, False, spec, CONSTANTS, binding)  # (the binding still serves)


def test_a_job_says_what_is_wrong_before_it_runs():
    c = 2
    fc = FootContacts(c, np.ones((4, c)))
    flat = terrains()["flat"]

    def job(**change):
        args = dict(dt=DT, ext=np.zeros((3, 4, c)), stance=np.zeros((4, c), bool),
                    swing_s=np.zeros((4, c)), base=np.zeros((4, c)), changing=np.zeros(c, bool),
                    terrain=flat)
        args.update(change)
        return ContactsJob(fc, **args)

    assert job().validate() is None
    assert "stance" in job(stance=np.zeros((4, c))).validate()
    assert "base" in job(base=np.zeros(c)).validate()
    assert "not contiguous" in job(ext=np.zeros((3, 4, 2 * c))[:, :, ::2]).validate()
    frozen = np.zeros((3, 4, c))
    frozen.flags.writeable = False
    assert "read-only" in job(ext=frozen).validate()
    assert "dt" in job(dt=float("nan")).validate()
    assert "spec" in job(kernel=object()).validate()
    with pytest.raises(ValueError, match="contacts: stance"):
        fc.update(Workspace(), DT, np.zeros((3, 4, c)), np.zeros((4, c)), np.zeros((4, c)),
                  flat, np.zeros((4, c)), np.zeros(c, bool))


def _compared_run(count, terrain, actions, steps, seed=0):
    """Step the twins; the numpy crowd's contacts updated by numpy, and a compiled twin of
    them fed the same inputs (so that this stage alone is compared), their outputs compared
    at each step; the events counted. The compiled crowd's feet stay those of numpy's."""
    tw = Twins(count, terrain, seed=seed, actions=actions)
    fn, events = tw.n.contacts, Events()
    fc = FootContacts(count, tw.n.upper + tw.n.distal)
    k, spec, wc = kernel.load(), tw.n._terrain_spec, Workspace()
    update = fn.update

    def both(ws, dt, ext, stance, swing_s, terrain, base, changing, shoulder, *_):
        ext_c = ext.copy()
        planted = events.around(fn, update, ws, dt, ext, stance, swing_s, terrain, base,
                                changing, shoulder)
        fc.update(wc, dt, ext_c, stance, swing_s, terrain, base, changing, shoulder, k, spec)
        assert_close(ext_c, ext, f"step {tw.f}: the tips differ")
        assert_same(fc, fn, f"step {tw.f}")
        return planted

    fn.update = both
    size = tw.n.size.max()
    for _ in range(steps):
        a, b = tw.step()
        np.testing.assert_allclose(a.extremity, b.extremity, rtol=0, atol=1e-9 * size)
    return events.n


@pytest.mark.parametrize("name, count, actions", tiered(
    [(name, count, actions) for name in sorted(terrains())
     for count, actions in [(1, False), (1, True), (30, True), (30, False)]], fast=4))
def test_the_compiled_contacts_step_the_crowd_as_numpy(name, count, actions):
    n = _compared_run(count, name, actions, 160, seed=count)
    if count == 1:  # (its one motion changes, or not: with actions, no landing)
        assert n["first frame"] and n["touchdown on the plan"], n
        assert actions or n["landing over"], n
    else:  # every branch but the stretched leg, the far tip, the late flag, the step over
        # with its tip high and the planned landing (the hand-made inputs reach them: the
        # synthetic loops' flags end as their tips lift, and their stances stand on the
        # ground; a step takes most of the far ones while the motion still supports the foot;
        # a planned swing of theirs swings on to its motion's footfall, which comes soon)
        rare = ("lift stretched", "lift far", "lift raised", "step over, landing",
                "planned landing")
        assert all(v for kind, v in n.items() if kind not in rare), n
