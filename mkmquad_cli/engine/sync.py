"""Synchronization of motions (MISSION.md §1 "Animation", §2 "Synchronization"); docs/engine.md.

* **Biped reference** (MKM): support states FS = {DS, RS, LS, Err, ∅} and the commutative,
  associative relation ⊕. Motions are played side by side phase by phase; at each phase end the
  motions that reach it advance in priority order, each only if its next phase ⊕ the phases the
  others are in is not Err; otherwise it keeps its current phase (the phase is *extended*). A
  motion that starts later joins at the first phase boundary where its first phase is compatible
  (*delayed start*).
* **Quadruped** (MKM-quad): a gait is a cyclic automaton of the 16 support states. A gait change
  is not a blend but a generated sequence of transitional states (`plan_transition`).
* **Time warping**: a phase stretched to a new duration gets its speed curve rebuilt by a
  cardinal spline whose ends meet the neighbouring phases in value and slope (`warp_speed`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from ..core.gait_types import STATE_BITS, state_name
from ..core.limbs import LIMBS
from ..core.vocabulary import gaits
from ..gait.automata import canonical_cycle as _canonical_cycle

# --------------------------------------------------------------------------- biped reference


class FS(IntEnum):
    """Biped support states: double, right, left support, error, flight (∅)."""

    DS = 0
    RS = 1
    LS = 2
    ERR = 3
    NONE = 4


#: MKM's ⊕ table (rows and columns in FS order).
OPLUS = np.array([
    # DS       RS       LS       Err      ∅
    [FS.DS, FS.RS, FS.LS, FS.ERR, FS.NONE],    # DS
    [FS.RS, FS.RS, FS.ERR, FS.ERR, FS.NONE],   # RS
    [FS.LS, FS.ERR, FS.LS, FS.ERR, FS.NONE],   # LS
    [FS.ERR, FS.ERR, FS.ERR, FS.ERR, FS.NONE],  # Err
    [FS.NONE, FS.NONE, FS.NONE, FS.NONE, FS.NONE],  # ∅
], dtype=np.int8)


def oplus(*states: FS) -> FS:
    """⊕ of any number of states (the relation is commutative and associative)."""
    out = FS.DS  # the neutral element
    for s in states:
        out = FS(OPLUS[out, s])
    return out


@dataclass
class BipedMotion:
    """A motion as its phases: support states and durations (s). ``cyclic`` motions repeat;
    a non-cyclic one stays in its last phase once it has played it."""

    phases: list[tuple[FS, float]]
    priority: float = 1.0
    cyclic: bool = True
    start_s: float = 0.0


@dataclass
class Played:
    """What one motion did: (phase index, start, end) in scenario time, and the time added to
    its phases by extensions."""

    phases: list[tuple[int, float, float]] = field(default_factory=list)
    extended_s: float = 0.0
    started_s: float | None = None


def synchronize(motions: list[BipedMotion], horizon_s: float) -> list[Played]:
    """Play the motions together until ``horizon_s`` (see the module doc). Each motion keeps its
    phase durations except where it must wait: the combined state never becomes Err."""
    n = len(motions)
    order = sorted(range(n), key=lambda m: -motions[m].priority)
    played = [Played() for _ in motions]
    index = [-1] * n  # -1: not started
    began = [0.0] * n  # when the current phase began
    due = [m.start_s for m in motions]  # when the motion wants its next phase
    t = 0.0
    guard = 0
    while t < horizon_s and guard < 100000:
        guard += 1
        t = min(d for d in due)
        if t >= horizon_s:
            break
        for m in order:
            if due[m] > t + 1e-12:
                continue
            mo = motions[m]
            nxt = index[m] + 1
            if nxt >= len(mo.phases):
                nxt = 0 if mo.cyclic else len(mo.phases) - 1
            others = [motions[o].phases[index[o]][0] for o in range(n)
                      if o != m and index[o] >= 0]
            if oplus(mo.phases[nxt][0], *others) == FS.ERR:
                # Wait for the next boundary of another motion (the current phase is extended;
                # a motion not started yet waits to start: the delayed start).
                later = [due[o] for o in range(n) if o != m and due[o] > t + 1e-12]
                wait = (min(later) if later else t + 1e-3) - t
                due[m] = t + wait
                if index[m] >= 0:
                    played[m].extended_s += wait
                continue
            if index[m] >= 0:
                played[m].phases.append((index[m], began[m], t))
            else:
                played[m].started_s = t
            index[m], began[m] = nxt, t
            due[m] = t + mo.phases[nxt][1]
    for m in range(n):
        if index[m] >= 0:
            played[m].phases.append((index[m], began[m], min(horizon_s, due[m])))
    return played


def combined_states(motions: list[BipedMotion], played: list[Played], times: np.ndarray
                    ) -> np.ndarray:
    """The ⊕ of every motion's state at each time (motions not started yet count as DS)."""
    out = np.full(len(times), FS.DS, dtype=np.int8)
    for mo, pl in zip(motions, played, strict=True):
        state = np.full(len(times), FS.DS, dtype=np.int8)
        for i, a, b in pl.phases:
            state[(times >= a) & (times < b)] = mo.phases[i][0]
        out = OPLUS[out, state]
    return out


