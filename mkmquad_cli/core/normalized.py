"""`NormalizedMotion`: the type of a motion on the dimensionless quadruped skeleton.

What each channel holds is said in `encode.normalize` (which builds it) and docs/s4d.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .skeleton import Skeleton

SWING, STANCE, UNKNOWN = 0, 1, 2


#: Per-frame arrays: name -> (shape after the frame axis as a function of S, G; dtype).
CHANNELS = ("root_position", "body_rotation", "spine_points", "spine_lateral", "girdle_offsets",
            "segment_offsets", "leg_direction", "leg_scalars", "plane_leg", "plane_upper",
            "plane_distal", "support")


@dataclass(eq=False)
class NormalizedMotion:
    fps: float
    frame_time: float
    source: str
    units: str
    root: str  # the root point's name (a spine control point)
    body_size: float  # B, in the source's units
    morphology: dict  # segment lengths per limb (GenericSkeleton.morphology())
    spine: tuple[str, ...]  # control point names, tail tip … head tip
    spine_u: np.ndarray  # (S,) chord-length parameter of each control point, 0 … 1
    spine_attach: dict[str, str]  # limb -> the spine point its girdle hangs from
    segments: tuple[str, ...]
    segment_parents: tuple[str, ...]
    pattern: dict  # {"pattern", "fore", "hind", "basis", "overridden"}
    ground: dict  # {"up": [3], "horizontal": [[3],[3]], "slope": [2], "level": float (/B)}
    skeleton: Skeleton | None  # the source skeleton, to reconstruct on the original body
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    #: A seamless cycle (`cut --loop`): {"displacement": [x, y, z] (/B, per cycle), "frames"}.
    loop: dict | None = None

    @property
    def n_frames(self) -> int:
        return len(self.arrays["root_position"])

    def __getattr__(self, name):  # nm.leg_scalars etc.
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    def slice(self, frames: slice) -> NormalizedMotion:
        """The same motion restricted to ``frames`` (views, no copy)."""
        from dataclasses import replace

        return replace(self, arrays={k: v[frames] for k, v in self.arrays.items()})

    def body_matrices(self) -> np.ndarray:
        from scipy.spatial.transform import Rotation  # here, not at start-up

        return Rotation.from_quat(self.arrays["body_rotation"]).as_matrix()
