"""The foot metrics of a crowd in one pass (`engine.quality.quality`, vectorized over the
characters in numpy, or by its compiled twin kernel_c/quality.c) give the figures
`foot_figures` gives character by character: on the recorded runs of every sample scenario (as
`animate --metrics` reports them) and of a crowd of the benchmark's scene through gait changes
on every terrain kind, equal to 1e-12; the compiled and the numpy pass give the same bits."""

from __future__ import annotations

import numpy as np
import pytest
from engine_twins import Twins, needs_kernel
from testdata import SAMPLES
from tiers import tiered

from mkmquad_cli.core.limbs import LIMBS
from mkmquad_cli.engine import kernel as engine_kernel
from mkmquad_cli.engine.quality import crowd_figures, foot_figures, quality
from mkmquad_cli.engine.scenario import read_scenario
from mkmquad_cli.engine.terrain import Flat, HeightMap, Slope, terrain_from
from mkmquad_cli.pipelines.animate import animate
from mkmquad_cli.pipelines.animate_output import metrics

SCENARIOS = sorted(p.name for p in (SAMPLES / "scenarios").glob("*.toml"))
#: quality's two passes: the compiled twin (where built) and numpy's
PASSES = [pytest.param("auto", id="compiled", marks=needs_kernel), pytest.param(None, id="numpy")]


def reference(tips, legs, ground, dt, clamped, names, transitions=(), settle_s=0.5) -> dict:
    """`quality` as it was before it was vectorized: `foot_figures` character by character,
    and window by window (7fc9e40)."""
    f = tips.shape[0]
    t = np.arange(f) * dt
    out = {"contact_leglen": 0.02, "skate_leglen_per_frame": 0.001, "characters": {},
           "transitions": []}
    for c, name in enumerate(names):
        feet = np.ascontiguousarray(tips[:, :, :, c].transpose(0, 2, 1))
        fig = foot_figures(feet, legs[:, c], ground, dt)
        fig["clamped_frames"] = int(clamped[:, :, c].sum())
        out["characters"][name] = fig
        for tr in transitions:
            if tr["character"] != name:
                continue
            end = tr["switch_s"] + tr["blend_s"] + settle_s
            window = (t >= tr["at_s"] - 1e-9) & (t <= end + 1e-9)
            w = foot_figures(feet, legs[:, c], ground, dt, window)
            w["clamped_frames"] = int(clamped[window, :, c].sum())
            out["transitions"].append({"character": name, "from": tr["from_gait"],
                                       "to": tr["to_gait"], "from_s": tr["at_s"],
                                       "to_s": float(end), **w})
    figs = list(out["characters"].values())
    out["worst"] = {k: max(fg[k] for fg in figs) for k in figs[0]} if figs else {}
    return out


