"""Write the S4D golden file of this version (run from the repository root):

    python tests/data/s4d/make_golden.py

A golden file is written once per format version and never rewritten: later readers must read
it (or refuse it clearly), as ozz-animation keeps one archive per version.
"""

from pathlib import Path

from mkmquad_cli.core.source import Source
from mkmquad_cli.detect.limb_map import find_limb_map
from mkmquad_cli.gait.synth import SynthSpec, synthesize
from mkmquad_cli.io.s4d import write_s4d
from mkmquad_cli.pipelines.detect import run_detect
from mkmquad_cli.pipelines.encode import encode_source

if __name__ == "__main__":
    motion, _ = synthesize(SynthSpec(gait="walk", posture="unguligrade", fps=30.0, strides=2,
                                     leg_length_m=1.2))
    src = Source(points=motion.points(units="m"), motion=motion)
    det = run_detect(src, find_limb_map(src.points))
    write_s4d(encode_source(src, det), Path(__file__).with_name("v1.0_synth_walk.s4d"))
