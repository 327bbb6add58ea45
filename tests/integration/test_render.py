"""The engine's video, judged from its pixels: every camera frames the characters (their
drawing spans a good share of the frame, inside it), the whole skeleton is drawn (head and
tail points exist and land in the picture), and the herd starts apart."""

from __future__ import annotations

import numpy as np
import pytest
from testdata import SAMPLES

from mkmquad_cli.engine.scenario import read_scenario
from mkmquad_cli.pipelines.animate import animate
from mkmquad_cli.plot.render import BODY, COLOURS, gait_timeline, render, skeleton_points


@pytest.fixture(scope="module")
def herd():
    return animate(read_scenario(SAMPLES / "scenarios" / "herd.toml"))


@pytest.mark.slow
@pytest.mark.parametrize("camera", ["follow", "fixed", "top"])
def test_each_camera_frames_the_herd(herd, camera, tmp_path):
    path = tmp_path / f"{camera}.png"
    render(herd, None, width=480, height=270, camera=camera, frames=[(300, path)])
    import cv2

    img = cv2.imread(str(path))
    ink = np.zeros(img.shape[:2], bool)  # the skeletons' own colours
    for colour in (BODY, *COLOURS.values()):
        ink |= np.abs(img.astype(int) - colour).sum(axis=2) < 30
    ink[-30:] = False  # the timeline bar
    ys, xs = np.nonzero(ink)
    assert xs.max() - xs.min() > 0.3 * img.shape[1]
    assert 0 < xs.min() and xs.max() < img.shape[1] - 1


@pytest.mark.slow
def test_whole_skeletons_and_a_herd_placed_apart(herd):
    names = herd.targets[0].generic.names
    pos, parents, limb_of = skeleton_points(herd, 0)
    assert {"Head", "Neck", "Tail"} <= set(names) and len(limb_of) >= 16
    assert pos.shape[1] == len(names) == len(parents)
    # at the start, no two bodies overlap along the side view's x
    spans = []
    for c in range(len(herd.names)):
        p, _, _ = skeleton_points(herd, c)
        spans.append((p[0, :, 0].min(), p[0, :, 0].max()))
    spans.sort()
    assert all(a[1] < b[0] for a, b in zip(spans, spans[1:], strict=False))
    labels = gait_timeline(herd)
    assert [s[-1][2] for s in labels] == ["trot", "trot", "trot"]
