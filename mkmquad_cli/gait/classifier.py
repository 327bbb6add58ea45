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
    if s.limb_phase is None or s.fore_phase is None or s.hind_phase is None:
        return None, None, None
    d, beta = s.limb_phase, s.duty_hind
    sym = abs(s.fore_phase - 50) <= p.symmetric_tol and abs(s.hind_phase - 50) <= p.symmetric_tol
    if sym:
        speed_class = None if beta is None else ("walking" if beta >= p.walk_min_duty
                                                 else "running")
        if d <= p.pace_max_d or d >= 100 - p.pace_max_d:
            gait = "pace"
        elif p.trot_d[0] <= d <= p.trot_d[1]:
            gait = "trot"
        elif beta is None:
            return None, _subtype(d, p), None
        else:
            gait = "walk" if beta >= p.walk_min_duty else "amble"
        return gait, _subtype(d, p), speed_class if gait in ("pace", "trot") else None
    f = features or asymmetry_features(s)
    # "Together" is within tau, or within one frame when a frame is longer than tau: a
    # detection one frame off is indistinguishable at that rate. Pooling the features over
    # neighbouring strides (at coarse rates) is what keeps a real lag of 1-2 frames apart.
    tau = max(p.tau, s.frame_pct * 1.001)
    if f["span"] is not None and f["span"] <= tau:
        return "pronk", None, None
    if f["lag_h"] <= tau and f["lag_f"] <= tau:
        return "bound", None, None
    if f["lag_h"] <= tau:
        return "half_bound", None, None
    if f["canter_dt"] is not None and f["canter_dt"] <= tau and s.suspensions >= 1:
        return "canter", None, None
    if s.fore_lead and s.hind_lead:
        return ("transverse_gallop" if s.fore_lead == s.hind_lead else "rotary_gallop"), None, None
    return None, None, None


def asymmetry_features(s: Stride) -> dict:
    """What tells the asymmetric gaits apart, in % of the stride: the lags of the fore and hind
    pairs (pair phases folded to [0, 50]), the smallest arc holding all four touchdowns (pronk),
    and the lag between the leading hind and the trailing fore (canter)."""
    period = s.end - s.start
    tds = [t for t in s.touchdown.values() if t is not None]
    rel = sorted(((t - s.start) / period * 100) % 100 for t in tds)
    span = None
    if len(tds) == 4:
        gaps = np.diff(rel + [rel[0] + 100])
        span = 100 - float(gaps.max())
    canter_dt = None
    lead_hind = {"L": "LH", "R": "RH"}.get(s.hind_lead)
    trail_fore = {"L": "RF", "R": "LF"}.get(s.fore_lead)
    if lead_hind and trail_fore and s.touchdown[lead_hind] is not None and \
            s.touchdown[trail_fore] is not None:
        dt = abs(s.touchdown[lead_hind] - s.touchdown[trail_fore]) / period * 100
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
