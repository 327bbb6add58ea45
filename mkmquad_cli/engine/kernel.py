"""The engine's compiled step (the optional extension `_mkmquad_engine`, engine/kernel_c/*.c).

Each stage of `runtime.Crowd.step` has a numpy implementation (the reference, and the fallback
where the extension is not built) and a C twin that does the same arithmetic for one character
at a time, called once per stage over the whole crowd. A crowd uses the C stages when the
extension is importable, unless ``MKMQUAD_ENGINE=numpy`` is set in the environment or its
``kernel`` attribute is set to None (the agreement tests step both ways and compare).
"""

from __future__ import annotations

import os
from functools import lru_cache

import numpy as np


@lru_cache(maxsize=1)
def load():
    """The compiled module, or None (not built, or ``MKMQUAD_ENGINE=numpy``)."""
    if os.environ.get("MKMQUAD_ENGINE") == "numpy":
        return None
    try:
        import _mkmquad_engine
    except ImportError:
        return None
    return _mkmquad_engine


def terrain_spec(terrain) -> tuple:
    """A terrain (`engine.terrain` Flat, Slope or HeightMap) as the kernel reads it:
    ``(kind, (height, cos_a, sin_a, tan_s, cell), map)``, its constants computed by numpy as
    the numpy terrain computes them (so both give the same bits). None for a terrain the
    kernel does not know (any other callable): the numpy stages then run."""
    from .terrain import Flat, HeightMap, Slope

    none = np.zeros((2, 2))
    if type(terrain) is Flat:
        return 0, (float(terrain.height), 0.0, 0.0, 0.0, 1.0), none
    if type(terrain) is Slope:
        a = np.radians(terrain.direction_deg)
        return 1, (float(terrain.height), float(np.cos(a)), float(np.sin(a)),
                   float(np.tan(np.radians(terrain.slope_deg))), 1.0), none
    if type(terrain) is HeightMap:
        return 2, (float(terrain.height), 0.0, 0.0, 0.0, float(terrain.cell)), \
            np.ascontiguousarray(terrain.heights, float)
    return None
