"""The `track` pipeline: 2-D tracks refilled from their video, from a pose file (optionally with
its left/right swaps repaired first) or from a few keyframes."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..core.errors import MkmquadError
from ..core.points import Points
from ..core.source import Source
from ..detect.swaps import Repair, repair_swaps
from ..detect.track import FillReport, TrackParams, fill_from_video, keyframe_points, video_info
from .load import InputOptions, limb_map_of, open_input

#: Samples of a pose file under this confidence are refilled from the video.
REFILL_BELOW = 0.9


@dataclass
class Refill:
    points: Points  # the filled tracks
    report: FillReport
    repairs: list[Repair] | None  # the swaps undone (--repair), or None


def below(points: Points, min_likelihood: float) -> Points:
    """``points`` with the samples under ``min_likelihood`` missing (NaN)."""
    if points.confidence is None:
        return points
    pos = points.positions.copy()
    pos[points.confidence < min_likelihood] = np.nan
    return replace(points, positions=pos, meta={**points.meta, "min_likelihood": min_likelihood})


def refill_tracks(video: str | Path, inputs: InputOptions = InputOptions(),
                  init_from: str | Path | None = None, keyframes: str | Path | None = None,
                  refill_below: float = REFILL_BELOW, max_gap: int = 8, repair: bool = False,
                  progress: Callable[[int], None] = lambda i: None) -> Refill:
    """Fill the tracks of ``init_from`` (a pose file) or ``keyframes`` from ``video``.

    Parameters
    ----------
    video : str or Path
        The video the tracks come from (any format OpenCV reads).
    inputs : InputOptions
        How to read the pose file; ``min_likelihood`` is what the swap repair judges on.
    init_from, keyframes : str or Path, optional
        Exactly one: a pose file whose samples under ``refill_below`` are refilled, or
        keyframes (frame, point, x, y) between which every frame is filled.
    refill_below : float
        Confidence under which a pose-file sample is refilled from the video.
    max_gap : int
        Longest gap (frames) filled by optical flow; longer ones are interpolated.
    repair : bool
        Undo left/right identity swaps of the pose file first.
    progress : callable
        Called with each frame index as the video is read.

    Returns
    -------
    Refill
        The filled points, the fill report and the repairs made.
    """
    if (init_from is None) == (keyframes is None):
        raise MkmquadError("give one of a pose file (--init-from) and keyframes (--keyframes)")
    if repair and init_from is None:
        raise MkmquadError("--repair works on a pose file: give --init-from")
    n, fps, width, height = video_info(video)
    candidates = raw = None
    if init_from is not None:
        # read once, every sample: the unsure ones are refilled, and kept as the pose file put
        # them where the flow confirms one
        raw = open_input(init_from, replace(inputs, fps=inputs.fps or fps or None,
                                            min_likelihood=0.0)).points
        candidates = raw.positions
        pts = below(raw, refill_below)
    else:
        pts = keyframe_points(keyframes, n, fps or 30.0, width, height)
    repairs = None
    try:
        lm = limb_map_of(Source(points=pts), inputs)
        scale = lm.limbs["LF"].length
    except MkmquadError:
        if repair:
            raise
        scale = 0.25 * height  # no legs known: a quarter of the image height as body scale
    if repair:
        # Judged on every sample `detect` would read (not only the sure ones): a sure hoof
        # labelled as its unsure partner is a doubled label only while the partner is there.
        judged = below(raw, inputs.min_likelihood)
        fixed, repairs = repair_swaps(judged, lm)
        # the pose file's own samples as candidates, as repaired where they were judged
        was_judged = np.isfinite(judged.positions).all(axis=2)
        candidates = np.where((was_judged | np.isfinite(fixed.positions).all(axis=2))[..., None],
                              fixed.positions, raw.positions)
        pts = below(fixed, refill_below)
    filled, report = fill_from_video(video, pts, scale, TrackParams(max_gap_frames=max_gap),
                                     progress=progress, candidates=candidates)
    return Refill(filled, report, repairs)
