"""mkmquad: quadruped gait analysis and motion preprocessing after MKM-quad.

The Python API the commands are made of::

    from mkmquad_cli import load, read_bvh, write_bvh, forward_kinematics, find_limb_map

    src = load("sample_data/dog_D1_009_pace_trot.bvh")   # Source: .points (and .motion for BVH)
    limbs = find_limb_map(src.points)                     # LF RF LH RH chains and lengths

Normalized motions (S4D) live in `mkmquad_cli.pipelines.encode`, `.reconstruct`, `.retarget`, `.cut` and
`.io.s4d` (docs/encode.md).
"""

from .core.errors import BVHSyntaxError, LimbMapError, MkmquadError, TrackFormatError
from .core.kinematics import forward_kinematics
from .core.limbs import Limb, LimbMap
from .core.motion import Motion
from .core.points import Points
from .core.skeleton import Skeleton
from .core.source import Source
from .detect.limb_map import find_limb_map
from .io.bvh import read_bvh, write_bvh
from .io.registry import detect_format
from .io.tracks import TrackOptions
from .pipelines.load import load

__version__ = "0.1.0"

__all__ = [
    "BVHSyntaxError", "Limb", "LimbMap", "LimbMapError", "MkmquadError", "Motion", "Points",
    "Skeleton", "Source", "TrackFormatError", "TrackOptions", "detect_format", "find_limb_map",
    "forward_kinematics", "load", "read_bvh", "write_bvh",
]
