"""The compiled placement and leg stages (engine/kernel_c/legs.c: `Adaptation._place` and
`Adaptation._legs` in C) against the numpy reference: every pose array and the state they
mutate (position, the girdles' drop and its rate, the terrain under the root) agree within
1e-12 body sizes over 150 steps of gait changes and actions on every terrain, with every foot
pattern, a leg too short to reach its footprints and legs whose half-planes are undefined."""

from __future__ import annotations

import numpy as np
import pytest
from engine_twins import Twins, needs_kernel
from tiers import tiered

pytestmark = needs_kernel

STEPS = 150
TOL = 1e-12  # body sizes
STATE = ("position", "_drop", "_drop_v", "_raw_need", "_base", "_ground", "_ground_v", "_heading",
         "_stance_ground")


def _shorten(crowd, c: int, leg: int, factor: float) -> None:
    """Character c's leg with its upper segments (and the constants made from them) shorter:
    its wrists cannot reach where its footprints put them (clamped)."""
    crowd.lengths[:2, leg, c] *= factor
    crowd.upper[...] = crowd.lengths[0] + crowd.lengths[1]
    crowd._reach2[...] = crowd.upper * crowd.upper
    crowd._reach_max[...] = crowd.upper * (1 + 1e-9)


def _straight(crowd) -> None:
    """Character 0's half-planes undefined (zero) on some legs: leg 0's elbow plane, leg 1's
    leg plane (its wrist), leg 2's distal plane (it falls back on the leg's)."""
    posture = crowd._posture

    def patched(t, dt):
        velocity, height, body, legs, stance = posture(t, dt)
        legs["plane_upper"][:, 0, 0] = 0.0
        legs["plane_leg"][:, 1, 0] = 0.0
        legs["plane_distal"][:, 2, 0] = 0.0
        return velocity, height, body, legs, stance

    crowd._posture = patched


def _agree(tw: Twins, steps: int = STEPS) -> dict:
    """Step both crowds, asserting agreement at every step; what was exercised."""
    size = tw.n.size
    seen = {"clamped": 0, "dropping": 0, "planted": 0}
    for f in range(steps):
        pc, pn = tw.step()
        for name, a in pc.__dict__.items():
            b = getattr(pn, name)
            if a.dtype == bool:
                assert np.array_equal(a, b), (f, name)
            else:
                err = np.max(np.abs(a - b) / size) if a.size else 0.0
                assert err <= TOL, (f, name, err)
        for name in STATE:
            a, b = getattr(tw.c, name), getattr(tw.n, name)
            assert np.max(np.abs(a - b)) <= TOL * np.max(size), (f, name)
        seen["clamped"] += int(pn.clamped.sum())
        seen["dropping"] += int(np.count_nonzero(tw.n._drop > 0))
        seen["planted"] += int(pn.stance.sum())
    return seen


@pytest.mark.parametrize("terrain", tiered(["flat", "slope", "heightmap"], fast=1))
def test_a_crowd_agrees_on_every_terrain(terrain):
    """30 characters of every foot pattern, one with a short leg and one with undefined
    half-planes: the same poses and state as numpy's."""
    tw = Twins(30, terrain, seed=1)
    for crowd in tw.crowds.values():
        _shorten(crowd, 5, 2, 0.6)
        _straight(crowd)
    seen = _agree(tw)
    assert seen["clamped"] and seen["dropping"] and seen["planted"], seen


@pytest.mark.parametrize("pattern", tiered([0, 1, 2, 3], fast=2))
def test_one_character_agrees_with_every_foot_pattern(pattern):
    """One character (numpy's crowd-wide branches are then its own), each foot pattern (0:
    numpy's `_stance_foot` returns early), an action and a gait change."""
    tw = Twins(1, ("flat", "slope", "heightmap", "heightmap")[pattern], seed=pattern)
    for crowd in tw.crowds.values():
        crowd.pattern[:] = pattern
    _agree(tw)


