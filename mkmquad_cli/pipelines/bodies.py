"""Target bodies from files: a BVH skeleton, with the posture its own motion shows."""

from __future__ import annotations

from pathlib import Path

from ..core.errors import MkmquadError
from ..core.limbs import LIMBS
from ..detect.limb_map import find_limb_map
from ..encode.morphology import Body, MorphologyError
from ..encode.retarget import PATTERNS
from ..encode.targets import skeleton_target


def body_from_bvh(path: str | Path, explicit: dict | None = None, method: str = "option"
                  ) -> Body:
    """A BVH file as a target body; its posture is the one `detect` finds in its own motion.

    Its limb map is the one `mkmquad info` reports for it (``explicit``: a mapping the user
    gave, `find_limb_map`'s). When the joints' names contradict the geometry (a leg named Left
    that stands on the body's right), retargeting would put the source's left legs where the
    names say and the animal would come back mirrored: that is an error, unless an explicit
    mapping of all four limbs settles it."""
    from .detect import run_detect
    from .load import load

    src = load(path)
    if src.motion is None:
        raise MorphologyError("a target skeleton must be a BVH file", path)
    lm = find_limb_map(src.points, explicit or None, method=method)
    side_doubts = [n for n in lm.notes if "the names say side" in n]
    if side_doubts and not (explicit and set(explicit) >= set(LIMBS)):
        raise MorphologyError(
            "the target's joint names and its geometry disagree on sides ("
            + "; ".join(n.removesuffix("; check the mapping") for n in side_doubts)
            + "): a retarget would mirror the animal. Name all four limbs of the target with "
            "--limbs FILE.toml (or --limb LF=... for each limb)", path)
    try:
        pattern = run_detect(src, lm).support.pattern
    except MkmquadError:
        pattern = None
    if pattern not in PATTERNS:
        pattern = None
    return Body(skeleton_target(src.motion, lm), pattern, src.points.units, str(path), lm)
