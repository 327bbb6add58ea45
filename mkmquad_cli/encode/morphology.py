"""Target bodies for reconstruction: a BVH skeleton, or a morphology given by its lengths.

A morphology file (TOML) names the segment lengths of a quadruped; the body built from it is the
`synth` skeleton (pelvis, spine, chest, neck, head, tail, four five-point legs)::

    units = "m"
    pattern = "unguligrade"            # optional: the posture its feet take in support
    fore = [0.36, 0.38, 0.31, 0.14]    # humerus, radius/ulna, metacarpal, phalanx
    hind = [0.40, 0.40, 0.29, 0.12]    # femur, tibia, metatarsal, phalanx
    trunk = 1.3                        # optional: hip to shoulder (default 1.1 leg lengths)
    shoulder_width = 0.36              # optional (default 0.30 leg lengths)
    hip_width = 0.34                   # optional (default 0.28 leg lengths)"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import MkmquadError
from ..core.limbs import LimbMap
from ..core.motion import Motion
from ..core.points import Points
from ..detect.limb_map import find_limb_map
from ..gait.synth import (
    HIP_WIDTH_LEGLEN,
    MIDSTANCE_EXTENSION,
    SHOULDER_WIDTH_LEGLEN,
    TRUNK_LEGLEN,
    quadruped_skeleton,
)
from .reconstruct import Target
from .retarget import PATTERNS
from .targets import skeleton_target


class MorphologyError(MkmquadError):
    """A morphology file is malformed."""


@dataclass(frozen=True)
class Body:
    target: Target
    pattern: str | None  # the posture of its feet, when known
    units: str
    source: str
    limb_map: LimbMap | None = None  # the map the target's roles came from (as `info` reports)


def read_morphology(path: str | Path) -> Body:
    path = Path(path)
    try:
        with open(path, "rb") as f:
            d = tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise MorphologyError(f"not valid TOML ({e})", path) from None
    except UnicodeDecodeError:
        raise MorphologyError("not UTF-8 text", path) from None

    def lengths(key: str) -> np.ndarray:
        v = d.get(key)
        if not (isinstance(v, list) and len(v) == 4 and all(_positive(x) for x in v[:3])
                and _positive(v[3], allow_zero=True)):
            raise MorphologyError(f"{key!r} must list 4 lengths (upper, lower, metapodial, "
                                  "phalanx; phalanx may be 0)", path)
        return np.array(v, float)

    seg = {"F": lengths("fore"), "H": lengths("hind")}
    leg = float(np.mean([seg["F"].sum(), seg["H"].sum()]))

    def opt(key: str, default: float) -> float:
        v = d.get(key, default)
        if not _positive(v):
            raise MorphologyError(f"{key!r} must be a positive length", path)
        return float(v)

    pattern = d.get("pattern")
    if pattern is not None and pattern not in PATTERNS:
        raise MorphologyError(f"pattern must be one of {', '.join(PATTERNS)}", path)
    units = d.get("units", "unknown")
    if not isinstance(units, str):
        raise MorphologyError("units must be a string", path)
    if seg["F"][3] == 0 or seg["H"][3] == 0:
        raise MorphologyError("this builder makes five-point legs: give a phalanx length > 0 "
                              "(or use --skeleton with a BVH)", path)
    height = {k: MIDSTANCE_EXTENSION * seg[k].sum() for k in "FH"}
    girdle_x = {"F": opt("trunk", TRUNK_LEGLEN * leg), "H": 0.0}
    width = {"F": opt("shoulder_width", SHOULDER_WIDTH_LEGLEN * leg),
             "H": opt("hip_width", HIP_WIDTH_LEGLEN * leg)}
    sk = quadruped_skeleton(seg, height, girdle_x, width, leg)
    motion = Motion(sk, np.zeros((2, sk.n_channels)), 1.0 / 60.0, source=str(path))
    pts = motion.points(units=units)
    lm = find_limb_map(Points(pts.names, pts.positions, pts.fps, units=units,
                              parents=pts.parents, source=str(path), format="bvh"))
    return Body(skeleton_target(motion, lm), pattern, units, str(path), lm)


def _positive(v, allow_zero: bool = False) -> bool:
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    return ok and (v >= 0 if allow_zero else v > 0)
