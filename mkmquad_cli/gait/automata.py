"""Gaits as deterministic cyclic automata of support states (MISSION.md §2): canonical cycles
from the vocabulary, observed cycles from strides, and how well they match."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from ..core.gait_types import STATE_BITS, Bout, Stride, rle_durations, state_name
from ..core.limbs import LIMBS


@dataclass(frozen=True)
class GaitAutomaton:
    """A gait as a deterministic cyclic automaton of support states (MISSION.md §2): each state
    has exactly one successor; ``cycle`` lists them in order."""

    gait: str
    cycle: tuple[int, ...]

    @property
    def transitions(self) -> dict[int, int]:
        c = self.cycle
        return {c[i]: c[(i + 1) % len(c)] for i in range(len(c))} if len(set(c)) == len(c) \
            else {}

    def names(self) -> list[str]:
        return [state_name(s) for s in self.cycle]

    def match(self, other: GaitAutomaton) -> float:
        """1 − normalized edit distance between the two cycles, best over rotations."""
        a, b = list(self.cycle), list(other.cycle)
        if not a or not b:
            return 0.0
        best = max(len(a), len(b))
        for r in range(len(b)):
            best = min(best, _edit(a, b[r:] + b[:r]))
        return 1.0 - best / max(len(a), len(b))


def _edit(a: list, b: list) -> int:
    prev = list(range(len(b) + 1))
    for i, x in enumerate(a, 1):
        cur = [i]
        for j, y in enumerate(b, 1):
            cur.append(min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (x != y)))
        prev = cur
    return prev[-1]


#: Support states shorter than this fraction of the stride are timing jitter (two feet landing
#: a frame apart), not states of the gait's automaton.
MIN_STATE_FRACTION = 0.03


def canonical_automaton(gait: str, samples: int = 1000) -> GaitAutomaton:
    """The support-state cycle of the vocabulary's example footfalls for ``gait``."""
    return GaitAutomaton(gait, tuple(s for s, _ in canonical_cycle(gait, samples)))


def canonical_cycle(gait: str, samples: int = 1000) -> list[tuple[int, float]]:
    """The canonical cycle with each state's duration as a fraction of the stride (summing
    to 1), starting at the reference (LH) touchdown."""
    from ..core.vocabulary import gaits

    ex = gaits()[gait].example
    phase = np.arange(samples) / samples
    state = np.zeros(samples, np.int64)
    for k in LIMBS:
        down = ((phase - ex.touchdown[k]) % 1.0) < ex.duty
        state |= down.astype(np.int64) * STATE_BITS[k]
    seq, dur = rle_durations(state)
    return [(s, d / samples) for s, d in _timed_cycle(seq, dur, samples)]


def _timed_cycle(seq: list[int], durations: list[int], period: int) -> list[tuple[int, int]]:
    """A cyclic state sequence without jitter states (their time goes to the state before),
    merged where neighbours repeat."""
    if len(seq) > 1 and seq[0] == seq[-1]:
        seq, durations = seq[1:-1] + [seq[0]], durations[1:-1] + [durations[0] + durations[-1]]
    items = [[s, d] for s, d in zip(seq, durations, strict=True)]
    kept = [it for it in items if it[1] >= MIN_STATE_FRACTION * period] or items[:1]
    kept_ids = {id(it) for it in kept}
    # A jitter state's time goes to the kept state before it (cyclically).
    for i, it in enumerate(items):
        if id(it) not in kept_ids:
            j = i - 1
            while id(items[j]) not in kept_ids:
                j -= 1
            items[j][1] += it[1]
    out: list[list[int]] = []
    for s, d in kept:
        if out and out[-1][0] == s:
            out[-1][1] += d
        else:
            out.append([s, d])
    if len(out) > 1 and out[0][0] == out[-1][0]:
        out[0][1] += out.pop()[1]
    return [(s, d) for s, d in out]


def _cycle(seq: list[int], durations: list[int], period: int) -> tuple[int, ...]:
    """A cyclic state sequence without jitter states, merged where neighbours repeat."""
    return tuple(s for s, _ in _timed_cycle(seq, durations, period))


def observed_automaton(bout: Bout, strides: list[Stride]) -> GaitAutomaton:
    """The most common support-state cycle among a bout's strides."""
    members = strides[bout.first_stride:bout.first_stride + bout.strides]
    cycles = Counter(_cycle(s.states, s.state_durations, s.end - s.start) for s in members)
    return GaitAutomaton(bout.gait, cycles.most_common(1)[0][0])


def match_automaton(bout: Bout, strides: list[Stride]) -> None:
    obs = observed_automaton(bout, strides)
    bout.observed_cycle = obs.names()
    bout.automaton_match = canonical_automaton(bout.gait).match(obs)
