"""Pieces of the video gap filling that need no video."""

from __future__ import annotations

import numpy as np

from mkmquad_cli.detect.track import _interpolant


def test_the_fallback_interpolation_neither_overshoots_nor_lifts_a_planted_hoof_early():
    y = np.r_[np.zeros(6), np.full(4, np.nan), np.arange(1.0, 7.0) * 10.0]  # planted, then rising
    pos = np.stack([np.arange(16.0), y], axis=1)[:, None, :]  # (frames, 1 point, xy)
    curve = _interpolant(pos, np.isfinite(pos).all(axis=2))[:, 0]
    known = np.isfinite(y)
    np.testing.assert_allclose(curve[known], pos[known, 0])  # through every known sample
    line = 10.0 * (np.arange(6, 10) - 5) / 5  # the straight line from frame 5 to frame 10
    gap = curve[6:10, 1]
    assert np.all(np.diff(curve[5:11, 1]) >= 0) and gap.max() <= 10.0  # monotone, no overshoot
    assert gap[0] < 0.5 * line[0]  # leaves the ground gently, not at the gap's first frame
    np.testing.assert_allclose(curve[6:10, 0], np.arange(6.0, 10.0))  # a straight x stays one
