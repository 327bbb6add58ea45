"""Hand-labelling aid for the real-clip truth files (tests/data/truth/*.toml).

Independent of mkmquad_cli on purpose: its own BVH parser and forward kinematics (numpy + scipy),
its own readers for the VHDC and DeepLabCut tables. It extracts each limb's contact point (paw tip /
hoof marker), draws height and speed per limb with candidate events, and prints candidate
touchdown / lift-off frames by the rule written in README.md. The candidates were then checked
on the plots by eye and corrected where needed (the .toml files record the final judgement).

    python tests/data/truth/label.py fk-check          # FK against dog_mann_reference
    python tests/data/truth/label.py plot CLIP OUTDIR  # figures for one clip
    python tests/data/truth/label.py events CLIP       # candidate events (frames, sub-frame)
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

REPO = Path(__file__).resolve().parents[3]
DATA = Path(os.environ.get("MKMQUAD_TEST_DATA", REPO.parent / "shared" / "data"))
LIMBS = ("LF", "RF", "LH", "RH")


# ---------------------------------------------------------------- BVH + FK (own code)
def read_bvh(path):
    """Return (names, parents, offsets, channels, frames, frame_time); end sites are points too."""
    tokens = Path(path).read_text().split()
    names, parents, offsets, chans = [], [], [], []
    stack, i = [], 0
    while tokens[i] != "MOTION":
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            names.append(tokens[i + 1])
            i += 2
        elif t == "End":
            names.append(names[stack[-1]] + "_end")
            i += 2
        elif t == "{":
            parents.append(stack[-1] if stack else -1)
            stack.append(len(names) - 1)
            offsets.append(None)
            chans.append([])
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            offsets[stack[-1]] = [float(v) for v in tokens[i + 1:i + 4]]
            i += 4
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            chans[stack[-1]] = tokens[i + 2:i + 2 + n]
            i += 2 + n
        else:
            i += 1
    n_frames = int(tokens[i + 2])
    frame_time = float(tokens[i + 5])
    values = np.array(tokens[i + 6:], dtype=float).reshape(n_frames, -1)
    return names, parents, np.array(offsets), chans, values, frame_time


def fk(names, parents, offsets, chans, values):
    """World positions (frames, points, 3). Position channels replace their joint's OFFSET."""
    n_f = values.shape[0]
    pos = np.zeros((n_f, len(names), 3))
    rot = [None] * len(names)
    col = 0
    for j, p in enumerate(parents):
        local = np.tile(offsets[j], (n_f, 1))
        rorder, rcols = "", []
        for c in chans[j]:
            if c.endswith("position"):
                local[:, "XYZ".index(c[0])] = values[:, col]
            else:
                rorder += c[0]
                rcols.append(col)
            col += 1
        r = Rotation.from_euler(rorder, values[:, rcols], degrees=True) if rorder else Rotation.identity(n_f)
        if p < 0:
            pos[:, j] = local
            rot[j] = r
        else:
            pos[:, j] = pos[:, p] + rot[p].apply(local)
            rot[j] = rot[p] * r
    return pos


DOGS = {"D1_007": "D1_007_KAN01_001", "D1_009": "D1_009_KAN01_001",
        "D1_010": "D1_010_KAN01_001", "D1_001": "D1_001_KAN01_001"}
REF = {"D1_007": "dog_walk00", "D1_009": "dog_walk03", "D1_010": "dog_run00"}
# End sites of the four limbs (paw tips): the same kind of point on every limb
DOG_TIPS = {"LF": "LeftHand_end", "RF": "RightHand_end", "LH": "LeftFoot_end", "RH": "RightFoot_end"}


def dog_points(clip):
    names, parents, offsets, chans, values, ft = read_bvh(DATA / "dog_mann" / f"{DOGS[clip]}.bvh")
    return names, fk(names, parents, offsets, chans, values), 1.0 / ft


def fk_check():
    for clip, ref in REF.items():
        names, pos, fps = dog_points(clip)
        r = np.loadtxt(DATA / "dog_mann_reference" / f"{ref}_joint_pos.txt", delimiter=",").reshape(-1, 27, 3)
        m = pos / 100.0
        m[:, :, [0, 2]] -= m[0, 0, [0, 2]]
        err = np.abs(m - r).max()
        print(f"{clip}: frames {len(m)} vs {len(r)}, max |FK - reference| = {err:.2e} m")


