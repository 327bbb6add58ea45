"""Which animal (issue 17, point 4): a multi-animal DeepLabCut or SLEAP file is read one
individual at a time, lists its individuals, and says so when none was chosen."""

from __future__ import annotations

import numpy as np
import pytest

from mkmquad_cli.core.errors import MkmquadError
from mkmquad_cli.io.tracks import TrackOptions
from mkmquad_cli.pipelines.load import load

PARTS = ("nose", "withers", "LF", "RF", "LH", "RH")


def _two_animal_dlc(path, frames=40):
    """A multi-animal DeepLabCut CSV (scorer, individuals, bodyparts, coords): ``a`` at x = 100 +
    frame, ``b`` 500 px to its right; likelihoods 0.9."""
    head = ["scorer", "individuals", "bodyparts", "coords"]
    cols = [(who, p, c) for who in ("a", "b") for p in PARTS for c in ("x", "y", "likelihood")]
    rows = [[h] + [{"scorer": "net", "individuals": w, "bodyparts": p, "coords": c}[h]
                   for w, p, c in cols] for h in head]
    for f in range(frames):
        row = [str(f)]
        for who, p, c in cols:
            base = 100.0 + f + (500.0 if who == "b" else 0.0) + 10 * PARTS.index(p)
            row.append(str({"x": base, "y": 200.0 + PARTS.index(p), "likelihood": 0.9}[c]))
        rows.append(row)
    path.write_text("\n".join(",".join(r) for r in rows) + "\n")
    return path


def test_a_multi_animal_dlc_file_is_read_per_individual(tmp_path):
    path = _two_animal_dlc(tmp_path / "twoDLC_resnet50_x.csv")
    a = load(path, TrackOptions(individual="a", fps=30.0))
    b = load(path, TrackOptions(individual="b", fps=30.0))
    assert a.points.names == PARTS and a.points.n_frames == 40
    assert np.allclose(b.points.positions[..., 0] - a.points.positions[..., 0], 500.0)
    got = b.points.meta["assumptions"]["individual"]
    assert got == {"value": "b", "source": "option", "choices": ["a", "b"]}
    assert not any("animals" in w for w in b.points.meta["warnings"])


def test_without_individual_the_file_says_it_holds_several(tmp_path):
    path = _two_animal_dlc(tmp_path / "twoDLC_resnet50_x.csv")
    src = load(path, TrackOptions(fps=30.0))
    got = src.points.meta["assumptions"]["individual"]
    assert got["source"] == "default" and got["value"] == "a" and got["choices"] == ["a", "b"]
    assert any("holds 2 animals (a, b)" in w and "--individual" in w
               for w in src.points.meta["warnings"])
    with pytest.raises(MkmquadError, match="no individual 'c'; the file has a, b"):
        load(path, TrackOptions(individual="c", fps=30.0))
