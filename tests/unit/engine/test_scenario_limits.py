"""Hostile scenarios and height maps (issue 18, point 8): each ends in a one-line error naming
the file and the problem, before any large allocation; the limits are the documented ones."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
from testdata import DATA
from typer.testing import CliRunner

from mkmquad_cli.cli.app import app
from mkmquad_cli.core.errors import MkmquadError
from mkmquad_cli.engine import scenario as sc
from mkmquad_cli.engine import terrain as tr
from mkmquad_cli.engine.scenario import ScenarioError, read_scenario
from mkmquad_cli.engine.terrain import load_heightmap

FOLDER = DATA / "scenario"
HERD = (FOLDER / "herd.toml").read_text()
runner = CliRunner()


def _scene(tmp_path, text):
    (tmp_path / "horse.toml").write_bytes((FOLDER / "horse.toml").read_bytes())
    (tmp_path / "walk.s4d").write_bytes((DATA / "s4d" / "v1.0_synth_walk.s4d").read_bytes())
    p = tmp_path / "s.toml"
    p.write_text(text.replace("../s4d/v1.0_synth_walk.s4d", "walk.s4d"))
    return p


def _npy_header(tmp_path, shape, dtype="<f8", name="bomb.npy"):
    """A .npy file whose header claims ``shape`` and holds 16 bytes of data."""
    p = tmp_path / name
    with open(p, "wb") as f:
        np.lib.format.write_array_header_1_0(f, {"descr": dtype, "fortran_order": False,
                                                  "shape": shape})
        f.write(b"\0" * 16)
    return p


def test_a_huge_claimed_heightmap_is_refused_before_allocating(tmp_path):
    p = _npy_header(tmp_path, (100_000, 100_000))
    assert p.stat().st_size < 200
    tracemalloc.start()
    with pytest.raises(MkmquadError, match=r"100000×100000 = 10000000000 samples; at most"):
        load_heightmap(p)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 1_000_000
    # within the limit but more data claimed than the file holds
    with pytest.raises(MkmquadError, match="but the file holds 16"):
        load_heightmap(_npy_header(tmp_path, (1000, 1000), name="short.npy"))


@pytest.mark.parametrize("array,message", [
    (np.array([["a", "b"], ["c", "d"]]), "holds numbers, not <U1"),
    (np.zeros((2, 2, 2)), "is 2-D, not of shape"),
    (np.full((3, 3), 1e308), "heights are at most"),
    (np.array([[0.0, np.inf], [0.0, 0.0]]), "finite 2-D array"),
])
def test_bad_heightmap_values_are_named(tmp_path, array, message):
    p = tmp_path / "h.npy"
    np.save(p, array, allow_pickle=False)
    with pytest.raises(MkmquadError, match=message) as e:
        load_heightmap(p)
    assert e.value.file == str(p) and "\n" not in e.value.message


def test_a_scaled_heightmap_is_bounded(tmp_path):
    p = tmp_path / "h.npy"
    np.save(p, np.ones((3, 3)))
    load_heightmap(p, scale=1e5)
    with pytest.raises(MkmquadError, match="1e\\+07"):
        load_heightmap(p, scale=1e7)


def test_positions_of_1e308_are_refused(tmp_path):
    text = HERD.replace("position = [0.0, 0.0, 0.0]", "position = [1e308, 0.0, 0.0]", 1)
    assert text != HERD
    with pytest.raises(ScenarioError, match=r"character\[0\].position must be 3 numbers within"):
        read_scenario(_scene(tmp_path, text))


def test_characters_times_frames_is_bounded(tmp_path, monkeypatch):
    # the documented limit, with a crowd that would be small per count but large in work
    assert sc.MAX_CHARACTER_FRAMES == 2_000_000
    chars = "".join(f'\n[[character]]\nname = "c{i}"\nmorphology = "horse.toml"\n'
                    for i in range(40))
    text = HERD.replace("duration_s = 6.0", "duration_s = 1000.0") + chars
    with pytest.raises(ScenarioError, match=r"42 × 60001 = 2520042 character-frames; at most "
                                            r"2000000"):
        read_scenario(_scene(tmp_path, text))


def test_the_cli_says_it_in_one_line(tmp_path):
    p = _npy_header(tmp_path, (100_000, 100_000))
    text = HERD.replace('kind = "slope"', f'kind = "heightmap"\nheightmap = "{p}"')
    scene = _scene(tmp_path, text)
    res = runner.invoke(app, ["animate", str(scene), "-o", str(tmp_path / "x.bvh")])
    assert res.exit_code == 1, res.output
    assert "samples; at most" in res.stderr and "Traceback" not in res.output
    assert len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x.bvh").exists()
    assert tr.MAX_HEIGHTMAP_SAMPLES == 16_000_000