# ---------------------------------------------------------------- horses
VHDC = {"walk1": "Horse1_M1_walk1_kinematics.txt", "trot1": "Horse1_M1_trot1_kinematics.txt"}
DLC = "20210201 JONES WALK_12_1612185743461DLC_resnet101_Main_Model_FullResNov1shuffle1_1030000.csv"


def vhdc_points(name):
    a = np.loadtxt(DATA / "horse_vhdc" / VHDC[name], delimiter=",").reshape(-1, 7, 3)
    # columns: Head, Withers, Sacrum, FL, FR, HL, HR; metres, Z up
    return {"LF": a[:, 3], "RF": a[:, 4], "LH": a[:, 5], "RH": a[:, 6]}


def dlc_points():
    lines = (DATA / "horse_dlc" / DLC).read_text().splitlines()
    parts = lines[1].split(",")[1:]
    a = np.array([[float(v) for v in ln.split(",")[1:]] for ln in lines[3:]])
    get = lambda bp: a[:, [k for k, p in enumerate(parts) if p == bp]]  # noqa: E731
    return {k: get(bp) for k, bp in (("LF", "LeftFrontHoof"), ("RF", "RightFrontHoof"),
                                     ("LH", "LeftHindHoof"), ("RH", "RightHindHoof"))}, parts


def clip_signals(clip):
    """Per limb: (height above its floor, horizontal speed per second), fps, units."""
    if clip in DOGS:
        names, pos, fps = dog_points(clip)
        out = {}
        for limb, tip in DOG_TIPS.items():
            p = pos[:, names.index(tip)]
            h = p[:, 1]
            v = np.gradient(p[:, [0, 2]], axis=0) * fps
            out[limb] = (h, np.linalg.norm(v, axis=1))
        return out, fps, "cm"
    if clip in VHDC:
        pts, fps = vhdc_points(clip), 60.0
        speed = {k: np.linalg.norm(np.gradient(p[:, :2], axis=0) * fps, axis=1) for k, p in pts.items()}
        return {k: (p[:, 2], speed[k]) for k, p in pts.items()}, fps, "m"
    if clip == "jones_walk":
        pts, _ = dlc_points()
        fps = 15.0
        return {k: (-p[:, 1], np.abs(np.gradient(p[:, 0]) * fps)) for k, p in pts.items()}, fps, "px"
    raise SystemExit(f"unknown clip {clip}")


def plot(clip, outdir, lo=None, hi=None, events=None):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    sig, fps, units = clip_signals(clip)
    n = len(next(iter(sig.values()))[0])
    lo, hi = lo or 0, hi or n
    fig, axes = plt.subplots(8, 1, figsize=(22, 20), sharex=True)
    f = np.arange(n)
    for k, limb in enumerate(LIMBS):
        h, v = sig[limb]
        axh, axv = axes[2 * k], axes[2 * k + 1]
        axh.plot(f[lo:hi], h[lo:hi], ".-", ms=3)
        axh.set_ylabel(f"{limb} h {units}")
        axv.plot(f[lo:hi], v[lo:hi], ".-", ms=3, color="C1")
        axv.set_ylabel(f"{limb} v {units}/s")
        base = np.percentile(h[lo:hi], 5)
        axh.set_ylim(base - 0.2 * (np.percentile(h, 95) - base), np.percentile(h[lo:hi], 99))
        axv.set_ylim(0, np.percentile(v[lo:hi], 99))
        if events and limb in events:
            for td in events[limb]["td"]:
                if lo <= td < hi:
                    axh.axvline(td, color="g")
                    axv.axvline(td, color="g")
            for lf in events[limb]["lo"]:
                if lo <= lf < hi:
                    axh.axvline(lf, color="r")
                    axv.axvline(lf, color="r")
        for ax in (axh, axv):
            ax.grid(True, which="both", alpha=0.3)
            ax.set_xticks(np.arange(lo - lo % 10, hi, 10))
            ax.set_xticks(np.arange(lo, hi), minor=True)
    axes[-1].set_xlabel("frame")
    fig.suptitle(f"{clip} ({fps:g} fps) green = touchdown, red = lift-off (last stance frame + 1)")
    fig.tight_layout()
    out = Path(outdir) / f"{clip}_{lo}_{hi}.png"
    fig.savefig(out, dpi=60)
    print(out)


