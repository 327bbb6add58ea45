"""Detection drawn on the video itself: points and legs on every frame, each foot coloured by its
support state, and the footfall diagram as a strip along the bottom with a moving cursor — how a
person checks a video analysis. Frames are streamed (memory does not grow with the video)."""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..core.errors import VideoError
from ..core.intervals import cover
from ..core.limbs import LIMBS, LimbMap
from ..core.points import Points
from ..detect.support import Support
from ..io.atomic import atomic_path

#: BGR colours per limb (OpenCV order), matching the plots' palette.
LIMB_BGR = {"LF": (180, 119, 31), "RF": (40, 39, 214), "LH": (44, 160, 44), "RH": (14, 127, 255)}
ORDER = ("LH", "LF", "RF", "RH")


def _strip(support: Support, width: int, row_h: int, labels: dict | None) -> np.ndarray:
    """The footfall diagram of the whole clip as an image (rows LH LF RF RH)."""
    import cv2

    n = support.frames
    h = row_h * len(ORDER) + (row_h if labels else 0)
    img = np.full((h, width, 3), 255, np.uint8)
    x = (np.arange(n + 1) * width / max(n, 1)).astype(int)
    for r, limb in enumerate(ORDER):
        y0 = r * row_h
        for a, b in support.limbs[limb].stance:
            cv2.rectangle(img, (x[a], y0 + 2), (max(x[b] - 1, x[a]), y0 + row_h - 3),
                          LIMB_BGR[limb], -1)
        for a, b in support.limbs[limb].unknown:
            cv2.rectangle(img, (x[a], y0 + 2), (max(x[b] - 1, x[a]), y0 + row_h - 3),
                          (160, 160, 160), -1)
        cv2.putText(img, limb, (4, y0 + row_h - 6), cv2.FONT_HERSHEY_SIMPLEX, row_h / 40,
                    (0, 0, 0), 1, cv2.LINE_AA)
    if labels:
        y0 = len(ORDER) * row_h
        for (a, b), text in labels.items():
            cv2.rectangle(img, (x[a], y0 + 2), (max(x[b] - 1, x[a]), y0 + row_h - 3),
                          (230, 230, 230), -1)
            cv2.putText(img, text, (x[a] + 3, y0 + row_h - 6), cv2.FONT_HERSHEY_SIMPLEX,
                        row_h / 45, (0, 0, 0), 1, cv2.LINE_AA)
    return img


def write_overlay(video: str | Path, points: Points, limb_map: LimbMap, support: Support,
                  output: str | Path, bouts: dict | None = None,
                  progress: Callable[[int], None] = lambda i: None) -> int:
    """Write ``output`` (.mp4/.avi): the video with points, legs and support states drawn, and
    the footfall strip (and bout labels, ``{(start, end): "trot"}``) at the bottom. Returns the
    number of frames written."""
    import cv2

    video, output = Path(video), Path(output)
    if points.dims != 2:
        raise VideoError("an overlay draws 2-D image tracks (pixels) on their video", video)
    cap = cv2.VideoCapture(str(video))
    if not cap.isOpened():
        raise VideoError("cannot read this video (missing, damaged or an unknown codec)", video)
    try:
        n_video = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        if n_video and n_video != points.n_frames:
            raise VideoError(f"the video has {n_video} frames, the tracks {points.n_frames}: "
                             "they do not belong together", video)
        fps = cap.get(cv2.CAP_PROP_FPS) or points.fps
        width = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        height = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        row_h = max(14, height // 40)
        strip = _strip(support, width, row_h, bouts)
        suffix = output.suffix.lower()
        if suffix not in (".mp4", ".avi"):
            raise VideoError("the overlay must end in .mp4 or .avi", output)
        stance = {k: _mask(support.limbs[k].stance, points.n_frames) for k in LIMBS}
        unknown = {k: _mask(support.limbs[k].unknown, points.n_frames) for k in LIMBS}
        chains = {k: [points.index[n] for n in limb_map.limbs[k].chain] for k in LIMBS}
        radius = max(3, width // 250)
        written = 0
        with video_writer(output, fps, (width, height + strip.shape[0])) as writer:
            while True:
                ok, frame = cap.read()
                if not ok or written >= points.n_frames:
                    break
                _draw(frame, points.positions[written], chains, stance, unknown, written,
                      radius)
                bottom = strip.copy()
                cx = int(written * width / max(points.n_frames, 1))
                cv2.line(bottom, (cx, 0), (cx, bottom.shape[0] - 1), (0, 0, 0), 2)
                writer.write(np.vstack([frame, bottom]))
                written += 1
                progress(written)
    finally:
        cap.release()
    if written == 0:
        raise VideoError("no frame could be read from the video", video)
    return written


@contextlib.contextmanager
def video_writer(output: str | Path, fps: float, size: tuple[int, int]):
    """An OpenCV writer for ``output`` (.mp4 or .avi), written to a temp file and renamed only
    when the block completes (a failed render leaves nothing behind)."""
    import cv2

    output = Path(output)
    suffix = output.suffix.lower()
    if suffix not in (".mp4", ".avi"):
        raise VideoError("the video must end in .mp4 or .avi", output)
    fourcc = cv2.VideoWriter_fourcc(*("mp4v" if suffix == ".mp4" else "MJPG"))
    with atomic_path(output) as tmp:
        tmp_video = tmp.with_suffix(suffix)
        writer = cv2.VideoWriter(str(tmp_video), fourcc, fps, size)
        if not writer.isOpened():
            tmp_video.unlink(missing_ok=True)
            raise VideoError("cannot write this video format here", output)
        try:
            yield writer
        except BaseException:
            writer.release()
            tmp_video.unlink(missing_ok=True)
            raise
        writer.release()
        tmp_video.replace(tmp)


def _mask(intervals, n: int) -> np.ndarray:
    arr = np.asarray(intervals, np.int64).reshape(-1, 2)
    return cover(arr[:, 0], arr[:, 1], n)


def _draw(frame, pos, chains, stance, unknown, f, radius) -> None:
    import cv2

    for k, chain in chains.items():
        pts = [pos[i] for i in chain]
        colour = LIMB_BGR[k]
        for p, q in zip(pts, pts[1:], strict=False):
            if np.isfinite(p).all() and np.isfinite(q).all():
                cv2.line(frame, tuple(int(v) for v in p), tuple(int(v) for v in q), colour, 2,
                         cv2.LINE_AA)
        foot = pts[-1]
        if not np.isfinite(foot).all():
            continue
        centre = tuple(int(v) for v in foot)
        if unknown[k][f]:
            cv2.circle(frame, centre, radius * 2, (160, 160, 160), 2, cv2.LINE_AA)
        elif stance[k][f]:
            cv2.circle(frame, centre, radius * 2, colour, -1, cv2.LINE_AA)  # filled: support
        else:
            cv2.circle(frame, centre, radius * 2, colour, 2, cv2.LINE_AA)  # ring: swing
        cv2.putText(frame, k, (centre[0] + 2 * radius, centre[1] - 2 * radius),
                    cv2.FONT_HERSHEY_SIMPLEX, radius / 5, colour, 2, cv2.LINE_AA)
