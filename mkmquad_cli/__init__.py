"""mkmquad: quadruped gait analysis and motion preprocessing after MKM-quad.

The Python API the commands are made of::

    from mkmquad_cli import load, read_bvh, write_bvh, forward_kinematics, find_limb_map

    src = load("sample_data/dog_D1_009_pace_trot.bvh")   # Source: .points (and .motion for BVH)
    limbs = find_limb_map(src.points)                     # LF RF LH RH chains and lengths

Normalized motions (S4D) live in `mkmquad_cli.encode`, `.reconstruct`, `.retarget`, `.cut` and
`.io.s4d` (docs/encode.md).
"""

from .errors import BVHSyntaxError, LimbMapError, MkmquadError, TrackFormatError
from .io.bvh import read_bvh, write_bvh
from .io.registry import Source, detect_format, load
from .io.tracks import TrackOptions
from .kinematics import forward_kinematics
from .limbs import Limb, LimbMap, find_limb_map
from .motion import Motion
from .points import Points
from .skeleton import Skeleton

__version__ = "0.1.0"

__all__ = [
    "BVHSyntaxError", "Limb", "LimbMap", "LimbMapError", "MkmquadError", "Motion", "Points",
    "Skeleton", "Source", "TrackFormatError", "TrackOptions", "detect_format", "find_limb_map",
    "forward_kinematics", "load", "read_bvh", "write_bvh",
]
