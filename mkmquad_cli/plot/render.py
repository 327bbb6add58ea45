"""A scene as a video: stick figures seen from the side, a camera that follows the crowd, the
terrain profile under each character, feet coloured by support (OpenCV; mp4 or avi)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.limbs import LIMBS
from ..engine.terrain import terrain_from
from .overlay import video_writer

#: BGR colours per limb (the plots' LF RF LH RH colours) and for the body and the ground.
COLOURS = {"LF": (180, 119, 31), "RF": (40, 39, 214), "LH": (44, 160, 44), "RH": (14, 127, 255)}
BODY, GROUND = (70, 70, 70), (90, 140, 90)


def render(an, output: str | Path, width: int = 960, height: int = 540) -> int:
    """Write the animation ``an`` (`engine.animate.Animation`) as a video; returns frames."""

    height_at = terrain_from(an.scenario.terrain)
    roles = ("shoulder", "elbow", "wrist", "phalanx", "extremity")
    xs = np.concatenate([an.joints[r][:, 0].reshape(an.frames, -1) for r in roles], axis=1)
    ys = np.concatenate([an.joints[r][:, 1].reshape(an.frames, -1) for r in roles], axis=1)
    # The camera frames the crowd's widest spread, and at least four body sizes.
    size = max(t.generic.body_size for t in an.targets)
    span = max(4.0 * size, float(np.max(np.ptp(xs, axis=1))) * 1.2, 1e-6)
    scale = min(0.8 * width, 1.2 * height) / span
    with video_writer(output, an.scenario.fps, (width, height)) as writer:
        for f in range(an.frames):
            writer.write(_frame(an, f, xs[f], ys[f], scale, width, height, height_at))
    return an.frames


def _frame(an, f, xs, ys, scale, width, height, height_at):
    import cv2

    img = np.full((height, width, 3), 250, np.uint8)
    cx, cy = float(np.mean(xs)), float(np.min(ys))

    def px(x, y):
        return int(width / 2 + (x - cx) * scale), int(height * 0.85 - (y - cy) * scale)

    # The terrain profile along x at each character's depth (z).
    xline = cx + (np.arange(0, width, 8) - width / 2) / scale
    for c in range(len(an.names)):
        z = float(an.root[f, 2, c])
        g = height_at(xline, np.full_like(xline, z))
        pts = np.array([px(x, y) for x, y in zip(xline, g, strict=True)], np.int32)
        cv2.polylines(img, [pts], False, GROUND, 1, cv2.LINE_AA)
    r = max(2, width // 320)
    for c in range(len(an.names)):
        root = an.root[f, :, c]
        for j, k in enumerate(LIMBS):
            chain = [an.joints[name][f, :, j, c] for name in
                     ("shoulder", "elbow", "wrist", "phalanx", "extremity")]
            cv2.line(img, px(root[0], root[1]), px(chain[0][0], chain[0][1]), BODY, 2,
                     cv2.LINE_AA)
            for a, b in zip(chain[:-1], chain[1:], strict=True):
                cv2.line(img, px(a[0], a[1]), px(b[0], b[1]), COLOURS[k], 2, cv2.LINE_AA)
            tip = chain[-1]
            down = bool(an.stance[f, j, c])
            cv2.circle(img, px(tip[0], tip[1]), r + 1, COLOURS[k], -1 if down else 1,
                       cv2.LINE_AA)
    cv2.putText(img, f"t = {f / an.scenario.fps:5.2f} s", (10, 24), cv2.FONT_HERSHEY_SIMPLEX,
                0.6, (0, 0, 0), 1, cv2.LINE_AA)
    return img
