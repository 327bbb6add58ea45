"""Tracking on a video rendered from `synth` (legs as lines, hooves as blobs, blur and noise),
from keyframes every 5 frames: the filled tracks give the true footfalls back."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from mkmquad_cli import find_limb_map
from mkmquad_cli.points import Points
from mkmquad_cli.support import detect_support
from mkmquad_cli.synth import SynthSpec, leg_names, synthesize
from mkmquad_cli.track import fill_from_video

cv2 = pytest.importorskip("cv2")
W, H = 640, 360
COLOURS = {"LF": (200, 80, 40), "RF": (40, 40, 200), "LH": (40, 160, 40), "RH": (20, 140, 240)}


def render(tmp_path):
    motion, truth = synthesize(SynthSpec(gait="walk", fps=60, strides=3))
    pts = motion.points()
    legs = {k: leg_names(k)[1:] for k in ("LF", "RF", "LH", "RH")}
    names = [n for k in legs for n in legs[k]]
    xy = pts.positions[:, [pts.index[n] for n in names]][:, :, :2] * 300.0
    xy[..., 0] += 40 - xy[..., 0].min()
    xy[..., 1] = H - 40 - xy[..., 1]
    rng = np.random.default_rng(0)
    bg = cv2.GaussianBlur(rng.normal(110, 25, (H, W)).clip(0, 255).astype(np.uint8), (0, 0), 3)
    bg = cv2.cvtColor(bg, cv2.COLOR_GRAY2BGR)
    video = tmp_path / "synth.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 60, (W, H))
    for f in range(len(xy)):
        img = bg.copy()
        for j, k in enumerate(legs):
            chain = xy[f, 4 * j:4 * j + 4]
            for a, b in zip(chain, chain[1:], strict=False):
                cv2.line(img, tuple(map(int, a)), tuple(map(int, b)), COLOURS[k], 4,
                         cv2.LINE_AA)
            cv2.circle(img, tuple(map(int, chain[-1])), 7, COLOURS[k], -1, cv2.LINE_AA)
        img = cv2.GaussianBlur(img, (3, 3), 0)
        writer.write(np.clip(img + rng.normal(0, 4, img.shape), 0, 255).astype(np.uint8))
    writer.release()
    return video, xy, tuple(names), {k: list(v) for k, v in legs.items()}, truth


def footfall_errors(support, truth):
    errs = []
    for limb, info in truth.limbs.items():
        found = support.limbs[limb].stance
        for a, b in info["stance"]:
            if a == 0 or b == truth.frames:
                continue
            s, e = min(found, key=lambda iv: abs(iv[0] - a) + abs(iv[1] - b))
            errs += [s - a, e - b]
    return np.abs(np.array(errs))


def test_keyframes_every_five_frames_give_the_footfalls(tmp_path):
    video, xy, names, legs, truth = render(tmp_path)
    keyed = np.full(xy.shape, np.nan)
    keyed[::5] = xy[::5]
    keyed[-1] = xy[-1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lm = find_limb_map(Points(names, xy, 60.0, up_axis="-y", units="px"), legs)
    filled, report = fill_from_video(video, Points(names, keyed, 60.0, up_axis="-y",
                                                   units="px"), lm.limbs["LF"].length)
    assert report.by_flow > report.by_line  # the flow, not the line, did most of the work
    assert np.nanmedian(np.linalg.norm(filled.positions - xy, axis=2)) < 1.0  # pixels
    errs = footfall_errors(detect_support(filled, lm), truth)
    assert len(errs) >= 16
    assert np.median(errs) <= 1 and np.percentile(errs, 90) <= 1 and errs.max() <= 2
