"""Summary statistics of stride parameters: linear mean ± SD, and circular mean ± SD for phases
(limb phase D, pair phases) that wrap at 100 % of the stride (95 % and 5 % average to 0 %, not
50 %)."""

from __future__ import annotations

import math

import numpy as np

from ..core.circular import circular_mean_pct, circular_spread_pct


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


def circular_mean_sd(values) -> tuple[float | None, float | None, int]:
    """Circular mean in [0, 100) and circular SD, sqrt(-2 ln R) (Mardia), in % of the stride, of
    the known values (`core.circular`, the one implementation); SD None below two values. Phases
    that cancel out (R = 0, e.g. 0 and 50) have no mean direction: mean None, SD infinite."""
    arr = _finite(values)
    if not len(arr):
        return None, None, 0
    mean = circular_mean_pct(arr)
    if len(arr) < 2:
        return mean, None, 1
    sd = circular_spread_pct(arr)
    return mean, (math.inf if sd is None or mean is None else sd), len(arr)
