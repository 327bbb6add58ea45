"""Encoding block by block (encode/normalize.py): the same bytes as encoding every frame at once
from the whole forward kinematics (what `encode_source` did before), and a working memory
that does not grow with the number of frames."""

from __future__ import annotations

import tracemalloc
from dataclasses import replace

import numpy as np
import pytest
from testdata import DOG_SAMPLE, SAMPLES

from mkmquad_cli.core.kinematics import forward_kinematics_frames
from mkmquad_cli.detect.limb_map import find_limb_map
from mkmquad_cli.encode.normalize import encode
from mkmquad_cli.encode.reconstruct import Target
from mkmquad_cli.encode.targets import source_generic
from mkmquad_cli.pipelines.detect import run_detect
from mkmquad_cli.pipelines.encode import encode_source
from mkmquad_cli.pipelines.load import load


def _whole(src, det, block_frames):
    """The encoding from one frame-long FK, as `encode_source` computed it before blocks."""
    motion = src.motion
    gs = source_generic(motion, det.limb_map)
    joints = [i for i in gs.spine if motion.skeleton.children[i]]
    pos, rots = forward_kinematics_frames(motion.skeleton, motion.values, joints)
    ref = encode_source(src, det)
    return ref, encode(pos, gs, fps=motion.fps, frame_time=motion.frame_time, source=ref.source,
                       units=ref.units, support=ref.support, pattern=ref.pattern,
                       ground=ref.ground, skeleton=motion.skeleton,
                       spine_rotations={i: rots[:, k] for k, i in enumerate(joints)},
                       rest_positions=Target.rest_of(motion.skeleton), block_frames=block_frames)


@pytest.mark.parametrize("path", [DOG_SAMPLE, SAMPLES / "synth_horse_gallop.bvh"],
                         ids=["dog", "horse"])
@pytest.mark.parametrize("block_frames", [1, 37, 100_000])
def test_blocks_give_the_same_bytes_as_one_pass(path, block_frames):
    src = load(path)
    det = run_detect(src, find_limb_map(src.points))
    ref, whole = _whole(src, det, block_frames)
    assert ref.arrays.keys() == whole.arrays.keys()
    for name, a in ref.arrays.items():
        assert a.dtype == whole.arrays[name].dtype and a.shape == whole.arrays[name].shape
        assert a.tobytes() == whole.arrays[name].tobytes(), name
    assert np.array_equal(ref.spine_u, whole.spine_u)


def test_a_missing_point_is_named_with_its_frame_in_any_block():
    src = load(DOG_SAMPLE)
    det = run_detect(src, find_limb_map(src.points))
    pos = src.points.positions.copy()
    pos[300, 5] = np.nan
    gs = source_generic(src.motion, det.limb_map)
    with pytest.raises(Exception, match=f"{gs.names[5]} is missing at frame 300"):
        encode(pos, gs, fps=60.0, frame_time=1 / 60, source="x", units="cm",
               support=np.zeros((len(pos), 4), np.uint8), pattern={}, ground={},
               block_frames=64)


def _extra_memory(src, gs, frames: int) -> tuple[int, int]:
    """(traced peak less the output's bytes, position table bytes) of encoding ``frames``."""
    motion = src.motion
    reps = -(-frames // motion.n_frames)
    long = replace(motion, values=np.tile(motion.values, (reps, 1))[:frames])
    joints = [i for i in gs.spine if motion.skeleton.children[i]]

    def fetch(f0, f1):
        block, rots = forward_kinematics_frames(long.skeleton, long.values[f0:f1], joints)
        return block, {i: rots[:, k] for k, i in enumerate(joints)}

    tracemalloc.start()
    try:
        nm = encode(fetch, gs, fps=60.0, frame_time=1 / 60, source="x", units="cm",
                    support=np.zeros((frames, 4), np.uint8), pattern={}, ground={},
                    skeleton=long.skeleton, rest_positions=Target.rest_of(long.skeleton),
                    n_frames=frames)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    out = sum(a.nbytes for a in nm.arrays.values())
    return peak - out, frames * len(gs.names) * 3 * 8


@pytest.mark.slow
def test_the_working_memory_does_not_grow_with_the_frames():
    """Beyond its output, encoding holds a few blocks and one small number per spine segment
    and frame: 45,000 more frames cost less than a tenth of their position table more
    (encoding every frame at once held ~6 frame-long tables more than its output)."""
    src = load(DOG_SAMPLE)
    gs = source_generic(src.motion, find_limb_map(src.points))
    small, small_table = _extra_memory(src, gs, 15_000)
    big, big_table = _extra_memory(src, gs, 60_000)
    assert big - small < 0.12 * (big_table - small_table)
    assert big < 0.5 * big_table
