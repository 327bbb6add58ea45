"""Strides, Hildebrand parameters and Howell's gaits, stride by stride, then bouts and
transitions (GAITS.md holds the vocabulary and the criteria; ``data/gaits.toml`` the gaits).

Input is footfall timing only — support intervals per limb and the frame rate — so a table from
another tool (hand-labelled, a pressure walkway) is classified like our own detections. Speed,
stride length and the Froude number are added where positions are given."""

from __future__ import annotations

from collections import Counter

import numpy as np

from ..core.gait_types import GaitAnalysis, Stride, rle_durations, state_name, support_states
from ..core.limbs import LIMBS
from .automata import match_automaton
from .bouts import find_bouts
from .classifier import classify_stride, pooled_features
from .params import GaitParams

G = 9.81


UNIT_TO_M = {"m": 1.0, "cm": 0.01, "mm": 0.001}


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
        rle, durations = rle_durations(seg)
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
    bouts, transitions = find_bouts(strides, params)
    for bout in bouts:
        match_automaton(bout, strides)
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
