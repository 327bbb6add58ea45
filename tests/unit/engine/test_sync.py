"""Synchronization: MKM's biped ⊕ relation (the reference), quadruped gait transitions through
generated support states, and time warping without a speed jump."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mkmquad_cli.engine.sync import (
    FORE,
    FS,
    HIND,
    BipedMotion,
    combined_states,
    entry_state,
    oplus,
    plan_transition,
    support_intervals,
    synchronize,
    warp_speed,
)
from mkmquad_cli.gait.automata import canonical_automaton, canonical_cycle
from mkmquad_cli.pipelines.classify import classify_table

ALL = list(FS)


def test_oplus_is_the_table_of_the_report():
    assert oplus(FS.DS, FS.RS) == FS.RS and oplus(FS.RS, FS.LS) == FS.ERR
    assert oplus(FS.LS, FS.LS) == FS.LS and oplus(FS.ERR, FS.NONE) == FS.NONE
    for a, b in itertools.product(ALL, ALL):
        assert oplus(a, b) == oplus(b, a)  # commutative
    for a, b, c in itertools.product(ALL, ALL, ALL):
        assert oplus(oplus(a, b), c) == oplus(a, oplus(b, c))  # associative
    for a in ALL:
        assert oplus(FS.DS, a) == a  # DS is neutral
        assert oplus(FS.NONE, a) == FS.NONE  # flight absorbs


def walker(offset_s=0.0, step_s=0.5, double_s=0.1, priority=1.0):
    return BipedMotion([(FS.DS, double_s), (FS.RS, step_s), (FS.DS, double_s), (FS.LS, step_s)],
                       priority=priority, start_s=offset_s)


def test_synchronized_walkers_never_conflict_and_the_lower_priority_waits():
    motions = [walker(priority=2.0), walker(offset_s=0.05, step_s=0.37, priority=1.0)]
    played = synchronize(motions, horizon_s=20.0)
    t = np.arange(0.0, 19.9, 0.001)
    assert not np.any(combined_states(motions, played, t) == FS.ERR)
    assert played[1].extended_s > 0  # phases were extended to stay compatible
    # Unsynchronized, the same two motions do conflict.
    raw = [walker(priority=2.0), walker(offset_s=0.05, step_s=0.37)]
    free = [synchronize([m], 20.0)[0] for m in raw]
    assert np.any(combined_states(raw, free, t) == FS.ERR)


def test_a_new_motion_waits_for_a_compatible_first_phase():
    a = walker(step_s=1.0, double_s=0.2)  # right support from 0.2 s to 1.2 s
    b = BipedMotion([(FS.LS, 0.3), (FS.DS, 0.3)], start_s=0.5, cyclic=False)
    played = synchronize([a, b], horizon_s=5.0)
    assert played[1].started_s == pytest.approx(1.2)  # not during a's right support


def timeline(a, b, fps=120.0, cycles=4, period_a=1.0, period_b=0.6):
    """Footfalls of `cycles` strides of gait a, the planned transition, more strides of b."""
    states, durs = [], []
    for _ in range(cycles):
        for s, d in canonical_cycle(a):
            states.append(s)
            durs.append(d * period_a)
    tr = plan_transition(a, b, 0.0, period_a, period_b)
    states += list(tr.states)
    durs += list(tr.durations_s)
    resume = (tr.resume + len(canonical_cycle(b))) % len(canonical_cycle(b))
    cyc = canonical_cycle(b)
    for k in range(cycles * len(cyc)):
        s, d = cyc[(resume + k) % len(cyc)]
        if s == states[-1]:
            continue
        states.append(s)
        durs.append(d * period_b)
    return tr, support_intervals(states, durs, fps), fps


CHAIN = ["walk", "trot", "rotary_gallop", "trot", "walk"]


def follows(seq, cycle) -> bool:
    """Whether ``seq`` runs along the cyclic ``cycle`` from some state on."""
    n = len(cycle)
    return any(all(seq[i] == cycle[(k + i) % n] for i in range(len(seq))) for k in range(n))


@pytest.mark.parametrize("a,b", list(zip(CHAIN[:-1], CHAIN[1:], strict=True)))
def test_transitions_follow_the_automata(a, b):
    tr = plan_transition(a, b, 0.3, 1.0, 0.7)
    old, new = canonical_automaton(a), canonical_automaton(b)
    assert all(x != y for x, y in zip(tr.states[:-1], tr.states[1:], strict=True))
    first_generated = tr.transitional[0] if tr.transitional else None
    # Before the change: the old automaton's own successions.
    upto = first_generated if first_generated is not None else len(tr.states) - len(new.cycle)
    assert follows(tr.states[:upto], old.cycle), tr.names()
    # After: the new automaton, in its order (a whole cycle, less a state merged at the seam).
    assert follows(tr.states[-(len(new.cycle) - 1):], new.cycle), tr.names()
    # (the same state may close the old gait and open the new one: a trot lands in a walk state)
    assert tr.leave <= tr.enter and tr.states[tr.enter] in new.cycle
    if tr.kind == "speed_up":
        assert tr.states[tr.enter] == canonical_cycle(b)[entry_state(b)][0]
    if tr.kind == "speed_up":  # the break: a single forelimb down before leaving
        brk = tr.states[(first_generated or upto) - 1]
        assert bin(brk & FORE).count("1") == 1
        if b == "rotary_gallop":  # entered by the push-off: both hind feet down
            assert canonical_cycle(b)[entry_state(b)][0] == HIND
            assert HIND in tr.states[upto:]
    else:  # slowing down leaves the fast gait through its landing (hind feet down)
        landing = max(canonical_cycle(a), key=lambda sd: (bin(sd[0] & HIND).count("1"), sd[1]))
        assert landing[0] in tr.states


@pytest.mark.parametrize("a,b", list(zip(CHAIN[:-1], CHAIN[1:], strict=True)))
def test_classify_sees_gait_a_then_gait_b(a, b):
    _, intervals, fps = timeline(a, b)
    bouts = classify_table(intervals, fps).bouts
    assert bouts and bouts[0].gait == a and bouts[-1].gait == b, [x.gait for x in bouts]


def test_time_warping_keeps_speed_continuous():
    t = np.linspace(0, 3, 301)
    speed = 1.0 + 0.3 * np.sin(2 * np.pi * t)
    before, phase, after = speed[:100], speed[100:150], speed[150:]
    stretched = warp_speed(before, phase, after, 80)
    joined = np.concatenate([before, stretched, after])
    natural = np.abs(np.diff(speed)).max()
    assert np.abs(np.diff(joined)).max() <= 1.05 * natural  # no jump at either seam
    assert stretched.min() >= speed[98:152].min() - 1e-12  # bounded by the original
    assert stretched.max() <= speed[98:152].max() + 1e-12