# ---------------------------------------------------------------- candidate events
BAND = {"cm": 1.0, "m": 0.01, "px": 8.0}   # touchdown: within this of the stance's floor level
RISE = {"cm": 3.0, "m": 0.03, "px": 25.0}  # lift-off at the latest: risen this far above it


def runs(mask):
    """Half-open [start, end) runs of True."""
    d = np.diff(np.r_[0, mask.astype(int), 0])
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def crossing(y, k, level):
    """Sub-frame time in [k-1, k] where y crosses level between frames k-1 and k (linear)."""
    if k <= 0 or y[k - 1] == y[k]:
        return float(k)
    t = (level - y[k - 1]) / (y[k] - y[k - 1])
    return float(k - 1 + min(max(t, 0.0), 1.0))


DESC = {"cm": 6.0, "m": 0.06, "px": 20.0}   # descent ended: sinking slower than this per second
PEAK = {"cm": 50.0, "m": 0.5, "px": 150.0}  # the least swing peak speed (per second)


def candidates(clip, frac=0.15):
    """Per limb: stance intervals [td, lo) and sub-frame td_sub / lo_sub, by the README rule.

    Each swing is a peak of the contact point's horizontal speed (>= PEAK) in which the point
    rises at least RISE above the lower of its neighbouring stance levels. With V the swing's
    peak speed: lift-off (the half-open end of the stance before) is the first frame of the
    rising flank at >= frac*V; touchdown is the first frame after the peak that is slower than
    frac*V and either within BAND of the following stance's level (10th percentile of its
    heights) or no longer descending (sinking slower than DESC): a settling paw is down.
    """
    from scipy.signal import find_peaks
    sig, fps, units = clip_signals(clip)
    out = {}
    for limb, (h, v) in sig.items():
        n = len(h)
        peaks, _ = find_peaks(np.r_[0.0, v, 0.0], height=PEAK[units], prominence=PEAK[units])
        peaks = np.clip(peaks - 1, 0, n - 1)           # a swing may run into the clip's edges
        swings = []
        for k in peaks:
            thr = frac * v[k]
            a = k
            while a > 0 and v[a - 1] >= thr:
                a -= 1
            b = k
            while b < n and v[b] >= thr:
                b += 1
            if swings and a <= swings[-1][1]:          # the same swing (no slow frame between)
                swings[-1] = (swings[-1][0], max(b, swings[-1][1]), max(swings[-1][2], v[k]))
            else:
                swings.append((a, b, v[k]))
        # stance levels between swings; touchdown refined by the height band
        edges = [0] + [x for s_ in swings for x in s_[:2]] + [n]
        spans = [(edges[2 * i], edges[2 * i + 1]) for i in range(len(swings) + 1)]
        levels = [float(np.percentile(h[a:b], 10)) if b > a else float(h[min(a, n - 1)]) for a, b in spans]
        kept = []
        for i, (a, b, vmax) in enumerate(swings):
            rise = h[a:b].max() - min(levels[i], levels[i + 1])
            if rise < RISE[units]:
                continue                                # a slide or a scuff, not a step
            thr, band = frac * vmax, levels[i + 1] + BAND[units]
            td = b                                     # a settling paw: down, slow, no longer descending
            dh = np.gradient(h) * fps
            while td < n and h[td] > band and not (v[td] < thr and dh[td] > -DESC[units]):
                td += 1
            kept.append({"lo": int(a), "td": int(td), "vmax": float(vmax), "thr": float(thr),
                         "lo_sub": crossing(v, a, thr) if a > 0 else float(a),
                         "td_sub": (max(crossing(v, b, thr), crossing(h, td, band) if td > b else b - 1.0)
                                    if td < n else float(n))})
        # stance intervals [td, next lo)
        ev, start, start_sub = [], 0, 0.0
        for s_ in kept:
            if s_["lo"] > start:
                ev.append({"td": start, "lo": s_["lo"], "td_sub": start_sub, "lo_sub": s_["lo_sub"]})
            start, start_sub = s_["td"], s_["td_sub"]
        if start < n - 2:                               # not a landing in the last two frames
            ev.append({"td": start, "lo": n, "td_sub": start_sub, "lo_sub": float(n)})
        out[limb] = ev
    return out, fps, units


