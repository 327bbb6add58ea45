"""Build the motions and bodies the example scenarios use (run from the repository root):

    python sample_data/scenarios/make_scenarios.py

Every file here is synthetic (mkmquad synth → encode → cut --loop), so it is exactly
reproducible; the script is what makes them, the scenario files are written by hand.
"""

from pathlib import Path

import numpy as np
from mkmquad_cli.cut import source_loop
from mkmquad_cli.synth import SynthSpec, synthesize

from mkmquad_cli.io.registry import Source
from mkmquad_cli.io.s4d import write_s4d

HERE = Path(__file__).parent

if __name__ == "__main__":
    for gait in ("walk", "trot", "rotary_gallop"):
        m, _ = synthesize(SynthSpec(gait=gait, posture="digitigrade", strides=5, fps=60.0))
        src = Source(points=m.points(units="m"), motion=m)
        write_s4d(source_loop(src), HERE / f"{gait}_loop.s4d")
    bumps = np.random.default_rng(7).normal(0.0, 1.0, (40, 40))
    from scipy.ndimage import gaussian_filter

    np.save(HERE / "meadow.npy", gaussian_filter(bumps, 3.0) * 0.4, allow_pickle=False)
