"""The coordinate-major copy of the points detection reads, and what is read off it."""

import numpy as np
import pytest

from mkmquad_cli.detect import foot_points as fp


@pytest.mark.parametrize("frames", [5, fp.BLOCK_FRAMES - 1, fp.BLOCK_FRAMES + 3])
def test_the_copy_is_the_points_coordinate_major_across_blocks(frames):
    rng = np.random.default_rng(frames)
    pos = rng.normal(size=(frames, 9, 3))
    got = fp.gather(pos, [7, 2, 3], [0, 4, 5, 8])
    np.testing.assert_array_equal(got.feet, pos[:, [7, 2, 3]].transpose(1, 2, 0))
    np.testing.assert_array_equal(got.roots, pos[:, [0, 4, 5, 8]].transpose(1, 2, 0))
    assert got.complete
    np.testing.assert_allclose(got.centre(), pos[:, [0, 4, 5, 8]].mean(axis=1).T, rtol=1e-15)
    np.testing.assert_array_equal(got.along(np.array([0.0, 1.0, 0.0])), pos[:, [7, 2, 3], 1].T)


def test_missing_samples_stay_their_own():
    pos = np.arange(4 * 6 * 2, dtype=float).reshape(4, 6, 2)
    pos[1, 2, 0] = np.nan  # a foot point
    pos[2, 3] = np.nan  # a root
    got = fp.gather(pos, [1, 2], [0, 3, 4, 5])
    assert not got.complete
    h = got.along(np.array([0.0, 1.0]))
    assert np.isnan(h[1, 1]) and np.isfinite(np.delete(h.ravel(), 5)).all()
    centre = got.centre()  # the known roots' mean where one is missing
    np.testing.assert_allclose(centre[:, 2], pos[2, [0, 4, 5]].mean(axis=0))
    np.testing.assert_allclose(centre[:, 0], pos[0, [0, 3, 4, 5]].mean(axis=0))


def test_lowest_and_choose():
    rows = np.array([[1.0, 5.0, np.nan, 2.0], [3.0, 0.0, 4.0, 2.0], [2.0, 6.0, np.nan, 1.0]])
    idx = fp.lowest(rows)
    np.testing.assert_array_equal(idx, [0, 1, 1, 2])  # NaN never lowest; the first of equals
    np.testing.assert_array_equal(fp.choose(rows, idx), [1.0, 0.0, 4.0, 1.0])
