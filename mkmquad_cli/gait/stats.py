"""Summary statistics of stride parameters: linear mean ± SD, and circular mean ± SD for phases
(limb phase D, pair phases) that wrap at 100 % of the stride (95 % and 5 % average to 0 %, not
50 %)."""

from __future__ import annotations

import math

import numpy as np


def _finite(values) -> np.ndarray:
    arr = np.array([np.nan if v is None else v for v in values], float)
    return arr[np.isfinite(arr)]


def mean_sd(values) -> tuple[float | None, float | None, int]:
    """Mean, sample SD (n - 1; None below two values) and count of the values that are known."""
    arr = _finite(values)
    if not len(arr):
        return None, None, 0
    sd = float(np.std(arr, ddof=1)) if len(arr) > 1 else None
    return float(np.mean(arr)), sd, len(arr)


def circular_mean_sd(values, period: float = 100.0) -> tuple[float | None, float | None, int]:
    """Circular mean in [0, period) and circular SD, sqrt(-2 ln R) (Mardia), in the units of
    ``period``, of the known values; SD None below two values."""
    arr = _finite(values)
    if not len(arr):
        return None, None, 0
    ang = 2 * np.pi * arr / period
    c, s = float(np.mean(np.cos(ang))), float(np.mean(np.sin(ang)))
    mean = (math.atan2(s, c) / (2 * np.pi) * period) % period
    if mean >= period - 1e-9 * period:  # -0.0 % period rounds up to period
        mean = 0.0
    r = min(1.0, math.hypot(c, s))
    if len(arr) < 2:
        return mean, None, 1
    sd = math.sqrt(max(0.0, -2.0 * math.log(r))) / (2 * np.pi) * period if r > 1e-12 else math.inf
    return mean, sd, len(arr)
