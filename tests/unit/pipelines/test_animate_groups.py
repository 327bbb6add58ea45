"""animate's writer computes and formats the channels of characters that share a body in
groups (`animate_output._by_body`, bounded by GROUP and GROUP_BYTES): the groups cover every
character once, in order, within the bounds, and a character's BVH is the same bytes whatever
its group."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from mkmquad_cli.engine.scenario import read_scenario
from mkmquad_cli.pipelines import animate_output
from mkmquad_cli.pipelines.animate import animate
from mkmquad_cli.pipelines.animate_output import _by_body, write_outputs

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "benchmarks"))
from crowd_scene import write_crowd  # noqa: E402


@pytest.fixture(scope="module")
def crowd(tmp_path_factory):
    """The benchmark's crowd (three bodies in turn), 12 characters over 0.5 s."""
    scene = write_crowd(tmp_path_factory.mktemp("crowd"), 12, 0.5, seed=1)
    return animate(read_scenario(scene))


def test_the_groups_cover_every_character_within_their_bounds(crowd, monkeypatch):
    monkeypatch.setattr(animate_output, "GROUP_BYTES", 3 * crowd.frames * 8 * 120)
    groups = _by_body(crowd)
    assert sorted(c for g in groups for c in g) == list(range(12))
    for g in groups:
        assert len({id(crowd.targets[c]) for c in g}) == 1  # one body a group
        channels = crowd.targets[g[0]].skeleton.n_channels
        assert len(g) <= max(1, 3 * 120 // channels) and g == sorted(g)
    monkeypatch.setattr(animate_output, "GROUP_BYTES", 1)
    assert all(len(g) == 1 for g in _by_body(crowd))


def test_a_characters_bvh_is_the_same_bytes_whatever_its_group(crowd, tmp_path, monkeypatch):
    for folder in ("grouped", "alone"):
        (tmp_path / folder).mkdir()
    grouped = write_outputs(crowd, tmp_path / "grouped" / "c.bvh")
    assert max(len(g) for g in _by_body(crowd)) > 1
    monkeypatch.setattr(animate_output, "GROUP_BYTES", 1)  # every character alone
    alone = write_outputs(crowd, tmp_path / "alone" / "c.bvh")
    assert len(grouped) == len(alone) == 12
    for p, q in zip(grouped, alone, strict=True):
        assert p.read_bytes() == q.read_bytes()
