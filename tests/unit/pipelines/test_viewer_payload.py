"""The viewer's display decimation: a 10-minute clip stays within a few MB of page."""

from __future__ import annotations

import math

from mkmquad_cli.pipelines.viewer import MAX_VALUES, display_step


def test_a_ten_minute_clip_is_decimated_to_a_few_megabytes():
    frames, points = 10 * 60 * 120, 60  # ten minutes at 120 fps, a 60-point skeleton
    step = display_step(frames, points, 3, 120.0)
    kept = math.ceil(frames / step) * points * 3
    assert kept <= MAX_VALUES
    assert kept * 2 * 4 / 3 < 3.5e6  # int16, base64: under 3.5 MB of positions


def test_a_short_clip_keeps_up_to_thirty_frames_a_second():
    assert display_step(548, 40, 3, 60.0) == 2
    assert display_step(548, 40, 3, 25.0) == 1


def test_image_tracks_keep_x_left_to_right_and_y_up():
    import numpy as np

    from mkmquad_cli.pipelines.viewer import _basis

    class Tracks:  # 2-D image coordinates, rows growing downwards
        dims = 2
        positions = np.zeros((3, 2, 2))

        @staticmethod
        def up_vector():
            return np.array([0.0, -1.0])

    basis = _basis(Tracks)
    assert basis.tolist() == [[1.0, 0.0], [0.0, -1.0]]  # forward = image x; up = minus row
