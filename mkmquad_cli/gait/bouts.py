"""Bouts (runs of steady strides of one gait) and the transitions between them."""

from __future__ import annotations

import numpy as np

from ..core.circular import circular_mean_pct, circular_spread_pct
from ..core.gait_types import Bout, Stride
from .params import GaitParams


def find_bouts(strides: list[Stride], p: GaitParams):
    bouts: list[Bout] = []
    i = 0
    while i < len(strides):
        g = strides[i].gait
        j = i
        while j < len(strides) and strides[j].steady and strides[j].gait == g and g is not None:
            j += 1
        if g is not None and j - i >= p.min_bout_strides:
            members = strides[i:j]
            bouts.append(Bout(
                start=members[0].start, end=members[-1].end, gait=g, strides=j - i,
                first_stride=i, mean_beta=_mean([s.duty_hind for s in members]),
                mean_limb_phase=circular_mean_pct([s.limb_phase for s in members]),
                mean_speed=_mean([s.speed for s in members]),
                limb_phase_spread=circular_spread_pct([s.limb_phase for s in members]),
                mean_fore_phase=circular_mean_pct([s.fore_phase for s in members]),
                fore_phase_spread=circular_spread_pct([s.fore_phase for s in members]),
                mean_hind_phase=circular_mean_pct([s.hind_phase for s in members]),
                hind_phase_spread=circular_spread_pct([s.hind_phase for s in members]),
            ))
            i = j
        else:
            i = max(j, i + 1)
    transitions = [
        {"from": a.gait, "to": b.gait, "start": a.end, "end": b.start}
        for a, b in zip(bouts, bouts[1:], strict=False) if a.gait != b.gait
    ]
    return bouts, transitions


def _mean(v):
    v = [x for x in v if x is not None]
    return float(np.mean(v)) if v else None
