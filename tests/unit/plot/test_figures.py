"""Figure helpers judged without drawing: the support-state palette, the detector's axis limits,
anatomical joint names."""

from __future__ import annotations

import numpy as np
from matplotlib.colors import to_rgb

from mkmquad_cli.gait.angles import anatomical_names
from mkmquad_cli.plot.detector import _limits
from mkmquad_cli.plot.gait_plots import STATE_COLOURS


def test_sixteen_states_whose_neighbours_differ():
    assert sorted(STATE_COLOURS) == list(range(16))
    rgb = {m: np.array(to_rgb(c)) for m, c in STATE_COLOURS.items()}
    # States one foot apart follow each other in time: their colours must be told apart.
    for a in range(16):
        for bit in (1, 2, 4, 8):
            b = a ^ bit
            assert np.linalg.norm(rgb[a] - rgb[b]) > 0.15, (a, b)
    # All 16 distinct, and the pairs of one kind (diagonal, lateral, girdle) light and dark.
    colours = list(STATE_COLOURS.values())
    assert len(set(colours)) == 16
    for pair in ((1 | 8, 2 | 4), (1 | 4, 2 | 8), (1 | 2, 4 | 8)):
        assert np.linalg.norm(rgb[pair[0]] - rgb[pair[1]]) > 0.3


def test_detector_limits_keep_every_peak_and_both_thresholds():
    values = np.array([0.0, 0.1, 0.9, np.nan, 0.3])
    lo, hi = _limits(values, (0.05, 0.08), 0.0)
    assert lo < 0.0 and hi > 0.9  # the 0.9 peak is inside, not clipped at a percentile
    lo, hi = _limits(np.array([0.01, 0.02]), (0.05, 0.08), 0.0)
    assert hi >= 0.08 * 1.5


def test_anatomical_names_from_bvh_names_and_by_place():
    assert anatomical_names(("LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand",
                             "LeftHand_end"), "LF") == {"LeftArm": "shoulder",
                                                        "LeftForeArm": "elbow",
                                                        "LeftHand": "carpus"}
    assert anatomical_names(("RightUpLeg", "RightLeg", "RightFoot", "RightToe", "RightToe_end"),
                            "RH") == {"RightLeg": "stifle", "RightFoot": "hock",
                                      "RightToe": "fetlock (MTP)"}
    # Names that say nothing: by place, the hind chain taken from the hip down.
    assert anatomical_names(("a", "b", "c", "d"), "LH") == {"b": "stifle", "c": "hock"}
