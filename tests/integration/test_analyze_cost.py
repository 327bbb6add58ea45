"""What `analyze` costs as the clip grows (issue 20 §5) and what its figures are made of: linear
in the number of strides, figures bounded however many strides or bouts there are, PNGs that
keep their colours."""

from __future__ import annotations

import time

import numpy as np
import pytest
from PIL import Image

from mkmquad_cli.detect.limb_map import find_limb_map
from mkmquad_cli.gait.synth import SynthSpec, write_synth
from mkmquad_cli.io.tracks import TrackOptions
from mkmquad_cli.pipelines.analyze import run_analyze
from mkmquad_cli.pipelines.load import load
from mkmquad_cli.plot.gait_plots import isolated_points


def _trot(tmp_path, strides):
    path = tmp_path / f"trot{strides}.bvh"
    write_synth(SynthSpec(gait="trot", strides=strides, fps=60.0, noise_deg=0.5), path)
    src = load(path, TrackOptions(), None)
    return src, find_limb_map(src.points)


@pytest.mark.slow
def test_analyze_time_per_stride_at_ten_times_the_strides(tmp_path):
    """Time per stride (CPU, whole analysis: detect, classify, tables, figures, HTML with the
    viewer, Markdown) at 500 strides within 1.3x of 50 strides, best of two alternated rounds
    in this one run. It caught the joint-angle figure drawing every bout of a long clip (68
    bouts: 800 bands, 8x the time at 10x the strides) and the footfall diagram laying out
    every bout label outside its window."""
    clips = {n: _trot(tmp_path, n) for n in (50, 500)}
    best = {n: np.inf for n in clips}
    for r in range(2):
        for n, (src, lm) in clips.items():
            t0 = time.process_time()
            a = run_analyze(src, lm, tmp_path / f"out{n}_{r}", formats=("html", "md"))
            best[n] = min(best[n], (time.process_time() - t0) / len(a.gait.strides))
    assert best[500] <= 1.3 * best[50], best


def test_isolated_points_match_the_pairwise_definition():
    rng = np.random.default_rng(3)
    xy = np.concatenate([rng.uniform(0, 100, (300, 2)), rng.normal(40, 0.5, (50, 2))])
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    truth = np.flatnonzero((d <= 2.5).sum(1) == 1)
    assert np.array_equal(isolated_points(xy, 2.5), truth)
    assert len(isolated_points(xy[:1], 2.5)) == 1 and len(isolated_points(xy[:0], 2.5)) == 0


@pytest.mark.slow  # (3.6 s: analyze whole)
def test_figures_are_palette_pngs_that_keep_the_limb_colours(tmp_path):
    """Each figure is written once as a 256-colour PNG: the limb colours of the detector view
    survive the palette exactly (they are among the most frequent colours)."""
    from mkmquad_cli.pipelines.detect import run_detect
    from mkmquad_cli.plot import detector_view
    from mkmquad_cli.plot.common import LIMB_COLOURS

    src, lm = _trot(tmp_path, 6)
    detector_view(run_detect(src, lm).support, tmp_path / "d.png")
    img = Image.open(tmp_path / "d.png")
    assert img.mode == "P" and img.info.get("Software") == "mkmquad"
    rgb = np.asarray(img.convert("RGB")).reshape(-1, 3).astype(int)
    colours = {tuple(int(v) for v in c) for c in np.unique(rgb, axis=0)}
    for hexcol in LIMB_COLOURS.values():
        want = tuple(int(hexcol[i:i + 2], 16) for i in (1, 3, 5))
        near = min(colours, key=lambda c: sum((a - b) ** 2 for a, b in zip(c, want, strict=True)))
        assert max(abs(a - b) for a, b in zip(near, want, strict=True)) <= 8, (hexcol, near)
    assert (255, 255, 255) in colours  # the page's white stays white