def plateaus(x, band=10.0, min_len=4, gap=2):
    """DLC side view: stance = a plateau of the hoof's image x (within band px of the plateau's
    median); excursions of <= gap frames that come back (identity swaps, jitter) stay inside."""
    n = len(x)
    still = np.abs(np.diff(x, prepend=x[0])) < band
    ev = []
    for a, b in runs(still):
        if b - a < min_len - 1:
            continue
        med = np.median(x[a:b])
        s, e = a, b
        while s > 0 and abs(x[s - 1] - med) <= band:
            s -= 1
        while e < n and (abs(x[e] - med) <= band or
                         any(abs(x[j] - med) <= band for j in range(e + 1, min(e + 1 + gap, n)))):
            e += 1
        while e > s and abs(x[e - 1] - med) > band:
            e -= 1
        if ev and s <= ev[-1]["lo"]:
            ev[-1]["lo"] = max(e, ev[-1]["lo"])
            continue
        ev.append({"td": int(s), "lo": int(e), "x": float(med)})
    for c in ev:                        # no sub-frame estimate at 15 fps: the frames themselves
        c["td_sub"], c["lo_sub"] = float(c["td"]), float(c["lo"])
    return ev


SOURCES = {"D1_007": "dog_mann/D1_007_KAN01_001.bvh", "D1_009": "dog_mann/D1_009_KAN01_001.bvh",
           "D1_010": "dog_mann/D1_010_KAN01_001.bvh", "D1_001": "dog_mann/D1_001_KAN01_001.bvh",
           "walk1": "horse_vhdc/Horse1_M1_walk1_kinematics.txt",
           "trot1": "horse_vhdc/Horse1_M1_trot1_kinematics.txt", "jones_walk": "horse_dlc/" + DLC}
POINTS = {"dog": {k: v.replace("_end", " End Site") for k, v in DOG_TIPS.items()},
          "vhdc": {"LF": "FL hoof marker", "RF": "FR hoof marker",
                   "LH": "HL hoof marker", "RH": "HR hoof marker"},
          "dlc": {"LF": "LeftFrontHoof", "RF": "RightFrontHoof", "LH": "LeftHindHoof", "RH": "RightHindHoof"}}
# Judged on the plots (see README): the DeepLabCut left/right identity swaps split a stance in two.
MERGE = {"jones_walk": {"RF": [(24, 41), (72, 90)], "RH": [(0, 10), (42, 58), (114, 128)]}}


def final_events(clip):
    if clip == "jones_walk":
        ev = {k: plateaus(p[:, 0]) for k, p in dlc_points()[0].items()}
        for limb, spans in MERGE[clip].items():
            for a, b in spans:
                inside = [c for c in ev[limb] if c["td"] >= a and c["lo"] <= b]
                keep = [c for c in ev[limb] if c not in inside]
                keep.append({"td": a, "lo": b, "td_sub": float(a), "lo_sub": float(b)})
                ev[limb] = sorted(keep, key=lambda c: c["td"])
        return ev, 15.0, "px"
    ev, fps, units = candidates(clip)
    n = len(next(iter(clip_signals(clip)[0].values()))[0])
    for limb in ev:                 # under 3 frames against a clip edge: cannot be told, left out
        ev[limb] = [c for c in ev[limb] if not ((c["td"] == 0 or c["lo"] >= n) and c["lo"] - c["td"] < 3)]
    return ev, fps, units


