"""Filling the gaps of 2-D tracks from the video: propagation *between* known positions.

Trackers started from one frame lose a swinging hoof within a few frames; between two trusted
samples, pyramidal Lucas-Kanade optical flow run forwards from the first and backwards from the
second, blended by distance to each, is more accurate than interpolation — and where the two
directions disagree a shape-preserving interpolation (PCHIP) through the point's known samples
is kept. Every filled sample gets a confidence. Frames are read once, in order, with a buffer of
a few frames (memory does not grow with the video).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..core.errors import VideoError
from ..core.points import Points


@dataclass(frozen=True)
class TrackParams:
    max_gap_frames: int = 8  # longer gaps are interpolated only (confidence 0.1)
    # Chosen by measurement on the Bob walk video (2208 x 1242, 15 fps), hiding single confident
    # DeepLabCut samples: windows 21/41/81 px, 3/5 levels, thresholds 2/5/10% -> 41 px, 5 levels
    # and 5% gave the lowest median and p90 error (see the issue note).
    window_px: int = 41  # Lucas-Kanade window
    levels: int = 5  # pyramid levels
    #: Forward and backward estimates further apart than this fraction of the body scale
    #: (withers height) mean the flow lost the point: the interpolation is kept.
    disagreement_body: float = 0.05


@dataclass
class FillReport:
    filled: int
    by_flow: int
    by_line: int
    too_long: int
    by_pose: int = 0  # the pose file's own low-likelihood sample, confirmed by one flow direction

    def to_dict(self) -> dict:
        return self.__dict__.copy()


def _gray(frame):
    import cv2

    return cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if frame.ndim == 3 else frame


def _flow(a, b, xy, params: TrackParams):
    """Track points ``xy`` (n, 2) from image ``a`` to image ``b``; NaN where lost."""
    import cv2

    p0 = np.ascontiguousarray(xy, np.float32).reshape(-1, 1, 2)
    p1, status, _ = cv2.calcOpticalFlowPyrLK(
        a, b, p0, None, winSize=(params.window_px, params.window_px), maxLevel=params.levels,
        criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 30, 0.01))
    out = p1.reshape(-1, 2).astype(float)
    out[status.ravel() == 0] = np.nan
    return out


def fill_from_video(video: str | Path, points: Points, scale_px: float,
                    params: TrackParams = TrackParams(),
                    progress: Callable[[int], None] = lambda i: None,
                    candidates: np.ndarray | None = None) -> tuple[Points, FillReport]:
    """Fill the missing (NaN) samples of 2-D ``points`` from ``video``.

    ``scale_px``: the body scale in pixels (withers height) that the disagreement threshold is a
    fraction of. ``candidates`` (frames, points, 2): the pose file's own positions for the
    samples it was unsure of; where the two flow directions disagree, such a sample is kept if
    one of them confirms it (a planted hoof tracked back from its next sure sample), before the
    interpolation. Returns the filled points (confidence: 1 known, 0.1-0.9 filled) and a report.
    """
    import cv2

    if points.dims != 2:
        raise VideoError("video tracking fills 2-D image tracks", video)
    pos = points.positions.copy()
    n, k = pos.shape[:2]
    known = np.isfinite(pos).all(axis=2)
    conf = np.where(known, 1.0, 0.0) if points.confidence is None else np.where(
        known, points.confidence, 0.0)
    # gaps per point: (point, first missing, first known after)
    gaps = []
    for j in range(k):
        m = ~known[:, j]
        edges = np.flatnonzero(np.diff(np.concatenate([[0], m.astype(np.int8), [0]])))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            if a > 0 and b < n:
                gaps.append((j, int(a), int(b)))
    curve = _interpolant(pos, known)
    report = FillReport(0, 0, 0, 0)
    cap = cv2.VideoCapture(str(video))
    if not cap.isOpened():
        raise VideoError("cannot read this video (missing, damaged or an unknown codec)", video)
    try:
        n_video = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        if n_video and n_video != n:
            raise VideoError(f"the video has {n_video} frames, the tracks {n}: they do not "
                             "belong together", video)
        by_end: dict[int, list] = {}
        for g in gaps:
            by_end.setdefault(g[2], []).append(g)
        buf: deque = deque(maxlen=params.max_gap_frames + 2)  # (frame index, gray image)
        f = 0
        while f < n:
            ok, frame = cap.read()
            if not ok:
                raise VideoError(f"the video ends at frame {f}, the tracks have {n}", video)
            buf.append((f, _gray(frame)))
            ending = by_end.get(f, [])
            if ending:
                frames = dict(buf)
                for (j, a, b), chains in zip(ending, _propagate(frames, ending, pos, params),
                                             strict=True):
                    _fill_gap(pos, conf, j, a, b, chains, curve[a:b, j], scale_px, params,
                              report, None if candidates is None else candidates[a:b, j])
            progress(f)
            f += 1
    finally:
        cap.release()
    return replace(points, positions=pos, confidence=conf), report


def _interpolant(pos: np.ndarray, known: np.ndarray) -> np.ndarray:
    """Each point's known samples joined by a shape-preserving cubic (PCHIP): where the flow
    cannot be trusted. Unlike a straight line it does not overshoot, and a hoof planted on one
    side of a gap leaves (or reaches) the ground with zero speed instead of lifting at once."""
    from scipy.interpolate import PchipInterpolator

    out = np.full_like(pos, np.nan)
    frames = np.arange(len(pos))
    for j in range(pos.shape[1]):
        have = np.flatnonzero(known[:, j])
        if len(have) >= 2:
            inside = frames[have[0]:have[-1] + 1]
            out[inside, j] = PchipInterpolator(have, pos[have, j], axis=0)(inside)
    return out


def _propagate(frames: dict, gaps: list, pos: np.ndarray, params: TrackParams) -> list:
    """Forward and backward flow chains (each (length, 2)) of the ``gaps`` (point, first
    missing, first known after) that end at the same frame, or None for a gap the buffer does
    not cover. All the gaps' points cross a frame pair in one flow call: each call builds both
    images' pyramids, the costly part."""
    ok = [b - a <= params.max_gap_frames and all(f in frames for f in range(a - 1, b + 1))
          for _, a, b in gaps]
    todo = [g for g, good in zip(gaps, ok, strict=True) if good]
    chains = {g: (np.full((g[2] - g[1], 2), np.nan), np.full((g[2] - g[1], 2), np.nan))
              for g in todo}
    if todo:
        b = todo[0][2]
        first = min(a for _, a, _ in todo)
        for direction in (0, 1):  # forwards from a - 1, backwards from b
            p = {g: pos[g[1] - 1, g[0]] if direction == 0 else pos[b, g[0]] for g in todo}
            steps = range(first, b) if direction == 0 else range(b - 1, first - 1, -1)
            for f in steps:  # a chain that lost its point stays lost (NaN)
                live = [g for g in todo if g[1] <= f and np.isfinite(p[g]).all()]
                if not live:
                    continue
                src = frames[f - 1] if direction == 0 else frames[f + 1]
                moved = _flow(src, frames[f], np.array([p[g] for g in live]), params)
                for g, q in zip(live, moved, strict=True):
                    p[g] = q
                    chains[g][direction][f - g[1]] = q
    return [chains.get(g) for g in gaps]