# --------------------------------------------------------------------------- quadruped gaits

@functools.cache
def canonical_cycle(gait: str) -> tuple[tuple[int, float], ...]:
    """`gait.automata.canonical_cycle`, computed once per gait (a gait command asks for it
    three times: it was two thirds of a command's time)."""
    return tuple(_canonical_cycle(gait))


FORE = STATE_BITS["LF"] | STATE_BITS["RF"]
HIND = STATE_BITS["LH"] | STATE_BITS["RH"]


def speed_index(gait: str) -> float:
    """The vocabulary's typical speed of a gait (stride in leg lengths over period per √m):
    what orders gaits from slow to fast."""
    ex = gaits()[gait].example
    return ex.stride_leglen / ex.period_s_per_sqrt_m


def _count(mask: int, part: int) -> int:
    return bin(mask & part).count("1")


@dataclass(frozen=True)
class Transition:
    """A gait change as support states with durations (s): the end of the old gait up to the
    break/exit state, the transitional states, then the new gait from ``resume``."""

    from_gait: str
    to_gait: str
    kind: str  # speed_up | slow_down
    states: tuple[int, ...]
    durations_s: tuple[float, ...]
    transitional: tuple[int, ...]  # indices into states of the generated (non-gait) states
    resume: int  # index in the new gait's canonical cycle where it continues
    leave: int  # index into states of the old gait's last state (its break or exit state)
    enter: int  # index into states of the new gait's first state (its entry state)

    def names(self) -> list[str]:
        return [state_name(s) for s in self.states]


def entry_state(gait: str) -> int:
    """Index in ``gait``'s cycle of its entry state from a slower gait: the push-off, the state
    with the most hind feet and the fewest fore feet down (a gallop's LH+RH)."""
    cyc = canonical_cycle(gait)
    return max(range(len(cyc)), key=lambda i: (_count(cyc[i][0], HIND), -_count(cyc[i][0], FORE),
                                              -i))


def exit_state(gait: str) -> int:
    """Index in ``gait``'s cycle of its exit state toward a slower gait: the landing, the state
    with the most hind feet down (a gallop lands on its hind feet), the longest on ties."""
    cyc = canonical_cycle(gait)
    return max(range(len(cyc)), key=lambda i: (_count(cyc[i][0], HIND), cyc[i][1], -i))