NOTES = {
    "D1_007": [
        "sits until ~frame 60, stands up, then paces (LF lands ~8% of a stride after LH, RF ~55%)",
        "first steps (RF lift-off 47, LF 71, LH 83) are slow (swing peaks 120-250 cm/s): +-2 frames",
        "hind lift-offs: the paw tip (End Site 10.8 cm below the hock) rises 2-3 cm and its speed "
        "climbs over 4-6 frames before the swing (heel roll of a toe-less skeleton): +-2 frames",
        "RH has no lift-off at the end: its last stance runs into the clip's end"],
    "D1_009": [
        "pace to ~frame 370, trot from ~400 (LF ~45%, RF ~90% of the LH stride); transition strides "
        "(LH touchdowns 349-402) are neither",
        "first steps (LF 158, RF 175, RH 165, LH 185 lift-offs) from standing: +-2 frames",
        "hind lift-offs gradual as in D1_007: +-2 frames; fore touchdowns sharp: +-1 frame",
        "fore paws show a 1-frame speed bump (20-50 cm/s) right after touchdown (impact): not a lift-off"],
    "D1_010": [
        "sits until ~frame 340-385 (fore paws leave first), then a rotary gallop: LH 0%, LF ~18%, "
        "RF ~35%, RH ~82% (-18%) of the LH stride; stances 6-10 frames",
        "LF touchdown 376 is a settling paw: down and slow (7-11 cm/s) and no longer descending at "
        "3.5 cm while its later level is 2.2 cm; a 1-frame slide (121 cm/s) at 372 follows a first "
        "contact near 372 -- 372 is defensible too (doubtful by 4 frames)",
        "gallop events are sharp (speed falls from ~600 cm/s within 2 frames): +-1 frame",
        "RH touchdown 563 is 4 frames before the clip's end"],
    "D1_001": [
        "a negative control: stands; one shuffle of each limb around frames 640-770 and a few steps "
        "at the clip's end (1500-1531); no locomotion strides",
        "the shuffle's swings are slow (peaks 100-200 cm/s): the 15% threshold is 15-30 cm/s, so "
        "these events are +-2 frames; LF 666-690 settles by 1 cm after touchdown",
        "RH descends in the last frames (1527-1531) without a visible landing: not labelled"],
    "walk1": [
        "frame rate not in the file: 60 Hz (session M1), consistent with 1.09 s walk strides "
        "(120 Hz would give 0.55 s, too short for a horse walk)",
        "lateral-sequence walk: LF ~23%, RH ~51%, RF ~71% of the LH stride",
        "lift-off is toe-off, the end of breakover: the hoof marker rises 2-4 cm during the 3-5 "
        "frames before it (heel lift while the toe is still down); a height rule would read "
        "breakover onset instead, 3-5 frames earlier",
        "the treadmill's belt speed was re-added by the processing repo: stance hooves still move "
        "0.1-0.3 m/s, swing peaks ~5 m/s"],
    "trot1": [
        "60 Hz as walk1; trot with 0.69 s strides: LF ~45%, RF ~95%, RH ~51% of the LH stride "
        "(diagonal LH+RF lands ~5% apart)",
        "lift-off is toe-off (end of breakover), as in walk1",
        "the first 1-2 frames (RF, LH lifting off) are too short to judge and are not labelled"],
    "jones_walk": [
        "DeepLabCut 2-D side view, 15 fps: 1 frame = 67 ms, no sub-frame estimate (the sub-frame "
        "fields repeat the frames); every event +-1 frame",
        "stance = a plateau of the hoof's image x within 10 px of its median (rule hoof-x-plateau)",
        "left/right identity swaps split stances: RF 24-41 (swap with LF at 30-32), RF 72-90 (78-80), "
        "RH 0-10 (3-4), RH 42-58 (49-51), RH 114-128 (120) were merged by eye",
        "LH touchdown 5 doubtful: frames 0-4 read the RH hoof's position (swap); it may be earlier",
        "lateral-sequence walk: LF ~29%, RH ~54%, RF ~79% of the LH stride, 1.6 s strides"],
}


# The gait of each locomotion segment, read from these footfalls (phases of the LH stride, see
# README): [first frame, end frame), gait. Strides between segments (transitions) are not judged.
GAITS = {
    "D1_007": [(90, 593, "pace")],
    "D1_009": [(200, 350, "pace"), (400, 548, "trot")],
    "D1_010": [(400, 567, "rotary_gallop")],
    "D1_001": [],
    "walk1": [(0, 600, "walk")],
    "trot1": [(0, 600, "trot")],
    "jones_walk": [(0, 128, "walk")],
}


