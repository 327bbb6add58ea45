"""A source file to a seamless loop of one of its bouts (detect, classify, encode, cut)."""

from __future__ import annotations

from ..core.normalized import NormalizedMotion
from ..encode.cut import bout_loop
from ..encode.generic_skeleton import EncodeError


def source_loop(source, bout: int = 0) -> NormalizedMotion:
    """A loaded motion (`io.registry.Source`) detected, encoded and its bout ``bout`` looped:
    the cyclic motion the engine plays."""
    from ..detect.limb_map import find_limb_map
    from ..gait.params import GaitParams
    from .classify import classify_detection
    from .detect import run_detect
    from .encode import encode_source

    det = run_detect(source, find_limb_map(source.points))
    ga = classify_detection(det, GaitParams())
    if not ga.bouts:
        raise EncodeError("no bout to loop (two or more steady strides of one gait)",
                          source.points.source)
    return bout_loop(encode_source(source, det), ga, bout)