def test_a_short_leg_is_clamped_alike():
    tw = Twins(1, "heightmap", seed=4, actions=False)
    for crowd in tw.crowds.values():  # (short enough that some frames clamp it)
        _shorten(crowd, 0, 0, 0.3)
    assert _agree(tw)["clamped"]


def test_a_wrong_call_is_an_exception():
    """A wrong array (size, type, read-only output) or count is a Python error, not a crash."""
    tw = Twins(2, "flat")
    tw.step()
    k, crowd = tw.c.kernel, tw.c
    good = crowd._place_arrays(np.zeros((3, 2)), np.zeros(2), np.zeros((3, 3, 2)),
                               np.zeros((6, 2)))
    spec = crowd._terrain_spec
    with pytest.raises(ValueError, match="place: array 0"):
        k.place((np.zeros((3, 3)),) + good[1:], spec, 0.0)
    with pytest.raises(ValueError, match="place: array 1"):
        k.place(good[:1] + (np.zeros(2, np.int64),) + good[2:], spec, 0.0)
    frozen = crowd.position.copy()
    frozen.flags.writeable = False
    with pytest.raises(ValueError, match="writable"):
        k.place(good[:6] + (frozen,) + good[7:], spec, 0.0)
    with pytest.raises(ValueError, match="arrays expected"):
        k.place(good[:5], spec, 0.0)
    with pytest.raises(ValueError, match="characters"):
        k.legs_after((None,) * 31, 0.0, -3, 0.7)
    with pytest.raises(ValueError, match="legs_after: array 0"):
        k.legs_after((None,) * 31, 0.0, 2, 0.7)


def test_a_binding_follows_arrays_that_change():
    """The kernel keeps the buffers of the arrays it saw at the last call (a binding per
    stage): an array replaced by another object between steps is the one written, and a wrong
    one in a bound place is still refused."""
    tw = Twins(3, "slope", seed=2)
    _agree(tw, 20)
    for crowd in tw.crowds.values():
        crowd.position = crowd.position.copy()
        crowd._drop = crowd._drop.copy()
    kept, before = tw.c.position, tw.c.position.copy()
    _agree(tw, 20)  # (position is compared at every step)
    assert tw.c.position is kept and not np.array_equal(kept, before)
    k, crowd = tw.c.kernel, tw.c
    bind = crowd._kernel_outputs[3][0]
    good = crowd._place_arrays(np.zeros((3, 3)), np.zeros(3), np.zeros((3, 3, 3)),
                               np.zeros((6, 3)))
    spec = crowd._terrain_spec
    k.place(good, spec, 0.0, bind)
    with pytest.raises(ValueError, match="place: array 6"):
        k.place(good[:6] + (np.zeros((3, 4)),) + good[7:], spec, 0.0, bind)
    with pytest.raises(ValueError, match="place: array 6"):
        k.place(good[:6] + (np.zeros(9, bool),) + good[7:], spec, 0.0, bind)
    with pytest.raises(ValueError, match="PyCapsule"):
        k.place(good, spec, 0.0, object())


def test_the_compiled_girdle_constants_are_adaptations():
    """legs.c's #defines of the girdles' follower (GIRDLE_*, NO_NEED) have the values of
    engine/adaptation.py's constants of the same names: the twins read them apart."""
    import re
    from pathlib import Path

    from mkmquad_cli.engine import adaptation

    source = (Path(adaptation.__file__).parent / "kernel_c" / "legs.c").read_text()
    defined = dict(re.findall(r"^#define ((?:GIRDLE_\w+)|NO_NEED) (\S+)$", source, re.M))
    assert {"GIRDLE_OMEGA", "GIRDLE_AHEAD_S", "GIRDLE_RELEASE_ACCEL", "GIRDLE_RELEASE_OVER",
            "NO_NEED"} <= set(defined)
    for name, value in defined.items():
        assert float(value) == getattr(adaptation, name), name
