"""Semi-automatic thresholds: `propose_thresholds` reads the height and speed distributions
of a first detection (Otsu splits) and proposes the two MKM parameters."""

from __future__ import annotations

import numpy as np

from .params import SupportParams
from .support import Support


def _otsu(values: np.ndarray, bins: int = 128) -> float:
    """Otsu's threshold: the split of a histogram that maximizes the between-class variance."""
    hist, edges = np.histogram(values, bins=bins)
    centres = (edges[:-1] + edges[1:]) / 2
    w0 = np.cumsum(hist)
    w1 = w0[-1] - w0
    m0 = np.cumsum(hist * centres)
    with np.errstate(divide="ignore", invalid="ignore"):
        mu0 = m0 / w0
        mu1 = (m0[-1] - m0) / w1
        between = w0 * w1 * (mu0 - mu1) ** 2
    between[~np.isfinite(between)] = -1
    return float(centres[int(np.argmax(between))])


def propose_thresholds(support: Support) -> tuple[SupportParams, dict]:
    """MKM's semi-automatic step: thresholds read off the distributions of foot speed and height.

    Foot speed is bimodal (feet at rest, feet swinging): Otsu's split of log speed gives the
    speed threshold. Among the slow samples (mostly feet at rest), the heights scatter about the
    contact level: the height threshold sits four robust standard deviations above their median
    (at least 1% of the leg length). Exit thresholds keep the default hysteresis ratios.
    Returns the proposal and a report of what was chosen and why.
    """
    h, s = [], []
    for ls in support.limbs.values():
        ok = np.isfinite(ls.height) & np.isfinite(ls.speed)
        h.append(ls.height[ok] / ls.leg_length)
        s.append(ls.speed[ok] / ls.leg_length)
    h, s = np.concatenate(h), np.concatenate(s)
    base = support.params
    if len(s) < 10:
        return base, {"chosen": False, "reason": "too few samples"}
    log_s = np.log10(s + 0.05)
    split = 10 ** _otsu(log_s) - 0.05
    speed_enter = float(np.clip(split, 0.1, 5.0))
    slow = h[s < speed_enter]
    med = float(np.median(slow)) if len(slow) else 0.0
    mad = float(1.4826 * np.median(np.abs(slow - med))) if len(slow) else 0.0
    height_enter = float(np.clip(med + 4 * mad, 0.01, 0.25))
    params = base.with_speeds(speed_enter).with_heights(height_enter)
    report = {
        "chosen": True,
        "speed_enter_leglen_s": params.speed_enter_leglen_s,
        "speed_exit_leglen_s": params.speed_exit_leglen_s,
        "height_enter_leglen": params.height_enter_leglen,
        "height_exit_leglen": params.height_exit_leglen,
        "how": "speed: Otsu split of log foot speed; height: median + 4 robust SD of the heights "
               "of slow samples",
    }
    return params, report
