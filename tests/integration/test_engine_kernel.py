"""The compiled step against the numpy reference, judged from the written files (issue 19):
every sample scenario animated twice, once with the compiled stages (`engine.kernel`) and once
with the numpy ones, gives the same BVH (every channel of every frame) and the same metrics.
The stages' own agreement tests (tests/unit/engine/test_kernel_*.py) compare the arrays."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from engine_twins import needs_kernel
from testdata import SAMPLES
from tiers import tiered
from typer.testing import CliRunner

from mkmquad_cli.cli.app import app
from mkmquad_cli.engine import kernel
from mkmquad_cli.engine.scenario import read_scenario
from mkmquad_cli.pipelines.animate import driven

SCENES = SAMPLES / "scenarios"
SCENARIOS = sorted(p.name for p in SCENES.glob("*.toml"))
runner = CliRunner()
STAGES = {"posture", "place", "legs_before", "contacts", "legs_after"}
DRIVE = {"drive_before", "drive_after"}  # and in a scene driven by speed


def _animate(scene, out):
    out.parent.mkdir()
    res = runner.invoke(app, ["animate", str(scene), "-o", str(out), "--metrics",
                              str(out.with_suffix(".json"))])
    assert res.exit_code == 0, res.output
    return json.loads(out.with_suffix(".json").read_text())


def _motion(path):
    """A BVH's MOTION section as an array of numbers (frames × channels)."""
    text = path.read_text().split("MOTION", 1)[1].splitlines()
    rows = [line.split() for line in text[3:] if line.strip()]
    return np.array(rows, float)


@needs_kernel
@pytest.mark.parametrize("name", tiered(SCENARIOS, fast=1))
def test_compiled_and_numpy_steps_write_the_same_bvh(name, tmp_path, monkeypatch):
    counting = _Counting(kernel.load())
    monkeypatch.setattr(kernel, "load", lambda: counting)
    compiled = _animate(SCENES / name, tmp_path / "c" / "out.bvh")
    # every compiled stage ran (else this would compare numpy with itself)
    assert set(counting.calls) >= STAGES, counting.calls
    if driven(read_scenario(SCENES / name)):
        assert set(counting.calls) >= DRIVE, counting.calls
    monkeypatch.setattr(kernel, "load", lambda: None)
    reference = _animate(SCENES / name, tmp_path / "n" / "out.bvh")
    assert len(compiled["outputs"]) == len(reference["outputs"])
    for a, b in zip(compiled["outputs"], reference["outputs"], strict=True):
        ma, mb = _motion(Path(a)), _motion(Path(b))
        assert ma.shape == mb.shape
        # the BVH's own precision: any real difference of the step shows far above it
        assert np.abs(ma - mb).max() <= 1e-5, name
    got, want = dict(_leaves(compiled["quality"])), dict(_leaves(reference["quality"]))
    got.update(_leaves(compiled["joint_jump_max"], "jump"))
    want.update(_leaves(reference["joint_jump_max"], "jump"))
    assert got.keys() == want.keys()
    for k, v in want.items():
        assert got[k] == (pytest.approx(v, rel=1e-6, abs=1e-9) if isinstance(v, float) else v), k


class _Counting:
    """The compiled module, counting the calls of each stage."""

    def __init__(self, module):
        self.module, self.calls = module, Counter()

    def __getattr__(self, name):
        fn = getattr(self.module, name)

        def counted(*args):
            self.calls[name] += 1
            if name == "posture" and len(args) > 8 and args[8] is not None:
                self.calls["drive_after"] += 1  # (in the posture's pass: Drive.fused_after)
            return fn(*args)
        return counted


def _leaves(tree, path=""):
    """(path, value) of every number and text in a JSON tree."""
    items = tree.items() if isinstance(tree, dict) else enumerate(tree)
    for k, v in items:
        if isinstance(v, (dict, list)):
            yield from _leaves(v, f"{path}/{k}")
        else:
            yield f"{path}/{k}", v