def summary(clip):
    """Per stride of LH (touchdown to touchdown): duty factors and the phases of the others."""
    ev, fps, _ = final_events(clip)
    tds = {k: np.array([c["td_sub"] for c in v if c["td"] > 0]) for k, v in ev.items()}
    ref = tds["LH"]
    for t0, t1 in zip(ref[:-1], ref[1:], strict=True):
        T = t1 - t0
        row = [f"{t0:7.1f} T={T / fps:.3f}s"]
        for limb in LIMBS:
            after = tds[limb][(tds[limb] >= t0 - 0.5 * T) & (tds[limb] < t1 - 0.5 * T + 1e-9)]
            ph = ((after[0] - t0) / T) % 1.0 if len(after) else float("nan")
            row.append(f"{limb} ph={100 * ph:5.1f}")
        print(" ".join(row))


RULES = {"dog": "paw-speed-band", "vhdc": "hoof-speed-band", "dlc": "hoof-x-plateau"}


def write_toml(clip, path):
    ev, fps, units = final_events(clip)
    kind = "dog" if clip in DOGS else ("vhdc" if clip in VHDC else "dlc")
    n = len(next(iter(clip_signals(clip)[0].values()))[0])
    out = [f'clip = "{clip}"', f'source = "{SOURCES[clip]}"', f"fps = {fps:.6g}", f"frames = {n}",
           f'units = "{units}"', f'rule = "{RULES[kind]}"',
           'sub_frame = "a crossing at t frames lies between frames floor(t) and floor(t)+1"',
           'judged_by = "acc16 helper session, by eye on per-limb height and speed plots"',
           'how = "candidates from tests/data/truth/label.py (own FK and readers, no mkmquad_cli), '
           'each checked on the plots; corrections and doubts in [notes]"', ""]
    for limb in LIMBS:
        cs = ev[limb]
        out.append(f"[limbs.{limb}]")
        out.append(f'point = "{POINTS[kind][limb]}"')
        out.append("# stance: half-open [touchdown frame, lift-off frame); lift-off = first swing frame")
        out.append("stance = [" + ", ".join(f"[{c['td']}, {c['lo']}]" for c in cs) + "]")
        out.append(f"starts_in_stance = {'true' if cs and cs[0]['td'] == 0 else 'false'}")
        out.append(f"ends_in_stance = {'true' if cs and cs[-1]['lo'] >= n else 'false'}")
        td = [c for c in cs if c["td"] > 0]
        lo = [c for c in cs if c["lo"] < n]
        out.append("touchdown = [" + ", ".join(str(c["td"]) for c in td) + "]")
        out.append("lift_off = [" + ", ".join(str(c["lo"]) for c in lo) + "]")
        out.append("# sub-frame (continuous) estimates in frames: the crossing of the rule's threshold")
        out.append("touchdown_subframe = [" + ", ".join(f"{c['td_sub']:.2f}" for c in td) + "]")
        out.append("lift_off_subframe = [" + ", ".join(f"{c['lo_sub']:.2f}" for c in lo) + "]")
        out.append("")
    for a, b, g in GAITS[clip]:
        out += ["[[gait]]", f"start = {a}", f"end = {b}", f'gait = "{g}"', ""]
    out.append("[notes]")
    out.append("doubts = [")
    out += [f'  "{t}",' for t in NOTES[clip]]
    out.append("]")
    Path(path).write_text("\n".join(out) + "\n")


if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "fk-check":
        fk_check()
    elif cmd == "plot":
        ev = final_events(sys.argv[2])[0]
        ev = {k: {"td": [c["td"] for c in v], "lo": [c["lo"] for c in v]} for k, v in ev.items()}
        plot(sys.argv[2], sys.argv[3], *(int(a) for a in sys.argv[4:6]), events=ev)
    elif cmd == "summary":
        summary(sys.argv[2])
    elif cmd == "write":
        write_toml(sys.argv[2], sys.argv[3])
    elif cmd == "events":
        ev = final_events(sys.argv[2])[0]
        for limb, cs in ev.items():
            print(limb, " ".join(f"[{c['td']},{c['lo']})" for c in cs))
