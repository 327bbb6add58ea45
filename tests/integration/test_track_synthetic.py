"""Tracking on a video rendered from `synth` (legs as lines, hooves as blobs, blur and noise),
from keyframes every 5 frames: the filled tracks give the true footfalls back."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from mkmquad_cli import find_limb_map
from mkmquad_cli.core.points import Points
from mkmquad_cli.detect.support import detect_support
from mkmquad_cli.detect.track import fill_from_video
from mkmquad_cli.gait.synth import SynthSpec, leg_names, synthesize

pytestmark = pytest.mark.slow  # real video, the engine's scenes: minutes, not seconds

cv2 = pytest.importorskip("cv2")
W, H = 640, 360
COLOURS = {"LF": (200, 80, 40), "RF": (40, 40, 200), "LH": (40, 160, 40), "RH": (20, 140, 240)}


def render(tmp_path, spec: SynthSpec):
    motion, truth = synthesize(spec)
    pts = motion.points()
    legs = {k: leg_names(k)[1:] for k in ("LF", "RF", "LH", "RH")}
    names = [n for k in legs for n in legs[k]]
    xy = pts.positions[:, [pts.index[n] for n in names]][:, :, :2]
    xy *= min(300.0, (W - 80) / np.ptp(xy[..., 0]))  # px per metre: the animal stays in view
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


def track_from_keyframes(tmp_path, spec: SynthSpec, every: int = 5):
    """Render ``spec``, keep every ``every``-th frame's true positions (and the last), fill the
    rest from the video; the filled tracks, their report, the true positions and footfall
    errors (frames) of `detect` on the filled tracks."""
    video, xy, names, legs, truth = render(tmp_path, spec)
    keyed = np.full(xy.shape, np.nan)
    keyed[::every] = xy[::every]
    keyed[-1] = xy[-1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lm = find_limb_map(Points(names, xy, spec.fps, up_axis="-y", units="px"), legs)
    filled, report = fill_from_video(video, Points(names, keyed, spec.fps, up_axis="-y",
                                                   units="px"), lm.limbs["LF"].length)
    return filled, report, xy, footfall_errors(detect_support(filled, lm), truth)


def test_keyframes_every_five_frames_give_the_footfalls(tmp_path):
    filled, report, xy, errs = track_from_keyframes(tmp_path, SynthSpec(gait="walk", fps=60,
                                                                        strides=3))
    assert report.by_flow > report.by_line  # the flow, not the interpolation, did most of it
    assert np.nanmedian(np.linalg.norm(filled.positions - xy, axis=2)) < 1.0  # pixels
    assert len(errs) >= 16
    assert errs.max() <= 1, errs  # every touchdown and lift-off


def test_a_trot_from_keyframes_keeps_its_footfalls_within_a_frame_or_two(tmp_path):
    """The faster gaits, at this video's scale (legs ~75 px, 1 px = 1.4% of a leg): measured
    trot, pace and amble at 60 fps, 20-22 events each, all within 1 frame but one at 2."""
    *_, errs = track_from_keyframes(tmp_path, SynthSpec(gait="trot", fps=60, strides=3))
    assert len(errs) >= 16 and np.median(errs) <= 1 and np.mean(errs <= 1) >= 0.9, errs
    assert errs.max() <= 2, errs
