"""Target bodies from files: a BVH skeleton, with the posture its own motion shows."""

from __future__ import annotations

from pathlib import Path

from ..core.errors import MkmquadError
from ..detect.limb_map import find_limb_map
from ..encode.morphology import Body, MorphologyError
from ..encode.retarget import PATTERNS
from ..encode.targets import skeleton_target


def body_from_bvh(path: str | Path) -> Body:
    """A BVH file as a target body; its posture is the one `detect` finds in its own motion."""
    from .detect import run_detect
    from .load import load

    src = load(path)
    if src.motion is None:
        raise MorphologyError("a target skeleton must be a BVH file", path)
    lm = find_limb_map(src.points)
    try:
        pattern = run_detect(src, lm).support.pattern
    except MkmquadError:
        pattern = None
    if pattern not in PATTERNS:
        pattern = None
    return Body(skeleton_target(src.motion, lm), pattern, src.points.units, str(path))