@functools.lru_cache(maxsize=4096)  # a crowd's commands repeat (motion pairs × frames)
def plan_transition(from_gait: str, to_gait: str, phase: float, period_from_s: float,
                    period_to_s: float) -> Transition:
    """The support states from ``phase`` (fraction of the old gait's stride) into the new gait.

    Speeding up (the new gait is faster, `speed_index`): keep the old automaton to its next
    *break point*, a state with exactly one fore foot down; lift the feet the new gait's entry
    state does not use; put the entry state's feet down while that forelimb is still down; then
    the new automaton from its entry state. Slowing down: keep the old gait to its *exit* state
    (the landing); then the new gait from its state closest to it (most feet in common), through
    their common feet when they differ. Transitional states last the mean of the old and new
    gaits' mean state durations."""
    old, new = canonical_cycle(from_gait), canonical_cycle(to_gait)
    starts = np.cumsum([0.0] + [d for _, d in old])[:-1]
    i0 = int(np.searchsorted(starts, phase % 1.0, side="right") - 1)
    states: list[int] = []
    durations: list[float] = []

    def old_until(stop) -> int:
        """Old-gait states from the current one until ``stop(state)``; returns its index."""
        i = i0
        first = True
        for _ in range(2 * len(old) + 1):
            s, d = old[i % len(old)]
            rest = (starts[i % len(old)] + d - phase % 1.0) if first else d
            states.append(s)
            durations.append(max(rest, 0.0) * period_from_s)
            if stop(s) and not first:
                return i % len(old)
            first = False
            i += 1
        return i % len(old)

    step = 0.5 * (period_from_s / len(old) + period_to_s / len(new))
    transitional: list[int] = []

    def add(s: int) -> None:
        if s != states[-1]:
            transitional.append(len(states))
            states.append(s)
            durations.append(step)

    if speed_index(to_gait) >= speed_index(from_gait):
        kind = "speed_up"
        singles = [st for st, _ in old if _count(st, FORE) == 1]
        # A gait without a single-forelimb state (bound, pronk) breaks on its landing instead.
        target = set(singles) if singles else {old[exit_state(from_gait)][0]}
        old_until(lambda st: st in target)
        brk = states[-1]
        fore = brk & FORE
        e = entry_state(to_gait)
        entry = new[e][0]
        leave = len(states) - 1
        add(brk & (entry | fore))  # lift what the new gait's entry does not use
        add(entry | fore)  # put the entry state's feet down, the forelimb still down
        if states[-1] != entry:  # then the new automaton, from its entry state
            states.append(entry)
            durations.append(new[e][1] * period_to_s)
        enter = len(states) - 1
        resume = (e + 1) % len(new)
    else:
        kind = "slow_down"
        x = exit_state(from_gait)
        old_until(lambda st: st == old[x][0])
        landing = states[-1]
        leave = len(states) - 1
        e = max(range(len(new)), key=lambda i: (4 - bin(new[i][0] ^ landing).count("1"), -i))
        common = landing & new[e][0]
        if common and common not in (landing, new[e][0]):
            add(common)  # lift the feet the new state does not have, then put its own down
        resume = e
        enter = len(states) if new[e][0] != states[-1] else len(states) - 1
    for k in range(len(new)):  # one whole cycle of the new gait
        s, d = new[(resume + k) % len(new)]
        if s == states[-1]:  # the old gait ends in the state the new one starts with
            durations[-1] = d * period_to_s  # one state, on the new gait's timing
            continue
        states.append(s)
        durations.append(d * period_to_s)
    return Transition(from_gait, to_gait, kind, tuple(states), tuple(durations),
                      tuple(transitional), resume, leave, enter)


def support_intervals(states: list[int], durations_s: list[float], fps: float
                      ) -> dict[str, list[tuple[int, int]]]:
    """Per limb, the half-open stance intervals (frames) of a timed state sequence."""
    edges = np.round(np.cumsum([0.0] + list(durations_s)) * fps).astype(int)
    n = int(edges[-1])
    down = {k: np.zeros(n, bool) for k in LIMBS}
    for s, a, b in zip(states, edges[:-1], edges[1:], strict=True):
        for k in LIMBS:
            if s & STATE_BITS[k]:
                down[k][a:b] = True
    from ..core.intervals import run_list

    return {k: [tuple(iv) for iv in run_list(down[k])] for k in LIMBS}


# --------------------------------------------------------------------------- time warping


def warp_speed(before: np.ndarray, phase: np.ndarray, after: np.ndarray, new_length: int,
               tension: float = 0.0) -> np.ndarray:
    """The speed curve of a phase stretched (or shrunk) to ``new_length`` samples.

    ``phase`` holds its samples at the old timing, ``before``/``after`` at least two samples of
    the neighbouring phases. The new curve is a cardinal spline (tangents (1 − tension)·slope of
    the neighbours) through the phase's samples placed at the stretched times, its end slopes
    taken from the neighbours, so speed and acceleration meet the neighbours without a jump;
    it is bounded by the range of the original curve (the spline cannot overshoot it)."""
    old = np.concatenate([before[-2:], phase, after[:2]]).astype(float)
    k = len(phase)
    scale = (new_length - 1) / max(k - 1, 1) if k > 1 else 1.0
    # Knot times: the phase's samples stretched, the neighbours' samples one new frame apart.
    t = np.concatenate([[-2.0, -1.0], np.arange(k) * scale, [(k - 1) * scale + 1,
                                                             (k - 1) * scale + 2]])
    slopes = np.gradient(old, t) * (1.0 - tension)
    spline = CubicHermiteSpline(t, old, slopes)
    out = spline(np.arange(new_length, dtype=float))
    return np.clip(out, old.min(), old.max())
