"""Strides, Hildebrand parameters and Howell's gaits, stride by stride, then bouts and
transitions (GAITS.md holds the vocabulary and the criteria; ``data/gaits.toml`` the gaits).

Input is footfall timing only — support intervals per limb and the frame rate — so a table from
another tool (hand-labelled, a pressure walkway) is classified like our own detections. Speed,
stride length and the Froude number are added where positions are given.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import asdict, dataclass, field

import numpy as np

from . import intervals as iv
from .limbs import LIMBS

#: Four-bit support state: bit order LF, RF, LH, RH (1 = foot down).
STATE_BITS = {"LF": 1, "RF": 2, "LH": 4, "RH": 8}
G = 9.81
UNIT_TO_M = {"m": 1.0, "cm": 0.01, "mm": 0.001}


@dataclass(frozen=True)
class GaitParams:
    """Every tolerance of the classifier, in percent of the stride (GAITS.md defaults)."""

    reference: str = "LH"
    symmetric_tol: float = 10.0  # a pair is symmetric when its phase is 50 ± this
    pace_max_d: float = 10.0  # pace: D <= this or >= 100 - this
    trot_d: tuple[float, float] = (40.0, 60.0)
    walk_min_duty: float = 50.0  # walk vs amble (hind duty factor)
    tau: float = 5.0  # "together" for footfalls (pronk, bound, canter)
    singlefoot_tol: float = 3.0
    steady_period_tol: float = 0.20  # period within 20% of the median of its neighbours
    max_turn_deg: float = 30.0  # heading change over a stride that makes it a turn
    min_bout_strides: int = 2
    beat_tol: float = 5.0  # touchdowns closer than this (% of stride) are one beat
    #: Footfalls up to this fraction of a stride before the reference touchdown belong to its
    #: stride (pairs that land "together" come a frame or two early). 0.18 keeps the window edge
    #: clear of every gait's footfall phases (walk 75%, gallop 88%, canter 70%).
    window_shift: float = 0.18
    max_unknown_s: float = 0.15  # an unknown gap longer than this makes its stride unsteady
    #: When a frame is longer than tau, asymmetric strides are judged on their features
    #: averaged over this many steady neighbours on each side.
    pool_strides: int = 2


@dataclass
class Stride:
    start: int
    end: int
    period_s: float
    touchdown: dict[str, int | None]
    duty_factor: dict[str, float | None]
    limb_phase: float | None  # D, % of stride
    fore_phase: float | None  # φ_F, %
    hind_phase: float | None  # φ_H, %
    fore_lead: str | None
    hind_lead: str | None
    beats: int
    suspensions: int
    suspension_fraction: float
    states: list[int]  # support-state sequence (run-length, 4-bit masks)
    state_durations: list[int]  # frames of each state in ``states``
    state_fraction: dict[str, float]
    steady: bool = True
    unsteady_reason: str | None = None
    gait: str | None = None
    subtype: str | None = None
    speed_class: str | None = None
    speed: float | None = None  # units/s
    stride_length: float | None = None
    froude: float | None = None
    frame_pct: float = 0.0  # one frame in % of this stride: the resolution of β, D and lags
    # Symmetry indices, % (0 = symmetric): 200 (L - R) / (L + R) of duty factors, and of the
    # left->right vs right->left step times within the stride.
    symmetry: dict[str, float | None] = field(default_factory=dict)
    # Spatial parameters where positions allow (units of the data): step length (left to right
    # footprint along the travel), step width (base of support, across it), overreach (hind
    # footprint ahead of the last ipsilateral fore footprint).
    step_length: dict[str, float | None] = field(default_factory=dict)
    step_width: dict[str, float | None] = field(default_factory=dict)
    overreach: dict[str, float | None] = field(default_factory=dict)

    @property
    def duty_hind(self) -> float | None:
        v = [self.duty_factor[k] for k in ("LH", "RH") if self.duty_factor[k] is not None]
        return 100 * float(np.mean(v)) if v else None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["beta"] = self.duty_hind
        d["states"] = [state_name(s) for s in self.states]
        return d


@dataclass
class Bout:
    start: int
    end: int
    gait: str
    strides: int
    first_stride: int
    mean_beta: float | None
    mean_limb_phase: float | None
    mean_speed: float | None
    automaton_match: float | None = None
    observed_cycle: list[str] = field(default_factory=list)


@dataclass
class GaitAnalysis:
    fps: float
    strides: list[Stride]
    bouts: list[Bout]
    transitions: list[dict]
    gait: str | None
    warnings: list[str]

    def to_dict(self, source: str = "") -> dict:
        return {
            "source": source,
            "fps": self.fps,
            "gait": self.gait,
            "strides": [s.to_dict() for s in self.strides],
            "bouts": [asdict(b) for b in self.bouts],
            "transitions": self.transitions,
            "warnings": self.warnings,
        }


def state_name(mask: int) -> str:
    """``LF+LH``-style name of a support state (``none`` for a suspension)."""
    down = [k for k in LIMBS if mask & STATE_BITS[k]]
    return "+".join(down) if down else "none"


def support_states(intervals: dict[str, list[tuple[int, int]]], n: int) -> np.ndarray:
    """Per frame, the 4-bit mask of feet down."""
    out = np.zeros(n, np.int64)
    for k in LIMBS:
        arr = np.asarray(intervals.get(k, []), np.int64).reshape(-1, 2)
        out |= iv.cover(arr[:, 0], arr[:, 1], n).astype(np.int64) * STATE_BITS[k]
    return out


def _rle_durations(seq: np.ndarray) -> tuple[list[int], list[int]]:
    if not len(seq):
        return [], []
    starts = np.concatenate([[0], np.flatnonzero(np.diff(seq)) + 1])
    lengths = np.diff(np.concatenate([starts, [len(seq)]]))
    return seq[starts].tolist(), lengths.tolist()


def _phase(a: int | None, b: int | None, period: int) -> float | None:
    if a is None or b is None:
        return None
    return 100.0 * (((b - a) / period) % 1.0)


def analyze_gait(intervals: dict[str, list[tuple[int, int]]], fps: float, n_frames: int,
                 unknown: dict[str, list[tuple[int, int]]] | None = None,
                 params: GaitParams = GaitParams(), kinematics: dict | None = None) -> GaitAnalysis:
    """Strides from the reference limb's touchdowns, their parameters and gaits, bouts and
    transitions. ``kinematics`` (optional): ``{"centre": (F, dims) girdle centre positions,
    "horizontal": (k, dims) ground axes, "hip_height": float, "units": str}``."""
    ref = params.reference
    if ref not in LIMBS:
        raise ValueError(f"reference limb must be one of {LIMBS}")
    starts = {k: np.array([a for a, _ in intervals.get(k, [])], np.int64) for k in LIMBS}
    ends = {k: np.array([b for _, b in intervals.get(k, [])], np.int64) for k in LIMBS}
    td_ref = starts[ref][starts[ref] > 0]  # a contact already running at frame 0 has no touchdown
    states = support_states(intervals, n_frames)
    # Unknown samples matter where they could hide a footfall: at a contact's ends, or in a
    # long gap. A short gap inside a swing or inside a bridged support changes no timing.
    doubtful = np.zeros(n_frames + 1, bool)
    for k, ivs in (unknown or {}).items():
        edges = set(starts[k].tolist()) | set(ends[k].tolist())
        for a, b in ivs:
            near_edge = any(a - 1 <= e <= b + 1 for e in edges)
            if near_edge or (b - a) > params.max_unknown_s * fps:
                doubtful[a:b] = True
    strides: list[Stride] = []
    for a, b in zip(td_ref[:-1], td_ref[1:], strict=False):
        period = int(b - a)
        td: dict[str, int | None] = {}
        duty: dict[str, float | None] = {}
        counts = {}
        # A limb's footfall belongs to this stride when it lands in [a - δ, b - δ): feet that
        # land "together" with the reference may come a frame or two before it.
        delta = params.window_shift * period
        for k in LIMBS:
            inside = (starts[k] >= a - delta) & (starts[k] < b - delta) & (starts[k] > 0)
            core = (starts[k] >= a + delta) & (starts[k] < b - delta)
            counts[k] = int(inside.sum()) if inside.sum() < 2 else 1 + int(core.sum() >= 2)
            if inside.any():
                i = int(np.flatnonzero(inside)[0])
                td[k] = int(starts[k][i])
                closed = ends[k][i] < n_frames
                duty[k] = float((ends[k][i] - starts[k][i]) / period) if closed else None
            else:
                td[k], duty[k] = None, None
        d = _phase(td["LH"], td["LF"], period)
        phi_f = _phase(td["LF"], td["RF"], period)
        phi_h = _phase(td["LH"], td["RH"], period)
        seg = states[a:b]
        rle, durations = _rle_durations(seg)
        frac = Counter(seg.tolist())
        susp_runs = sum(1 for s in rle if s == 0)
        times = sorted(((t - a) / period * 100) for t in td.values() if t is not None)
        beats = _beats(times, params.beat_tol)
        stride = Stride(
            start=int(a), end=int(b), period_s=period / fps, touchdown=td, duty_factor=duty,
            limb_phase=d, fore_phase=phi_f, hind_phase=phi_h,
            fore_lead=_lead(phi_f, params), hind_lead=_lead(phi_h, params),
            beats=beats, suspensions=susp_runs, suspension_fraction=frac.get(0, 0) / period,
            states=rle, state_durations=durations,
            state_fraction={state_name(s): c / period for s, c in sorted(frac.items())},
            frame_pct=100.0 / period,
        )
        stride.symmetry = _symmetry(td, duty, period)
        reasons = []
        if any(c == 0 for c in counts.values()):
            reasons.append("a limb has no touchdown")
        if any(c > 1 for c in counts.values()):
            reasons.append("a limb touches down twice")
        if doubtful[a:b].any():
            reasons.append("unknown samples at a footfall")
        if any(v is None for v in duty.values()):
            reasons.append("a contact runs past the clip")
        if reasons:
            stride.steady, stride.unsteady_reason = False, "; ".join(reasons)
        strides.append(stride)
    _mark_period_outliers(strides, params)
    if kinematics is not None:
        _add_kinematics(strides, kinematics, fps, params)
    for i, s in enumerate(strides):
        if s.steady:
            pooled = pooled_features(strides, i, params) if s.frame_pct > params.tau else None
            s.gait, s.subtype, s.speed_class = classify_stride(s, params, pooled)
    bouts, transitions = _bouts(strides, params)
    for bout in bouts:
        _match_automaton(bout, strides)
    labels = [s.gait for s in strides if s.gait]
    warnings = []
    steady = sum(s.steady for s in strides)
    if steady < params.min_bout_strides:
        warnings.append(f"too few strides to classify: {len(strides)} stride(s), {steady} steady; "
                        f"a bout needs {params.min_bout_strides} steady strides")
    return GaitAnalysis(fps=fps, strides=strides, bouts=bouts, transitions=transitions,
                        gait=Counter(labels).most_common(1)[0][0] if labels else None,
                        warnings=warnings)


def _beats(times: list[float], tol: float) -> int:
    if not times:
        return 0
    beats = 1
    for x, y in zip(times, times[1:], strict=False):
        if y - x > tol:
            beats += 1
    if len(times) > 1 and (100 - times[-1] + times[0]) <= tol and beats > 1:
        beats -= 1  # the last footfall is together with the first of the next stride
    return beats


def _lead(phi: float | None, params: GaitParams) -> str | None:
    """The second foot of a pair to land: right when it follows the left within half a stride."""
    if phi is None or abs(phi - 50) <= params.symmetric_tol:
        return None
    return "R" if phi < 50 else "L"


def _mark_period_outliers(strides: list[Stride], params: GaitParams) -> None:
    periods = np.array([s.period_s for s in strides])
    for i, s in enumerate(strides):
        neigh = np.concatenate([periods[max(0, i - 2):i], periods[i + 1:i + 3]])
        if len(neigh) == 0:
            continue
        med = float(np.median(neigh))
        if abs(s.period_s - med) > params.steady_period_tol * med:
            s.steady = False
            s.unsteady_reason = "; ".join(filter(None, [s.unsteady_reason,
                                                        "period far from its neighbours'"]))


def _add_kinematics(strides, kin, fps, params) -> None:
    centre = np.asarray(kin["centre"], float)
    axes = np.asarray(kin["horizontal"], float)
    scale = UNIT_TO_M.get(kin.get("units", ""), None)
    hip = kin.get("hip_height")
    for s in strides:
        seg = centre[s.start:s.end + 1] @ axes.T
        if len(seg) < 2 or not np.isfinite(seg[[0, -1]]).all():
            continue
        disp = seg[-1] - seg[0]
        s.stride_length = float(np.linalg.norm(disp))
        s.speed = s.stride_length / s.period_s
        if seg.shape[1] == 2:
            v = np.diff(seg, axis=0)
            ok = np.linalg.norm(v, axis=1) > 0
            if ok.sum() >= 2:
                ang = np.unwrap(np.arctan2(v[ok, 1], v[ok, 0]))
                turn = np.degrees(abs(ang[-1] - ang[0]))
                if turn > params.max_turn_deg:
                    s.steady = False
                    s.unsteady_reason = "; ".join(filter(None, [s.unsteady_reason, "a turn"]))
        if scale is not None and hip:
            s.froude = (s.speed * scale) ** 2 / (G * hip * scale)
    if "prints" in kin:
        _add_spatial(strides, kin)


def _symmetry(td, duty, period) -> dict[str, float | None]:
    def si(left, right):
        if left is None or right is None or left + right == 0:
            return None
        return 200.0 * (left - right) / (left + right)

    out = {"duty_fore": si(duty["LF"], duty["RF"]), "duty_hind": si(duty["LH"], duty["RH"])}
    for pair, (lk, rk) in (("fore", ("LF", "RF")), ("hind", ("LH", "RH"))):
        if td[lk] is None or td[rk] is None:
            out[f"step_time_{pair}"] = None
            continue
        left_to_right = (td[rk] - td[lk]) % period
        out[f"step_time_{pair}"] = si(left_to_right, period - left_to_right)
    return out


def _add_spatial(strides, kin) -> None:
    """Step length, step width and overreach from the footprints (mid-contact positions)."""
    axes = np.asarray(kin["horizontal"], float)
    prints = kin["prints"]  # limb -> (starts (n,), positions (n, dims))
    centre = np.asarray(kin["centre"], float)
    ground = {k: (st, pos @ axes.T) for k, (st, pos) in prints.items()}

    def print_at(limb, frame, after=True):
        st, xy = ground[limb]
        i = np.searchsorted(st, frame, side="left" if after else "right")
        i = i if after else i - 1
        return xy[i] if 0 <= i < len(st) else None

    for s in strides:
        seg = centre[s.start:s.end + 1] @ axes.T
        if not np.isfinite(seg[[0, -1]]).all():
            continue
        disp = seg[-1] - seg[0]
        norm = np.linalg.norm(disp)
        if norm == 0:
            continue
        fwd = disp / norm
        left = np.array([-fwd[1], fwd[0]]) if len(fwd) == 2 else None
        for pair, (lk, rk) in (("fore", ("LF", "RF")), ("hind", ("LH", "RH"))):
            if s.touchdown[lk] is None:
                continue
            p_l = print_at(lk, s.touchdown[lk])
            p_r = print_at(rk, s.touchdown[lk])  # the right footfall after the left one
            if p_l is None or p_r is None:
                continue
            s.step_length[pair] = float((p_r - p_l) @ fwd)
            if left is not None:
                s.step_width[pair] = float(abs((p_r - p_l) @ left))
        for side in "LR":
            hind, fore = f"{side}H", f"{side}F"
            if s.touchdown[hind] is None:
                continue
            p_h = print_at(hind, s.touchdown[hind])
            p_f = print_at(fore, s.touchdown[hind], after=False)
            if p_h is not None and p_f is not None:
                s.overreach[side] = float((p_h - p_f) @ fwd)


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


def _bouts(strides: list[Stride], p: GaitParams):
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
                mean_limb_phase=_mean([s.limb_phase for s in members]),
                mean_speed=_mean([s.speed for s in members]),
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


# --------------------------------------------------------------------------- automata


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
    from .vocabulary import gaits

    ex = gaits()[gait].example
    phase = np.arange(samples) / samples
    state = np.zeros(samples, np.int64)
    for k in LIMBS:
        down = ((phase - ex.touchdown[k]) % 1.0) < ex.duty
        state |= down.astype(np.int64) * STATE_BITS[k]
    seq, dur = _rle_durations(state)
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


def _match_automaton(bout: Bout, strides: list[Stride]) -> None:
    obs = observed_automaton(bout, strides)
    bout.observed_cycle = obs.names()
    bout.automaton_match = canonical_automaton(bout.gait).match(obs)
