"""Howell's gait of one stride from its Hildebrand parameters (GAITS.md criteria)."""

from __future__ import annotations

import numpy as np

from ..core.gait_types import Stride
from .params import GaitParams


def classify_stride(s: Stride, p: GaitParams, features: dict | None = None
                    ) -> tuple[str | None, str | None, str | None]:
    """Howell's gait of one stride by the GAITS.md criteria: (gait, subtype, speed class).
    ``features``: pooled asymmetry features (see `pooled_features`) to use instead of the
    stride's own."""
    return classify_stride_reason(s, p, features)[:3]


def together_pct(s: Stride, p: GaitParams) -> float:
    """"Together" (pronk, bound, canter), in % of this stride: ``tau``, or ``together_s``
    seconds when set. Only where the events are whole frames (a table) is it at least one
    frame: a detection one frame off is indistinguishable at that rate."""
    tau = p.tau if p.together_s is None else 100.0 * p.together_s / s.period_s
    return tau if s.timing == "subframe" else max(tau, s.frame_pct * 1.001)


def classify_stride_reason(s: Stride, p: GaitParams, features: dict | None = None
                           ) -> tuple[str | None, str | None, str | None, str | None]:
    """(gait, subtype, speed class, reason): the reason says why there is no gait (None when
    there is one), in words a program can match (``"fore pair phase 35% ..."``)."""
    missing = [name for name, v in (("limb phase D", s.limb_phase), ("fore pair phase",
               s.fore_phase), ("hind pair phase", s.hind_phase)) if v is None]
    if missing:
        return None, None, None, f"no {', '.join(missing)}: a limb has no touchdown"
    d, beta = s.limb_phase, s.duty_hind
    sym_f = abs(s.fore_phase - 50) <= p.symmetric_tol
    sym_h = abs(s.hind_phase - 50) <= p.symmetric_tol
    if sym_f and sym_h:
        speed_class = None if beta is None else ("walking" if beta >= p.walk_min_duty
                                                 else "running")
        if d <= p.pace_max_d or d >= 100 - p.pace_max_d:
            gait = "pace"
        elif p.trot_d[0] <= d <= p.trot_d[1]:
            gait = "trot"
        elif beta is None:
            return None, _subtype(d, p), None, (f"limb phase D {d:.0f}% is a walk or amble and "
                                                "the hind duty factor is unknown")
        else:
            gait = "walk" if beta >= p.walk_min_duty else "amble"
        return gait, _subtype(d, p), speed_class if gait in ("pace", "trot") else None, None
    f = features or asymmetry_features(s)
    tau = together_pct(s, p)
    if f["span"] is not None and f["span"] <= tau:
        return "pronk", None, None, None
    if f["lag_h"] <= tau and f["lag_f"] <= tau:
        return "bound", None, None, None
    if f["lag_h"] <= tau:
        return "half_bound", None, None, None
    if f["canter_dt"] is not None and f["canter_dt"] <= tau and s.suspensions >= 1:
        return "canter", None, None, None
    if s.fore_lead and s.hind_lead:
        gait = "transverse_gallop" if s.fore_lead == s.hind_lead else "rotary_gallop"
        return gait, None, None, None
    pair, phase = ("hind", s.hind_phase) if sym_f else ("fore", s.fore_phase)
    other = "fore" if pair == "hind" else "hind"
    return None, None, None, (f"{pair} pair phase {phase:.0f}% is neither symmetric "
                              f"(50 ± {p.symmetric_tol:g}%) nor together (≤ {tau:.1f}%) while "
                              f"the {other} pair is symmetric")


def asymmetry_features(s: Stride) -> dict:
    """What tells the asymmetric gaits apart, in % of the stride: the lags of the fore and hind
    pairs (pair phases folded to [0, 50]), the smallest arc holding all four touchdowns (pronk),
    and the lag between the leading hind and the trailing fore (canter). From the continuous
    touchdown times."""
    rel = {k: ((t - s.start_s) / s.period_s * 100) % 100 for k, t in s.touchdown_s.items()
           if t is not None}
    span = None
    if len(rel) == 4:
        r = sorted(rel.values())
        gaps = np.diff(r + [r[0] + 100])
        span = 100 - float(gaps.max())
    canter_dt = None
    lead_hind = {"L": "LH", "R": "RH"}.get(s.hind_lead)
    trail_fore = {"L": "RF", "R": "LF"}.get(s.fore_lead)
    if lead_hind in rel and trail_fore in rel:
        dt = abs(rel[lead_hind] - rel[trail_fore])
        canter_dt = min(dt, 100 - dt)
    return {"lag_f": min(s.fore_phase, 100 - s.fore_phase),
            "lag_h": min(s.hind_phase, 100 - s.hind_phase), "span": span, "canter_dt": canter_dt}


def pooled_features(strides: list[Stride], i: int, p: GaitParams) -> dict | None:
    """The asymmetry features of stride ``i`` averaged over its steady neighbours
    (±``pool_strides``): at coarse frame rates each stride's lags are whole frames, and their
    mean over a few strides recovers the sub-frame value. (Leads are not required to match: a
    near-simultaneous pair's lead flips from stride to stride with the sampling.)"""
    s = strides[i]
    group = [strides[j] for j in range(max(0, i - p.pool_strides),
                                      min(len(strides), i + p.pool_strides + 1))
             if strides[j].steady and strides[j].fore_phase is not None
             and strides[j].hind_phase is not None]
    if len(group) < 3 or s not in group:
        return None
    feats = [asymmetry_features(g) for g in group]
    out = {}
    for key in ("lag_f", "lag_h", "span", "canter_dt"):
        vals = [f[key] for f in feats if f[key] is not None]
        out[key] = float(np.mean(vals)) if len(vals) >= 3 else asymmetry_features(s)[key]
    return out


def _subtype(d: float, p: GaitParams) -> str:
    if abs(d - 25) <= p.singlefoot_tol:
        return "lateral_singlefoot"
    if abs(d - 75) <= p.singlefoot_tol:
        return "diagonal_singlefoot"
    if d < 25:
        return "LSLC"
    if d < 50:
        return "LSDC"
    if d < 75:
        return "DSDC"
    return "DSLC"