def _fill_gap(pos, conf, j, a, b, chains, curve, scale_px, params, report,
              candidate=None) -> None:
    """Fill the gap [a, b) of point ``j``: the flow chains blended where they agree, else the
    pose file's confirmed sample, else ``curve`` (the interpolation through known samples)."""
    length = b - a
    t = (np.arange(a, b) - (a - 1)) / (b - (a - 1))
    report.filled += length
    if chains is None:  # too long, or longer than the frame buffer
        pos[a:b, j] = curve
        conf[a:b, j] = 0.1
        report.too_long += length
        return
    fwd, bwd = chains
    blend = fwd * (1 - t)[:, None] + bwd * t[:, None]
    gap = np.linalg.norm(fwd - bwd, axis=1)
    agree = np.isfinite(gap) & (gap <= params.disagreement_body * scale_px)
    tol = params.disagreement_body * scale_px
    confirmed = np.zeros(length, bool)
    if candidate is not None:
        with np.errstate(invalid="ignore"):
            confirmed = ~agree & ((np.linalg.norm(candidate - fwd, axis=1) <= tol)
                                  | (np.linalg.norm(candidate - bwd, axis=1) <= tol))
    pos[a:b, j] = np.where(agree[:, None], blend, np.where(confirmed[:, None], candidate, curve)
                           if candidate is not None else curve)
    c = np.exp(-np.nan_to_num(gap, nan=np.inf) / tol)
    conf[a:b, j] = np.where(agree, 0.5 + 0.4 * c, np.where(confirmed, 0.7, 0.2))
    report.by_flow += int(agree.sum())
    report.by_pose += int(confirmed.sum())
    report.by_line += int((~agree & ~confirmed).sum())


def keyframe_points(path: str | Path, n_frames: int, fps: float, width: int, height: int,
                    source: str = "") -> Points:
    """Points from a keyframe table (``frame, point, x, y``: what a person clicks in any
    annotation tool), NaN elsewhere. Keyframes outside the image or past the end are errors."""
    import pandas as pd

    from ..core.errors import TrackFormatError

    path = Path(path)
    try:
        if path.suffix.lower() == ".toml":
            import tomllib

            data = tomllib.loads(path.read_text(encoding="utf-8"))
            df = pd.DataFrame(data.get("keyframes", []))
        else:
            df = pd.read_csv(path)
    except Exception as e:  # any unreadable table is the same user error
        raise TrackFormatError(f"unreadable keyframes: {str(e).splitlines()[0]}", path) from None
    missing = [c for c in ("frame", "point", "x", "y") if c not in df.columns]
    if missing:
        raise TrackFormatError(f"keyframes need columns frame, point, x, y (missing "
                               f"{', '.join(missing)})", path, 1)
    names = tuple(dict.fromkeys(str(p) for p in df["point"]))
    pos = np.full((n_frames, len(names), 2), np.nan)
    for i, row in enumerate(df.itertuples(index=False), start=2):
        try:
            f, x, y = int(row.frame), float(row.x), float(row.y)
        except (TypeError, ValueError):
            raise TrackFormatError("frame must be an integer and x, y numbers", path, i) from None
        if not 0 <= f < n_frames:
            raise TrackFormatError(f"keyframe at frame {f}, past the video's {n_frames} "
                                   "frames", path, i)
        if not (0 <= x < width and 0 <= y < height):
            raise TrackFormatError(f"keyframe ({x:g}, {y:g}) is outside the {width}x{height} "
                                   "image", path, i)
        pos[f, names.index(str(row.point))] = (x, y)
    return Points(names=names, positions=pos, fps=fps, up_axis="-y", units="px",
                  source=source or str(path), format="keyframes")


def video_info(video: str | Path) -> tuple[int, float, int, int]:
    """Frames, fps, width and height of a video (clean error when unreadable)."""
    import cv2

    cap = cv2.VideoCapture(str(video))
    try:
        if not cap.isOpened():
            raise VideoError("cannot read this video (missing, damaged or an unknown codec)",
                             video)
        return (int(cap.get(cv2.CAP_PROP_FRAME_COUNT)), float(cap.get(cv2.CAP_PROP_FPS) or 0),
                int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))
    finally:
        cap.release()
