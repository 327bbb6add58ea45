"""The numpy Savitzky-Golay derivative (detect/velocity.py) and moving mean (detect/locomotion.py)
give scipy's numbers, and detecting a BVH no longer imports scipy.signal nor scipy.ndimage (~2.3
and ~0.7 s of CPU for every detect, classify, analyze)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from testdata import DOG_SAMPLE

from mkmquad_cli.detect.locomotion import moving_mean
from mkmquad_cli.detect.velocity import savgol_deriv, savgol_deriv_coeffs


@pytest.mark.parametrize("window", [5, 7, 9, 15, 31])
@pytest.mark.parametrize("n", ["window", 50, 1001])
def test_the_derivative_is_scipys(window, n):
    signal = pytest.importorskip("scipy.signal")
    n = window if n == "window" else n
    x = np.random.default_rng(window).normal(size=(4, n)).cumsum(axis=-1)
    want = signal.savgol_filter(x, window, 2, deriv=1, delta=1 / 60, axis=-1)
    assert np.allclose(savgol_deriv(x, window, 1 / 60), want, rtol=0, atol=1e-11 * abs(want).max())
    taps = signal.savgol_coeffs(window, 2, deriv=1, delta=1 / 60, use="dot")
    assert np.allclose(savgol_deriv_coeffs(window, 1 / 60), taps, rtol=0, atol=1e-12 * 60)


def test_a_quadratic_has_its_exact_derivative_everywhere():
    t = np.arange(40) / 30.0
    x = (3 * t**2 - 2 * t + 1)[None]
    assert np.allclose(savgol_deriv(x, 9, 1 / 30.0), 6 * t - 2, atol=1e-9)


@pytest.mark.parametrize("window", [2, 3, 8, 31])
def test_the_moving_mean_is_scipys_uniform_filter(window):
    ndimage = pytest.importorskip("scipy.ndimage")
    x = np.random.default_rng(window).normal(size=500).cumsum()
    want = ndimage.uniform_filter1d(x, window, mode="nearest")
    assert np.allclose(moving_mean(x, window), want, rtol=0, atol=1e-9)


def test_detection_imports_no_scipy_signal_nor_ndimage():
    """Detecting a BVH (the sample) loads neither (pose tracks still use ndimage's median)."""
    code = ("import sys; from pathlib import Path; "
            "from mkmquad_cli.pipelines.load import open_input; "
            "from mkmquad_cli.detect.limb_map import find_limb_map; "
            "from mkmquad_cli.pipelines.classify import classify_detection; "
            "from mkmquad_cli.pipelines.detect import run_detect; "
            f"s = open_input(Path({str(DOG_SAMPLE)!r})); "
            "classify_detection(run_detect(s, find_limb_map(s.points))); "
            "print(sorted(m for m in ('scipy.signal', 'scipy.ndimage') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