def same(a, b, path="") -> None:
    """``a`` and ``b`` hold the same keys, items and types; numbers equal to 1e-12."""
    assert type(a) is type(b), (path, type(a), type(b))
    if isinstance(a, dict):
        assert list(a) == list(b), path
        for k in a:
            same(a[k], b[k], f"{path}/{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            same(x, y, f"{path}[{i}]")
    elif isinstance(a, float):
        assert a == pytest.approx(b, rel=1e-12, abs=1e-12), (path, a, b)
    else:
        assert a == b, (path, a, b)


@pytest.fixture(scope="module")
def crowd_runs():
    """Per terrain kind: 30 characters of the benchmark's scene (dog, horse, bear; walk, trot,
    gallop; each changing gait once, a quarter with an action) recorded over 150 steps; the
    left fore feet of five of them dragged forward by 0.003 leg lengths a frame (the engine's
    own feet no longer skate: so that every figure has something to count)."""
    runs = {}
    for kind in ("heightmap", "slope", "flat"):
        tw = Twins(30, kind, seed=3)
        frames = [tw.step()[1] for _ in range(150)]
        tips = np.stack([p.extremity for p in frames])
        legs = tw.n.upper + tw.n.distal
        tips[:, 0, 0, :5] += 0.003 * np.arange(150)[:, None] * legs[0, :5]
        clamped = np.stack([p.clamped for p in frames])
        runs[kind] = (tips, legs, tw.n.terrain, clamped,
                      [str(i) for i in range(30)], tw.transitions["n"])
    return runs


@pytest.fixture(scope="module")
def grounds():
    """Per terrain kind: the benchmark's scene stepped compiled, its tips and the terrain under
    them as the step's contacts found it (`FootContacts.tip_ground`), 150 steps."""
    runs = {}
    for kind in ("heightmap", "slope", "flat"):
        tw = Twins(30, kind, seed=4)
        tips, under = [], []
        for _ in range(150):
            tips.append(tw.step()[0].extremity)
            under.append(tw.c.contacts.tip_ground.copy())
        runs[kind] = np.stack(tips), np.stack(under), tw.c
    return runs


@pytest.mark.parametrize("kernel", PASSES)
@pytest.mark.parametrize("kind", ["heightmap", "slope", "flat"])
def test_the_runs_own_heights_under_the_tips_give_the_same_figures(grounds, kind, kernel):
    """The step's contacts know the terrain under every tip: it is the terrain looked up at the
    tips the step outputs (the same bits), so figures from it are the figures."""
    tips, under, crowd = grounds[kind]
    np.testing.assert_array_equal(under, crowd.terrain(tips[:, 0], tips[:, 2]))
    legs, names = crowd.upper + crowd.distal, [str(i) for i in range(30)]
    clamped = np.zeros((len(tips), 4, 30), bool)
    looked_up = quality(tips, legs, crowd.terrain, 1 / 60, clamped, names, kernel=kernel)
    given = quality(tips, legs, crowd.terrain, 1 / 60, clamped, names, kernel=kernel,
                    heights=under)
    same(given, looked_up)
    assert looked_up["worst"]["slide_leglen"] > 0  # feet were down: the figures say something
    # given heights are what is read: with the ground a leg length lower no foot is down
    raised = quality(tips, legs, crowd.terrain, 1 / 60, clamped, names, kernel=kernel,
                     heights=under - legs)
    assert raised["worst"]["penetration_leglen"] == 0.0
    assert raised["worst"]["slide_leglen"] == 0.0 and raised["worst"]["skating_frames"] == 0
    with pytest.raises(ValueError, match="heights must be of shape"):
        quality(tips, legs, crowd.terrain, 1 / 60, clamped, names, kernel=kernel,
                heights=under[1:])


@pytest.mark.parametrize("kernel", PASSES)
@pytest.mark.parametrize("kind", ["heightmap", "slope", "flat"])
def test_a_crowd_through_gait_changes_has_the_per_character_figures(crowd_runs, kind, kernel):
    tips, legs, ground, clamped, names, trs = crowd_runs[kind]
    assert len(trs) == 30 and clamped.dtype == bool
    got = quality(tips, legs, ground, 1 / 60, clamped, names, trs, kernel=kernel)
    same(got, reference(tips, legs, ground, 1 / 60, clamped, names, trs))
    # the figures are not all zero: the comparison compares something
    figs = got["characters"].values()
    assert max(f["pop_leglen_s"] for f in figs) > 0 and max(f["slide_leglen"] for f in figs) > 0
    assert sum(f["skating_frames"] for f in figs) > 0 and len(got["transitions"]) == 30


def test_the_figures_do_not_depend_on_the_pass_size(crowd_runs):
    tips, legs, ground, clamped, names, trs = crowd_runs["heightmap"]
    chars = np.arange(0, 30, 2)
    windows = np.random.default_rng(0).random((len(tips), len(chars))) < 0.5
    one = crowd_figures(tips, legs, ground, 1 / 60, chars, windows, chunk=1, kernel=None)
    for chunk in (4 * 150 * 7, 1 << 30):
        other = crowd_figures(tips, legs, ground, 1 / 60, chars, windows, chunk=chunk,
                              kernel=None)
        for a, b in zip(one, other, strict=True):
            for k in a:
                assert np.array_equal(a[k], b[k]), (chunk, k)


@pytest.mark.parametrize("kernel", PASSES)
@pytest.mark.parametrize("frames", [1, 2, 3, 7])
def test_short_runs_and_random_feet(frames, kernel):
    """Runs shorter than the second difference, feet under and over a slope, duplicate names
    and a transition of a character not in the crowd (the reference's behaviour)."""
    rng = np.random.default_rng(frames)
    c = 5
    tips = rng.normal(0, 0.05, (frames, 3, 4, c))
    legs = rng.uniform(0.3, 1.0, (4, c))
    clamped = rng.random((frames, 4, c)) < 0.3
    names = ["a", "b", "a", "c", "d"]
    trs = [{"character": n, "at_s": a, "switch_s": a + 0.01, "blend_s": 0.02,
            "from_gait": "walk", "to_gait": "trot"} for n, a in
           (("a", 0.0), ("c", 0.03), ("z", 0.0), ("a", 0.05))]
    ground = Slope(10.0, 30.0, 0.01)
    same(quality(tips, legs, ground, 1 / 60, clamped, names, trs, kernel=kernel),
         reference(tips, legs, ground, 1 / 60, clamped, names, trs))


@pytest.mark.parametrize("kernel", PASSES)
def test_no_frame_has_no_figure(kernel):
    """(`foot_figures` cannot take a run of no frame.)"""
    q = quality(np.zeros((0, 3, 4, 2)), np.ones((4, 2)), Flat(), 0.1, np.zeros((0, 4, 2), bool),
                ["a", "b"], kernel=kernel)
    assert q["worst"] == {"slide_leglen": 0.0, "skating_frames": 0, "pop_leglen_s": 0.0,
                          "penetration_leglen": 0.0, "clamped_frames": 0}


@pytest.mark.parametrize("kernel", PASSES)
def test_no_character(kernel):
    tips, legs, clamped = np.zeros((10, 3, 4, 0)), np.zeros((4, 0)), np.zeros((10, 4, 0), bool)
    assert quality(tips, legs, Flat(), 0.1, clamped, [], kernel=kernel) == reference(
        tips, legs, Flat(), 0.1, clamped, [])


@pytest.mark.parametrize("name", tiered(SCENARIOS, fast=1))
def test_animate_metrics_report_the_per_character_figures(name):
    """`animate --metrics`'s quality block (pipelines.animate_output.metrics) on a sample scenario's
    recorded run: the figures of `foot_figures`, character by character."""
    sc = read_scenario(SAMPLES / "scenarios" / name)
    an = animate(sc)
    legs = np.array([[t.generic.legs[k].full for k in LIMBS] for t in an.targets]).T
    got = metrics(an)["quality"]
    same(got, reference(an.joints["extremity"], legs, terrain_from(sc.terrain),
                        1.0 / sc.fps, an.clamped, an.names, an.transitions))
    assert len(got["transitions"]) == len(an.transitions) > 0


def heightmap_walk(rng, f: int, c: int):
    """A height map, ``c`` characters' feet (F, 3, 4, C) wandering near it (1 cm under to 3 cm
    over) and their legs' lengths (4, C)."""
    ground = HeightMap(rng.normal(0, 0.03, (50, 50)), cell=0.5)
    x, z = rng.uniform(0, 20, (2, 4, c))
    walk = np.cumsum(rng.normal(0, 0.002, (f, 2, 4, c)), axis=0)
    tips = np.empty((f, 3, 4, c))
    tips[:, 0], tips[:, 2] = x + walk[:, 0], z + walk[:, 1]
    tips[:, 1] = ground(tips[:, 0], tips[:, 2]) + rng.uniform(-0.01, 0.03, (f, 4, c))
    return ground, tips, rng.uniform(0.4, 1.2, (4, c))


@pytest.mark.parametrize("kernel", PASSES)
def test_a_heightmap_crowd_of_several_passes(kernel):
    """A crowd larger than one pass (CHUNK) over a height map, every foot near the ground."""
    rng = np.random.default_rng(5)
    f, c = 40, 700
    ground, tips, legs = heightmap_walk(rng, f, c)
    clamped = rng.random((f, 4, c)) < 0.05
    names = [f"c{i}" for i in range(c)]
    trs = [{"character": f"c{i}", "at_s": 0.1, "switch_s": 0.2, "blend_s": 0.1,
            "from_gait": "trot", "to_gait": "walk"} for i in range(0, c, 3)]
    same(quality(tips, legs, ground, 1 / 60, clamped, names, trs, kernel=kernel),
         reference(tips, legs, ground, 1 / 60, clamped, names, trs))


@needs_kernel
@pytest.mark.parametrize("kind", ["heightmap", "slope", "flat"])
def test_the_compiled_pass_gives_numpys_bits(crowd_runs, kind):
    """The compiled twin and numpy's pass: every figure the same bits, over all frames and
    over windows of every shape (random masks, several per character, out-of-crowd ones),
    on the recorded crowd and on feet at random, some NaN."""
    tips, legs, ground, clamped, names, trs = crowd_runs[kind]
    rng = np.random.default_rng(1)
    chars = np.array([3, 0, 29, 3, 17, 31, -1, 5, 5, 5])
    windows = rng.random((len(tips), len(chars))) < 0.6
    noisy = tips + rng.normal(0, 0.01, tips.shape)
    noisy[7, 1, 2, 4] = np.nan
    for feet in (tips, noisy):
        c = crowd_figures(feet, legs, ground, 1 / 60, chars, windows, kernel=engine_kernel.load())
        n = crowd_figures(feet, legs, ground, 1 / 60, chars, windows, kernel=None)
        for a, b in zip(c, n, strict=True):
            for k in a:
                np.testing.assert_array_equal(a[k], b[k], err_msg=k)


@needs_kernel
def test_the_compiled_pass_gives_numpys_bits_over_several_blocks():
    """A crowd of several of the compiled pass's blocks of characters (quality.c's QB, 256)
    and a partial last one, over a height map: looked up and given heights, windows of
    characters in every block (several per character, one at the last), a NaN foot; the same
    bits as numpy's pass."""
    rng = np.random.default_rng(11)
    f, c = 30, 2 * 256 + 37
    ground, tips, legs = heightmap_walk(rng, f, c)
    tips[4, 1, 3, 300] = np.nan
    chars = np.array([0, 255, 256, 256, 511, 512, 530, c - 1, 7, 300])
    windows = rng.random((f, len(chars))) < 0.6
    heights = np.ascontiguousarray(ground(tips[:, 0], tips[:, 2]))
    for given in (None, heights):
        a = crowd_figures(tips, legs, ground, 1 / 60, chars, windows,
                          kernel=engine_kernel.load(), heights=given)
        b = crowd_figures(tips, legs, ground, 1 / 60, chars, windows, kernel=None,
                          heights=given)
        assert np.isnan(a[0]["pop_leglen_s"][300])
        for x_, y_ in zip(a, b, strict=True):
            for k in x_:
                np.testing.assert_array_equal(x_[k], y_[k], err_msg=k)


@needs_kernel
def test_a_wrong_call_of_the_compiled_pass_is_an_exception():
    k = engine_kernel.load()
    spec, lim = engine_kernel.terrain_spec(Flat()), (0.02, 0.001)
    ok = (np.zeros((5, 3, 4, 2)), np.ones((4, 2)), np.zeros(3, np.int64),
          np.zeros((5, 0), bool), np.zeros((4, 2)), np.zeros((4, 0)))
    k.quality(ok, 5, 2, 0, 0.1, lim, spec)
    with pytest.raises(ValueError):
        k.quality(ok, 6, 2, 0, 0.1, lim, spec)  # more frames than the tips hold
    with pytest.raises(ValueError):
        k.quality(ok[:4] + (np.zeros((4, 2), np.float32),) + ok[5:], 5, 2, 0, 0.1, lim, spec)
    with pytest.raises(ValueError):
        k.quality(ok[:2] + (np.array([0, 2, 1]),) + ok[3:], 5, 2, 0, 0.1, lim, spec)  # falling


@needs_kernel
def test_the_compiled_pass_decides_the_skate_limit_and_the_largest_slide_as_numpy():
    """Feet moving within 1e-15 of the skate limit per frame, and slides that tie: the
    same bits."""
    rng = np.random.default_rng(7)
    f, c = 50, 40
    legs = rng.uniform(0.4, 1.2, (4, c))
    step = legs * 0.001 * (1 + rng.choice([-2e-15, -1e-16, 0.0, 1e-16, 2e-15], (f, 4, c)))
    tips = np.zeros((f, 3, 4, c))
    tips[:, 0] = np.cumsum(step, axis=0)
    tips[:, 2] = np.where(rng.random((f, 4, c)) < 0.1, 0.0, tips[:, 0] * 0.0)
    tips[::7, 1] = 0.5  # lifted now and then: new down runs
    tips[:, 0, :, ::5] = np.round(tips[:, 0, :, ::5], 4)  # repeated slides (ties)
    chars = np.arange(0, c, 3)
    windows = rng.random((f, len(chars))) < 0.7
    a = crowd_figures(tips, legs, Flat(), 1 / 60, chars, windows, kernel=engine_kernel.load())
    b = crowd_figures(tips, legs, Flat(), 1 / 60, chars, windows, kernel=None)
    assert 0 < a[0]["skating_frames"].sum() < 4 * (f - 1) * c
    for x, y in zip(a, b, strict=True):
        for k in x:
            np.testing.assert_array_equal(x[k], y[k], err_msg=k)
