"""The ground plane fitted to the feet, on samples whose plane and levels are known."""

from __future__ import annotations

import numpy as np
import pytest

from mkmquad_cli.detect.ground import fit_ground_plane, horizontal_axes

UP = np.array([0.0, 1.0, 0.0])
LEVELS = {"LF": 2.0, "RF": 2.5, "LH": 1.0, "RH": 0.8}


def feet_on_a_plane(slope, offset=(0.0, 0.0), noise=1e-3, outliers=0.0, seed=0, n=3000):
    """Each foot's samples walking 6 m along the second ground axis, on the plane ``slope``,
    each at its own level; ``outliers``: a fraction lifted off it, mostly by a little (a foot
    taken for a support while it lands or lifts)."""
    rng = np.random.default_rng(seed)
    samples = {}
    for j, (foot, level) in enumerate(LEVELS.items()):
        across = np.stack([offset[0] + 15.0 * (j % 2) + rng.normal(0, 0.5, n),
                           offset[1] + np.linspace(0, 600, n) + rng.normal(0, 1, n)], axis=1)
        h = across @ np.asarray(slope) + level + rng.normal(0, noise, n)
        lifted = rng.random(n) < outliers
        h[lifted] += rng.exponential(0.3, lifted.sum())
        samples[foot] = (h, across, np.zeros(n))
    return samples


@pytest.mark.parametrize("slope", [(0.0, 0.0), (0.0, 0.05)])
@pytest.mark.parametrize("offset", [(0.0, 0.0), (3e4, -5e4)])  # far from the origin: conditioning
def test_plane_and_levels_are_recovered(slope, offset):
    samples = feet_on_a_plane(slope, offset)
    g = fit_ground_plane(samples, UP, 50.0, select=False)
    np.testing.assert_allclose(g.slope[1], slope[1], atol=1e-5)
    assert abs(g.slope[0]) < 1e-3  # no lateral spread within a foot: no lateral tilt claimed
    for foot, level in LEVELS.items():  # the ground's height where each foot walks
        where = samples[foot][1].mean(axis=0)
        assert abs(where @ g.slope + g.levels[foot] - (where @ np.asarray(slope) + level)) < 0.01


def test_outliers_of_almost_noiseless_feet_are_dropped_not_the_feet():
    """Almost noiseless supports (a synthetic motion) with one sample in ten lifted: the bulk of
    the residuals sits below the least-squares fit, far outside a band of its own tiny spread
    about zero. The band is about their median: the bulk stays. (Judged about zero, only the few
    lifted samples near the fit were kept: the levels came out 0.03 above here, and on a
    synthetic bound the plane tilted by 84 degrees.)"""
    g = fit_ground_plane(feet_on_a_plane((0.0, 0.0), outliers=0.1), UP, 50.0, select=False)
    assert g.tilt_deg < 0.01
    for foot, level in LEVELS.items():
        assert abs(g.levels[foot] - level) < 1e-3, foot


def test_a_foot_without_samples_takes_the_others_median_level():
    samples = feet_on_a_plane((0.0, 0.02))
    samples["RH"] = tuple(np.full(2, np.nan) if i == 0 else v[:2] for i, v in
                          enumerate(samples["RH"]))
    g = fit_ground_plane(samples, UP, 50.0, select=False)
    np.testing.assert_allclose(g.slope[1], 0.02, atol=1e-5)
    assert g.levels["RH"] == pytest.approx(np.median([g.levels[f] for f in ("LF", "RF", "LH")]))


def test_horizontal_axes_are_orthonormal_and_level():
    for up in (UP, np.array([0.0, 0.0, 1.0]), np.array([0.6, 0.8, 0.0])):
        axes = horizontal_axes(up)
        np.testing.assert_allclose(axes @ axes.T, np.eye(2), atol=1e-12)
        np.testing.assert_allclose(axes @ up, 0.0, atol=1e-12)


def test_feet_that_mostly_stand_still_keep_the_tilt_their_steps_measure():
    """A noiseless standing pose for most samples, then steps with a little noise (a retargeted
    motion: D1_010 sits for 400 frames, then gallops). The outlier band is the standing
    samples' (rounding only), so the robust fit would keep those alone, which do not spread
    along the walk: the tilt is then undetermined and the normal equations singular to rounding
    (solved to any plane: 54 degrees on D1_010 onto the synthetic digitigrade body). The fit
    keeps the last set of samples that still spreads."""
    rng = np.random.default_rng(1)
    slope = np.array([0.0, 0.02])
    samples = {}
    for j, (foot, level) in enumerate(LEVELS.items()):
        stand = np.tile([15.0 * (j % 2), 0.0], (340, 1))
        walk = np.stack([15.0 * (j % 2) + rng.normal(0, 20, 80), np.linspace(0, 600, 80)], axis=1)
        across = np.concatenate([stand, walk])
        h = across @ slope + level
        h[340:] += rng.normal(0, 0.2, 80)
        samples[foot] = (h, across, np.zeros(len(h)))
    g = fit_ground_plane(samples, UP, 50.0, select=False)
    np.testing.assert_allclose(g.slope, slope, atol=2e-3)  # (67 degrees without the rule)
    for foot, level in LEVELS.items():
        assert abs(g.levels[foot] - level) < 0.01, foot


def test_a_nearly_undetermined_tilt_is_solved_without_the_normal_equations():
    """Two tilt columns that the samples barely tell apart (condition number ~1e7, ~1e14 for
    the normal equations): `solve` on those returns a tilt 6% off without raising (the way a
    ground fit once tilted its plane by 54°); the fit recovers the exact coefficients."""
    from mkmquad_cli.detect.ground import _least_squares

    rng = np.random.default_rng(1)
    u = rng.normal(size=400)
    design = np.stack([u, u + 1e-7 * rng.normal(size=400), np.ones(400)], 1)
    true = np.array([0.3, -0.2, 0.05])
    np.testing.assert_allclose(_least_squares(design, design @ true), true, atol=1e-6)
