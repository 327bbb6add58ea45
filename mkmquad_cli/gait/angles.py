"""Joint angles of the leg chains per stride, time-normalized to % of stride and averaged per
bout (mean ± SD curves): the figures lameness and gait work compare."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.gait_types import GaitAnalysis
from ..core.limbs import LIMBS, LimbMap
from ..core.points import Points

#: Samples of a normalized stride (0, 1, ..., 100 %).
PERCENT = np.linspace(0.0, 100.0, 101)


def joint_angles(points: Points, chain: tuple[str, ...]) -> dict[str, np.ndarray]:
    """Included angle (degrees, 180 = straight) at every interior joint of a chain, per frame."""
    idx = [points.index[n] for n in chain]
    out = {}
    for a, j, b in zip(idx, idx[1:], idx[2:], strict=False):
        u = points.positions[:, a] - points.positions[:, j]
        v = points.positions[:, b] - points.positions[:, j]
        with np.errstate(invalid="ignore", divide="ignore"):
            cos = np.sum(u * v, axis=1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
        out[points.names[j]] = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return out


@dataclass
class AngleCurves:
    bout: int
    gait: str
    strides: int
    curves: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]]  # limb -> joint -> (mean, sd)


def bout_angle_curves(points: Points, limb_map: LimbMap, ga: GaitAnalysis) -> list[AngleCurves]:
    """Per bout, per limb and joint: the mean and SD over its strides of the joint angle against
    % of stride (strides resampled to 101 points)."""
    angles = {k: joint_angles(points, limb_map.limbs[k].chain) for k in LIMBS}
    out = []
    for b_i, bout in enumerate(ga.bouts):
        members = ga.strides[bout.first_stride:bout.first_stride + bout.strides]
        curves: dict = {}
        for k in LIMBS:
            curves[k] = {}
            for joint, series in angles[k].items():
                rows = []
                for s in members:
                    seg = series[s.start:s.end + 1]
                    if len(seg) < 2 or not np.isfinite(seg).all():
                        continue
                    x = np.linspace(0.0, 100.0, len(seg))
                    rows.append(np.interp(PERCENT, x, seg))
                if rows:
                    arr = np.array(rows)
                    curves[k][joint] = (arr.mean(axis=0), arr.std(axis=0))
        out.append(AngleCurves(b_i, bout.gait, bout.strides, curves))
    return out


CURVE_COLUMNS = ("bout", "gait", "limb", "joint", "percent", "mean_deg", "sd_deg")


def curves_rows(curves: list[AngleCurves]) -> list[tuple]:
    """`curves_frame`'s rows (tuples of `CURVE_COLUMNS`), without pandas."""
    rows = []
    percent = PERCENT.tolist()
    for c in curves:
        for limb, joints in c.curves.items():
            for joint, (mean, sd) in joints.items():
                rows.extend(zip([c.bout] * len(percent), [c.gait] * len(percent),
                                [limb] * len(percent), [joint] * len(percent), percent,
                                np.asarray(mean, float).tolist(), np.asarray(sd, float).tolist(),
                                strict=True))
    return rows


def curves_frame(curves: list[AngleCurves]):
    """Long table: bout, gait, limb, joint, percent, mean_deg, sd_deg."""
    import pandas as pd

    return pd.DataFrame(curves_rows(curves), columns=list(CURVE_COLUMNS))


#: Joint-name keywords to anatomical joints, tried in order (first match wins): the angle at a
#: chain point is the joint at the proximal end of the bone that starts there.
_FORE_WORDS = (("forearm", "elbow"), ("lowerarm", "elbow"), ("elbow", "elbow"),
               ("upperarm", "shoulder"), ("humer", "shoulder"), ("arm", "shoulder"),
               ("shoulder", "shoulder"), ("hand", "carpus"), ("wrist", "carpus"),
               ("carp", "carpus"), ("finger", "fetlock (MCP)"), ("toe", "fetlock (MCP)"),
               ("phalan", "fetlock (MCP)"), ("fetlock", "fetlock (MCP)"))
_HIND_WORDS = (("upleg", "hip"), ("thigh", "hip"), ("femur", "hip"), ("hip", "hip"),
               ("lowerleg", "stifle"), ("shin", "stifle"), ("knee", "stifle"),
               ("stifle", "stifle"), ("calf", "stifle"), ("foot", "hock"), ("ankle", "hock"),
               ("tars", "hock"), ("hock", "hock"), ("toe", "fetlock (MTP)"),
               ("phalan", "fetlock (MTP)"), ("fetlock", "fetlock (MTP)"), ("leg", "stifle"))
#: By position from the proximal end when the names say nothing (chain from scapula / hip).
_FORE_ORDER = ("shoulder", "elbow", "carpus", "fetlock (MCP)", "pastern", "coffin")
_HIND_ORDER = ("stifle", "hock", "fetlock (MTP)", "pastern", "coffin")


def anatomical_names(chain: tuple[str, ...], limb: str) -> dict[str, str]:
    """Anatomical name of each interior joint of a leg chain (the joints `joint_angles`
    measures): from the joint's own name where it says (LeftForeArm -> elbow, RightUpLeg -> hip,
    LeftFoot -> hock), else by its place in the chain; each name unique within the chain."""
    words, order = (_FORE_WORDS, _FORE_ORDER) if limb.endswith("F") else (_HIND_WORDS,
                                                                         _HIND_ORDER)
    out: dict[str, str] = {}
    for i, joint in enumerate(chain[1:-1]):
        low = joint.lower().replace("_", "").replace(" ", "")
        name = next((a for w, a in words if w in low), None)
        if name is None or name in out.values():
            name = order[i] if i < len(order) else f"joint {i + 2} of the chain"
        if name in out.values():
            name = f"{name} ({joint})"
        out[joint] = name
    return out
