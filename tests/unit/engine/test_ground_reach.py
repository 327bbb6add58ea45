"""engine.ground.beyond_reach: the terrain a body cannot walk, on hand-made terrains whose rise
and slope are known; the map's rise found once per window for a crowd (`rises`)."""

import numpy as np

from mkmquad_cli.engine import ground
from mkmquad_cli.engine.ground import beyond_reach
from mkmquad_cli.engine.terrain import Flat, HeightMap, Slope


def _step_map(rise_m: float) -> HeightMap:
    """A 40 x 40 map (cell 0.1 m) flat at 0 with a step of ``rise_m`` from column 20 on."""
    h = np.zeros((40, 40))
    h[:, 20:] = rise_m
    return HeightMap(h, cell=0.1)


def test_a_step_beyond_half_a_leg_is_a_warning_and_one_within_is_not():
    # a 1 m leg sees 0.3 m of ground either side (GROUND_WINDOW): the whole 0.6 m step is
    # within its window; 0.5 leg lengths is the bound
    assert beyond_reach(_step_map(0.6), "a", 1.0) == (
        [], ["terrain: a rise of 0.6 within 0.3 (0.60 of a's leg length, at most 0.5): its "
             "feet may not reach"])
    assert beyond_reach(_step_map(0.4), "a", 1.0) == ([], [])


def test_a_slope_beyond_the_trunk_is_an_error():
    errors, warnings = beyond_reach(Slope(30.0), "horse", 1.0)
    assert len(errors) == 1 and "30 deg" in errors[0] and not warnings
    assert beyond_reach(Slope(20.0), "horse", 1.0) == ([], [])
    assert beyond_reach(Flat(), "horse", 1.0) == ([], [])


def test_a_crowd_filters_the_map_once_per_window(monkeypatch):
    terrain = _step_map(0.6)
    calls = []
    real = ground._map_rise
    monkeypatch.setattr(ground, "_map_rise", lambda t, size: calls.append(size) or real(t, size))
    rises: dict = {}
    legs = [1.0, 1.0, 1.02, 2.0, 1.0]  # 1.02 m rounds to the same 3-cell window as 1 m
    got = [beyond_reach(terrain, f"c{i}", leg, rises) for i, leg in enumerate(legs)]
    monkeypatch.setattr(ground, "_map_rise", real)
    alone = [beyond_reach(terrain, f"c{i}", leg) for i, leg in enumerate(legs)]
    assert got == alone
    assert sorted(calls) == [7, 13] and sorted(rises) == [7, 13]
