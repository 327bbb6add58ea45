"""Accuracy of `detect` and `classify` against truth: synthetic motions and hand-labelled clips.

Run:  python benchmarks/accuracy.py [--fast] [--out docs/accuracy.md]

In the manner of gaitmap's evaluation utilities, every figure is measured on the written result
(the Support and GaitAnalysis a user gets, the event times of `detect --json`) against truth
computed here, by code that does not share the code under test:

* synthetic: `synth` motions over gaits x postures x 24-240 fps x noise x units x slopes x sizes,
  with footfalls at random sub-frame offsets; truth = the generator's continuous event times;
* real: the dog and horse clips of ../shared/data, against the footfalls labelled by hand in
  tests/data/truth (stance intervals, sub-frame event times, the gait of each segment).

Scores: per-limb stance F1 (frames), touchdown and lift-off errors of the continuous event
times (ms and frames: median, p95, max of |error|), β and D errors in points (per steady stride,
the truth recomputed from the true events of the same footfalls), gait agreement on steady
strides (and leads), strides lost and why. The targets of issue 16 are printed beside.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mkmquad_cli import TrackOptions, find_limb_map, load  # noqa: E402
from mkmquad_cli.core.limbs import LIMBS  # noqa: E402
from mkmquad_cli.core.vocabulary import GAIT_NAMES, gaits  # noqa: E402
from mkmquad_cli.gait.synth import POSTURES, SynthSpec, synthesize  # noqa: E402
from mkmquad_cli.pipelines.classify import classify_detection  # noqa: E402
from mkmquad_cli.pipelines.detect import run_detect  # noqa: E402

TRUTH = ROOT / "tests" / "data" / "truth"
VHDC = TrackOptions(columns=("Head", "Withers", "Sacrum", "FL", "FR", "HL", "HR"), fps=60,
                    units="m", up_axis="z")
REAL = {"D1_007": TrackOptions(), "D1_009": TrackOptions(), "D1_010": TrackOptions(),
        "D1_001": TrackOptions(), "walk1": VHDC, "trot1": VHDC,
        "jones_walk": TrackOptions(fps=15)}
ASYMMETRIC = {"canter", "transverse_gallop", "rotary_gallop", "half_bound", "bound"}


# ---------------------------------------------------------------- scoring (own code)
def stance_f1(true_ivs, found_ivs, n: int, window: tuple[int, int] | None = None) -> float:
    """F1 of the stance frames inside ``window`` (the span of the true events: a contact cut
    by the clip's edge cannot be judged there)."""
    t = np.zeros(n, bool)
    d = np.zeros(n, bool)
    for a, b in true_ivs:
        t[a:b] = True
    for a, b in found_ivs:
        d[a:b] = True
    if window is not None:
        t, d = t[window[0]:window[1]], d[window[0]:window[1]]
    denom = t.sum() + d.sum()
    return float(2 * (t & d).sum() / denom) if denom else 1.0


def _mask(ivs, n: int) -> np.ndarray:
    m = np.zeros(n, bool)
    for a, b in ivs:
        m[a:b] = True
    return m


def f1_within(true_ivs, found_ivs, n: int, window, frames: int = 1) -> float:
    """Stance F1 with each labelled touchdown and lift-off free to move by up to ``frames``
    towards the detection (the labels' own uncertainty): the best F1 labels within their
    stated resolution could give. Each labelled stance is moved on its own (stances are
    separated by swings longer than two frames); an end at the clip's edge stays."""
    found = _mask(found_ivs, n)
    moved = []
    for a, b in true_ivs:
        best = None
        for da in range(-frames, frames + 1):
            for db in range(-frames, frames + 1):
                aa, bb = (a + da if a > 0 else a), (b + db if b < n else b)
                lo, hi = max(0, min(a, aa) - 1), min(n, max(b, bb) + 1)
                cost = int((_mask([(aa, bb)], n)[lo:hi] != found[lo:hi]).sum())
                if best is None or cost < best[0]:
                    best = (cost, aa, bb)
        moved.append(best[1:])
    return stance_f1(moved, found_ivs, n, window)


def near_crossings(true_ivs, found_ivs, true_t, n: int, window, half: float = 0.5):
    """The frames where detection and labels disagree, and how many of them lie within
    ``half`` a frame of a labelled sub-frame crossing (a frame is in stance when it comes at or
    after the touchdown crossing and before the lift-off's: a crossing moved past it by less
    than ``half`` a frame, 8 ms at 60 fps, would turn it)."""
    t = np.sort(np.asarray(true_t, float))
    off = np.flatnonzero((_mask(true_ivs, n) != _mask(found_ivs, n))[window[0]:window[1]])
    off = off + window[0]
    near = sum(1 for f in off if len(t) and np.min(np.abs(t - f)) < half)
    return len(off), near


def label_rule_variants(clip: str, data: Path) -> dict[str, tuple[float, float]]:
    """How far the hand labels' own rule (tests/data/truth/label.py, independent of mkmquad_cli)
    moves when its arbitrary constants do: per limb, the min and max stance F1 against the
    labels of the rule with its speed fraction at 10/15/20% of the swing's peak and its touchdown
    band at 0.5/1/1.5 cm (the labels: 15%, 1 cm), over the window of the labelled events."""
    import importlib.util
    import os

    os.environ.setdefault("MKMQUAD_TEST_DATA", str(data))
    spec = importlib.util.spec_from_file_location("truth_label", TRUTH / "label.py")
    label = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(label)
    t = tomllib.loads((TRUTH / f"{clip}.toml").read_text())
    n, lt = t["frames"], t["limbs"]
    events = [x for k in LIMBS for x in lt[k]["touchdown_subframe"] + lt[k]["lift_off_subframe"]]
    window = (int(np.floor(min(events))), int(np.ceil(max(events))) + 1)
    scores: dict[str, list[float]] = {k: [] for k in LIMBS}
    band = label.BAND["cm"]
    try:
        for frac in (0.10, 0.15, 0.20):
            for label.BAND["cm"] in (0.5, 1.0, 1.5):
                if (frac, label.BAND["cm"]) == (0.15, 1.0):
                    continue  # the labels' own constants
                found = label.candidates(clip, frac)[0]
                for k in LIMBS:
                    scores[k].append(stance_f1([tuple(iv) for iv in lt[k]["stance"]],
                                               [(c["td"], c["lo"]) for c in found[k]], n, window))
    finally:
        label.BAND["cm"] = band
    return {k: (min(v), max(v)) for k, v in scores.items()}


def event_errors(true_t, found_t, reach: float) -> tuple[list[float], int]:
    """Signed errors (frames) of the found event nearest each true one within ``reach``
    frames, and the number of true events with none."""
    found = np.sort(np.asarray([x for x in found_t if np.isfinite(x)], float))
    errs, missed = [], 0
    for t in true_t:
        if not len(found):
            missed += 1
            continue
        i = np.clip(np.searchsorted(found, t), 1, len(found)) - 1
        cand = found[i:i + 2]
        j = int(np.argmin(np.abs(cand - t)))
        if abs(cand[j] - t) <= reach:
            errs.append(float(cand[j] - t))
        else:
            missed += 1
    return errs, missed


def circ_diff(a: float, b: float) -> float:
    """a - b on a circle of 100 (points of a stride), in (-50, 50]."""
    d = (a - b) % 100.0
    return d - 100.0 if d > 50 else d


def true_lead(phase: float) -> str | None:
    """The second foot of a pair to land, from the true pair phase (% of stride)."""
    if abs(phase - 50) <= 10:
        return None
    return "R" if phase < 50 else "L"


def stride_truth(s, true_td, true_lo, fps, reach):
    """β and D (%) of a detected stride recomputed from the true events nearest its own
    footfalls (None when one is not matched)."""
    tt = {}
    for k in LIMBS:
        t_det = s.touchdown_s.get(k)
        lo_det = s.lift_off_s.get(k)
        if t_det is None or lo_det is None:
            return None
        td = _nearest(true_td[k], t_det * fps, reach)
        lo = _nearest(true_lo[k], lo_det * fps, reach)
        if td is None or lo is None:
            return None
        tt[k] = (td, lo)
    t0 = tt["LH"][0]
    t1 = _nearest(true_td["LH"], (s.start_s + s.period_s) * fps, reach)
    if t1 is None:
        return None
    period = t1 - t0
    beta = 100 * np.mean([(tt[k][1] - tt[k][0]) / period for k in ("LH", "RH")])
    d = 100 * (((tt["LF"][0] - t0) / period) % 1.0)
    return beta, d


def _nearest(values, t, reach):
    v = np.asarray(values, float)
    if not len(v):
        return None
    j = int(np.argmin(np.abs(v - t)))
    return float(v[j]) if abs(v[j] - t) <= reach else None


# ---------------------------------------------------------------- cases
def score(det, ga, true_ivs, true_td, true_lo, n, fps, expected_gait, reach=3.0):
    """One clip's figures (lists, pooled later); ``reach``: how far (frames) a found event may
    be from a true one to be its match."""
    sup = det.support
    row = {"f1": {}, "td": [], "lo": [], "td_int": [], "missed": 0, "beta": [], "d": [],
           "gait_ok": 0, "gait_n": 0, "lead_ok": 0, "lead_n": 0, "confusions": Counter(),
           "no_gait_reasons": Counter(), "steady_blank": 0}
    events = [t for k in LIMBS for t in list(true_td[k]) + list(true_lo[k])]
    window = (int(np.floor(min(events))), int(np.ceil(max(events))) + 1) if events else None
    for k in LIMBS:
        ls = sup.limbs[k]
        row["f1"][k] = stance_f1(true_ivs[k], ls.stance, n, window)
        e, m = event_errors(true_td[k], ls.touchdown_t, reach)
        row["td"] += e
        row["missed"] += m
        e, m = event_errors(true_lo[k], ls.lift_off_t, reach)
        row["lo"] += e
        row["missed"] += m
        ints = [float(a) for a, _ in ls.stance if a > 0]
        row["td_int"] += event_errors(true_td[k], ints, reach)[0]
    for s in ga.strides:
        want, leads = expected_gait(s.start)
        if s.gait is None:
            row["no_gait_reasons"][(s.reason or "NO REASON").split(":")[0]] += 1
            if s.steady and not s.reason:
                row["steady_blank"] += 1
        if not s.steady or want is None:
            continue
        row["gait_n"] += 1
        row["gait_ok"] += s.gait == want
        if s.gait != want:
            row["confusions"][f"{want} -> {s.gait}"] += 1
        if leads is not None and s.gait == want:
            row["lead_n"] += 1
            row["lead_ok"] += (s.fore_lead, s.hind_lead) == leads
        t = stride_truth(s, true_td, true_lo, fps, reach)
        if t is not None:
            row["beta"].append(s.duty_hind - t[0])
            row["d"].append(circ_diff(s.limb_phase, t[1]))
    return row


def synth_case(spec: SynthSpec) -> dict:
    motion, truth = synthesize(spec)
    pts = motion.points()
    from mkmquad_cli.core.source import Source

    det = run_detect(Source(points=pts, motion=motion), find_limb_map(pts))
    ga = classify_detection(det)
    true_ivs = {k: [tuple(iv) for iv in truth.limbs[k]["stance"]] for k in LIMBS}
    true_td = {k: truth.limbs[k]["touchdown_frames"] for k in LIMBS}
    true_lo = {k: truth.limbs[k]["lift_off_frames"] for k in LIMBS}
    ph = gaits()[spec.gait].example.touchdown
    leads = None
    if spec.gait in ("canter", "transverse_gallop", "rotary_gallop"):
        leads = (true_lead(100 * ((ph["RF"] - ph["LF"]) % 1)),
                 true_lead(100 * ((ph["RH"] - ph["LH"]) % 1)))
    T = truth.period_s * spec.fps
    tol = max(1.0, 0.05 * T)  # a stride "found" when its start is within 5% of a stride
    row = score(det, ga, true_ivs, true_td, true_lo, truth.frames, spec.fps,
                lambda start: (spec.gait, leads), reach=max(3.0, 0.1 * T))
    # strides lost: whole true LH strides with every footfall inside the clip
    lh = np.asarray(true_td["LH"])
    expected = [t for t in lh if t - 0.5 * T >= 1 and t + 1.5 * T + truth.duty * T < truth.frames - 2]
    starts = np.array([s.start_s * spec.fps for s in ga.strides if s.steady])
    lost = [t for t in expected if not len(starts) or np.min(np.abs(starts - t)) > tol]
    why = Counter()
    for t in lost:
        near = [s for s in ga.strides if abs(s.start_s * spec.fps - t) <= tol]
        why[near[0].reason.split(";")[0] if near and near[0].reason else "no stride there"] += 1
    row.update(expected=len(expected), lost=len(lost), lost_why=why)
    return row


def real_case(clip: str, data: Path) -> dict | None:
    t = tomllib.loads((TRUTH / f"{clip}.toml").read_text())
    path = data / t["source"]
    if not path.exists():
        return None
    src = load(path, REAL[clip])
    det = run_detect(src, find_limb_map(src.points))
    ga = classify_detection(det)
    lt = t["limbs"]
    true_ivs = {k: [tuple(iv) for iv in lt[k]["stance"]] for k in LIMBS}
    true_td = {k: lt[k]["touchdown_subframe"] for k in LIMBS}
    true_lo = {k: lt[k]["lift_off_subframe"] for k in LIMBS}

    def expected_gait(start):
        for seg in t.get("gait", []):
            if seg["start"] <= start < seg["end"]:
                return seg["gait"], None
        return None, None

    row = score(det, ga, true_ivs, true_td, true_lo, t["frames"], t["fps"], expected_gait)
    n = t["frames"]
    events = [x for k in LIMBS for x in list(true_td[k]) + list(true_lo[k])]
    window = (int(np.floor(min(events))), int(np.ceil(max(events))) + 1)
    row["resolution"] = {}
    for k in LIMBS:
        found = det.support.limbs[k].stance
        later = [(a, b + 1 if b < n else b) for a, b in true_ivs[k]]
        row["resolution"][k] = (
            row["f1"][k], f1_within(true_ivs[k], found, n, window),
            stance_f1(true_ivs[k], later, n, window),
            *near_crossings(true_ivs[k], found, list(true_td[k]) + list(true_lo[k]), n, window))
    # strides lost: true LH strides inside a labelled gait segment without a steady stride
    lh = np.asarray(true_td["LH"])
    inside = [a for a, b in zip(lh[:-1], lh[1:], strict=True)
              if expected_gait(a)[0] is not None and expected_gait(b)[0] is not None]
    starts = np.array([s.start_s * t["fps"] for s in ga.strides if s.steady])
    lost = [a for a in inside if not len(starts) or np.min(np.abs(starts - a)) > 2.0]
    why = Counter()
    for a in lost:
        near = [s for s in ga.strides if abs(s.start_s * t["fps"] - a) <= 2.0]
        why[near[0].reason.split(";")[0] if near and near[0].reason else "no stride there"] += 1
    row.update(expected=len(inside), lost=len(lost), lost_why=why, pattern=det.support.pattern,
               fps=t["fps"], bouts=[b.gait for b in ga.bouts])
    return row


# ---------------------------------------------------------------- named cases
#: Single events of the hand-labelled clips that a detector once got wrong, each scored on its
#: own: (clip, limb, event, labelled frame, what it shows).
CASES = (
    ("D1_007", "LF", "touchdown", 173, "a settling paw: lands at 173 (0.7 cm above its level), "
     "then creeps and sinks 0.6 cm over 7 frames (it was dated 175.7)"),
    ("D1_010", "RF", "touchdown", 443, "a gallop paw 2.0 cm up at 442 sweeping at 226 cm/s, "
     "inside its contact band (its contact began at 442)"),
    ("D1_010", "LF", "touchdown", 373, "the fall ends at 372.1, the paw slows from 75 to 8 cm/s "
     "over 373-376 (issue 16)"),
)


def named_cases(data: Path) -> list[str]:
    """Each of `CASES`: the labelled sub-frame event against the detected one nearest it."""
    lines = ["| clip | limb | event | labelled (frames) | detected | error (frames) | what |",
             "|---|---|---|---|---|---|---|"]
    dets: dict = {}
    for clip, limb, event, frame, what in CASES:
        t = tomllib.loads((TRUTH / f"{clip}.toml").read_text())
        path = data / t["source"]
        if not path.exists():
            continue
        if clip not in dets:
            src = load(path, REAL[clip])
            dets[clip] = run_detect(src, find_limb_map(src.points)).support
        lt = t["limbs"][limb]
        true = lt[f"{event}_subframe"][lt[event].index(frame)]
        ls = dets[clip].limbs[limb]
        found = np.asarray(ls.touchdown_t if event == "touchdown" else ls.lift_off_t, float)
        found = found[np.isfinite(found)]
        got = float(found[np.argmin(np.abs(found - true))]) if len(found) else float("nan")
        lines.append(f"| {clip} | {limb} | {event} | {true:.2f} | {got:.2f} | {got - true:+.2f} "
                     f"| {what} |")
    return lines


# ---------------------------------------------------------------- grid and table
def synth_grid(fast: bool, seed: int = 0) -> list[SynthSpec]:
    rng = np.random.default_rng(seed)
    fpss = (30.0, 60.0) if fast else (24.0, 30.0, 60.0, 120.0, 240.0)
    legs = (0.25,) if fast else (0.15, 0.5)
    noises = (0.0,) if fast else (0.0, 0.1)
    units = ("m", "cm", "mm")
    out = []
    i = 0
    for g in GAIT_NAMES:
        for fps in fpss:
            for leg in legs:
                for noise in noises:  # postures, units and slopes in turn
                    out.append(SynthSpec(gait=g, posture="digitigrade" if fast else POSTURES[i % 3],
                                         fps=fps, units=units[i % 3], leg_length_m=leg,
                                         strides=6, noise_deg=noise,
                                         slope_deg=(0.0, 3.0, -6.0)[(i // 3) % 3],
                                         heading_deg=float(rng.uniform(-180, 180)),
                                         subframe_offset="random", seed=int(rng.integers(1e6))))
                    i += 1
    return out


def pool(rows: list[dict]) -> dict:
    f1 = [v for r in rows for v in r["f1"].values()]
    out = {"f1": min(f1, default=float("nan")), "f1_med": float(np.median(f1)) if f1 else np.nan}
    for key in ("td", "lo", "td_int", "beta", "d"):
        out[key] = np.abs(np.concatenate([np.asarray(r[key], float) for r in rows])) \
            if rows else np.zeros(0)
    for key in ("missed", "gait_ok", "gait_n", "lead_ok", "lead_n", "expected", "lost",
                "steady_blank"):
        out[key] = sum(r.get(key, 0) for r in rows)
    out["confusions"] = sum((r["confusions"] for r in rows), Counter())
    out["lost_why"] = sum((r.get("lost_why", Counter()) for r in rows), Counter())
    return out


def _q(v: np.ndarray, fps: float | None = None) -> str:
    if not len(v):
        return "-"
    med, p95, mx = np.median(v), np.percentile(v, 95), v.max()
    s = f"{med:.2f} / {p95:.2f} / {mx:.2f}"
    if fps:
        s += f" ({1000 * med / fps:.1f} / {1000 * p95 / fps:.1f} ms)"
    return s


def table(groups: list[tuple[str, dict, float | None]]) -> list[str]:
    lines = ["| set | stance F1 min / median | touchdown \\|err\\| frames med / p95 / max | lift-off "
             "\\|err\\| frames | β \\|err\\| pts | D \\|err\\| pts | gait right | leads right | "
             "strides lost (why) | missed events |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name, p, fps in groups:
        why = ", ".join(f"{k}: {v}" for k, v in p["lost_why"].most_common(3)) or "-"
        gait = f"{p['gait_ok']}/{p['gait_n']}" + (
            f" ({', '.join(f'{k} {v}' for k, v in p['confusions'].most_common(3))})"
            if p["confusions"] else "")
        lines.append(f"| {name} | {p['f1']:.3f} / {p['f1_med']:.3f} | {_q(p['td'], fps)} | "
                     f"{_q(p['lo'], fps)} | "
                     f"{_q(p['beta'])} | {_q(p['d'])} | {gait} | {p['lead_ok']}/{p['lead_n']} | "
                     f"{p['lost']}/{p['expected']} ({why}) | {p['missed']} |")
    return lines


def run(fast: bool, data: Path) -> list[str]:
    specs = synth_grid(fast)
    rows = [(s, synth_case(s)) for s in specs]
    lines = [f"## Synthetic ({len(specs)} motions: {len(GAIT_NAMES)} gaits x "
             f"{sorted({s.fps for s in specs})} fps x legs {sorted({s.leg_length_m for s in specs})}"
             f" m x noise {sorted({s.noise_deg for s in specs})}°; postures, units m/cm/mm and "
             "slopes 0/3/-6° in turn; random sub-frame offsets and headings)", ""]
    groups = []
    for fps in sorted({s.fps for s in specs}):
        sel = [r for s, r in rows if s.fps == fps]
        groups.append((f"{fps:g} fps", pool(sel), fps))
    for noise in sorted({s.noise_deg for s in specs}):
        sel = [r for s, r in rows if s.noise_deg == noise and s.fps >= 30]
        groups.append((f"≥30 fps, noise {noise:g}°", pool(sel), None))
    lines += table(groups)
    lines += ["", "## Real clips (hand labels, tests/data/truth)", ""]
    real, rows_real = [], []
    for clip in REAL:
        r = real_case(clip, data)
        if r is None:
            lines.append(f"- {clip}: data not found under {data}, skipped")
            continue
        real.append((clip, pool([r]), r["fps"]))
        rows_real.append((clip, r))
        lines.append(f"- {clip}: posture {r['pattern']}, bouts {r['bouts']}, stance F1 per limb "
                     + ", ".join(f"{k} {v:.3f}" for k, v in r["f1"].items())
                     + f"; steady strides without gait or reason: {r['steady_blank']}")
    lines += [""] + table(real)
    lines += ["", "### Within the labels' resolution (dogs)", "",
              "Stance F1 per limb; the same with each labelled event free to move by one frame "
              "towards the detection (the labels' stated uncertainty is ±1 frame on gallop "
              "events, ±2 on hind lift-offs); the labels against themselves with every lift-off "
              "one frame later (what one frame at one end of every stance costs); the frames "
              "where detection and labels disagree, and how many of them lie within half a "
              "frame of their labelled sub-frame crossing; the labels' own rule with its "
              "constants moved (`label_rule_variants`: speed fraction 10/15/20%, band "
              "0.5/1/1.5 cm) against the labels, min–max.", "",
              "| clip | limb | stance F1 | labels ±1 frame | labels, lift-offs +1 frame | "
              "frames off (within ½ frame of the label's crossing) | label rule's variants |",
              "|---|---|---|---|---|---|---|"]
    for clip, r in rows_real:
        if clip.startswith("D1_"):
            variants = label_rule_variants(clip, data)
            for k, (f1, within, later, off, near) in r["resolution"].items():
                lo, hi = variants[k]
                lines.append(f"| {clip} | {k} | {f1:.3f} | {within:.3f} | {later:.3f} | "
                             f"{off} ({near}) | {lo:.3f}–{hi:.3f} |")
    lines += ["", "### Named cases (single labelled events, each scored on its own)", ""]
    lines += named_cases(data)
    return lines


TARGETS = """Targets (issue 16): synthetic, every gait, 30 fps and up: 100% of steady strides right,
leads right; β and D within 2 points at ≥ 60 fps and within 4 at 30 fps; touchdown |error| ≤ 0.5
frame median, ≤ 1 frame p95. 24 fps: no gait confused with another; strides that cannot be told
apart get a reason. Real dogs: stance F1 ≥ 0.97 per limb, touchdown |error| ≤ 1 frame median,
≤ 2 p95; no steady stride without a gait or a reason; the gallop strides of D1_010 all kept.
Horses: every steady stride right; posture unguligrade or a reason."""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fast", action="store_true", help="the small grid the tests run")
    ap.add_argument("--out", type=Path, help="also write the tables (markdown) here, replacing "
                    "those of the file from its '## Synthetic' heading on")
    ap.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    args = ap.parse_args()
    lines = run(args.fast, args.data)
    text = "\n".join(lines)
    print(TARGETS + "\n\n" + text)
    if args.out:  # the tables replace those of the file; its text above them is kept
        old = args.out.read_text() if args.out.exists() else ""
        head = old[:old.index("## Synthetic")] if "## Synthetic" in old else ""
        args.out.write_text(head + text + "\n")


if __name__ == "__main__":
    main()
