"""The `encode` pipeline: a BVH (or 3-D track) file in, a `NormalizedMotion` out, with the
support constraints and the posture pattern found by `detect` (what the CLI and batch call)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..core.kinematics import forward_kinematics_frames
from ..core.limbs import LIMBS
from ..core.normalized import STANCE, SWING, UNKNOWN, NormalizedMotion
from ..core.source import Source
from ..encode.generic_skeleton import (
    EncodeError,
    generic_skeleton,
)
from ..encode.normalize import BLOCK_FRAMES, encode
from ..encode.reconstruct import Target
from ..encode.targets import source_generic
from .detect import Detection

_TO_Y_UP = {"y": np.eye(3), "z": np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),
            "x": np.array([[0.0, 1, 0], [1, 0, 0], [0, 0, -1]])}


def support_codes(det: Detection, n_frames: int) -> np.ndarray:
    """(frames, 4) support per limb: SWING, STANCE or UNKNOWN."""
    codes = np.full((n_frames, 4), SWING, np.uint8)
    for j, k in enumerate(LIMBS):
        ls = det.support.limbs[k]
        for a, b in ls.unknown:
            codes[a:b, j] = UNKNOWN
        for a, b in ls.stance:
            codes[a:b, j] = STANCE
    return codes


def pattern_of(det: Detection, override: str | None = None) -> dict:
    sup = det.support
    return {"pattern": override or sup.pattern, "fore": sup.pattern_fore, "hind": sup.pattern_hind,
            "basis": sup.pattern_basis, "overridden": override is not None}


def ground_of(det: Detection, body_size: float, rotate: np.ndarray) -> dict:
    """The fitted ground plane, in the encoding's y-up axes, lengths divided by the body size."""
    g = det.support.ground
    levels = [float(v) for v in g.levels.values()]
    return {"model": "plane", "up": (rotate @ g.up).tolist(),
            "horizontal": (g.horizontal @ rotate.T).tolist(), "slope": g.slope.tolist(),
            "level": float(np.median(levels)) / body_size if levels else 0.0}


#: The ``progress`` calls `encode_source` makes (a bar's length).
STEPS = 2


def _quiet(step: str) -> None:
    pass


def encode_source(source: Source, det: Detection, pattern: str | None = None,
                  progress: Callable[[str], None] = _quiet) -> NormalizedMotion:
    """Encode a loaded file with its detection (`detect.run_detect`); ``progress`` is called
    with the name of each step as it starts (`STEPS` calls)."""
    pts = source.points
    if pts.dims != 3:
        raise EncodeError("encoding needs 3-D positions (a 2-D side view cannot be normalized)",
                          pts.source)
    rotate = _TO_Y_UP.get(pts.up_axis)
    if rotate is None:
        raise EncodeError(f"unsupported up axis {pts.up_axis!r} for encoding", pts.source)
    n = pts.n_frames
    motion = source.motion
    progress("the skeleton's joints")
    if motion is not None:
        if pts.up_axis != "y":
            raise EncodeError("encoding reads a BVH as Y-up (the BVH convention); --up is not "
                              "supported here", pts.source)
        gs = source_generic(motion, det.limb_map)
        sk = motion.skeleton
        joints = [i for i in gs.spine if sk.children[i]]

        def pos(f0, f1):  # the spine's rotations are the FK's: it runs block by block
            block, rots = forward_kinematics_frames(sk, motion.values[f0:f1], joints)
            return block, {i: rots[:, k] for k, i in enumerate(joints)}

        rest = Target.rest_of(sk)
        fps, frame_time = motion.fps, motion.frame_time
    else:
        if pts.parents is None:
            raise EncodeError("encoding needs a skeleton (a BVH, or points with a hierarchy)",
                              pts.source)

        def pos(f0, f1):  # the positions turned y-up, a block at a time (no frame-long copy)
            block = pts.positions[f0:f1]
            return (block if pts.up_axis == "y" else block @ rotate.T), None

        parents = np.maximum(pts.parents, 0)
        bones = [np.linalg.norm(b - b[:, parents], axis=-1)
                 for b in (pos(f0, f0 + BLOCK_FRAMES)[0] for f0 in range(0, n, BLOCK_FRAMES))]
        lengths = np.nanmedian(np.concatenate(bones) if bones else np.empty((0, len(parents))),
                               axis=0)
        gs = generic_skeleton(pts.names, pts.parents, lengths, det.limb_map, pts.source)
        sk, rest = None, None
        fps, frame_time = pts.fps, 1.0 / pts.fps
    body = gs.body_size
    progress("encoding")
    return encode(pos, gs, fps=fps, frame_time=frame_time, source=pts.source, units=pts.units,
                  support=support_codes(det, pts.n_frames), pattern=pattern_of(det, pattern),
                  ground=ground_of(det, body, rotate), skeleton=sk, rest_positions=rest,
                  n_frames=n)
