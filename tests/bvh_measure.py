"""What an animator measures on a written BVH, with code of its own: the tests' BVH reader and
forward kinematics (`own_fk`: numpy + scipy's Euler angles; none of mkmquad's code), the
feet found by name (the leaf end sites of the ``Fore``/``Hind`` chains), and the foot-contact
figures of `mkmquad_cli.engine.quality` recomputed from them, so that a test can compare the
two. The definitions (docs/engine.md, "Quality measured from the output"):

- a foot is *down* on a frame when its tip is within CONTACT_LEGLEN leg lengths of the terrain
  (height above the terrain under it);
- *slide*: over every run of consecutive down frames, the largest ground-plane (x, z) distance
  of the tip from where it was on the run's first frame, in leg lengths;
- *skating frames*: frames where the foot is down on it and on the one before and moved more
  than SKATE_LEGLEN_PER_FRAME leg lengths in the ground plane between them;
- *pop*: the largest change of the tip's velocity between two consecutive frames, in leg
  lengths per second (a jump of position shows as a huge one);
- *penetration*: the deepest the tip goes below the terrain, in leg lengths.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from own_fk import forward, read

CONTACT_LEGLEN = 0.02
SKATE_LEGLEN_PER_FRAME = 0.001


def feet(path: Path):
    """The four feet of a BVH (LF, RF, LH, RH): their tips (F, 4, 3), leg lengths (4,) (the sum
    of the four segment offsets above the tip) and the frame time."""
    names, parents, offsets, channels, values, dt, end = read(path)
    pos = forward(names, parents, offsets, channels, values)
    tips, legs = [], []
    for side, part in (("Left", "Fore"), ("Right", "Fore"), ("Left", "Hind"), ("Right", "Hind")):
        j = next(i for i, n in enumerate(names) if end[i] and n.startswith(side)
                 and part in n)
        length, k = 0.0, j
        for _ in range(4):
            length += float(np.linalg.norm(offsets[k]))
            k = parents[k]
        tips.append(pos[:, j])
        legs.append(length)
    return np.stack(tips, axis=1), np.array(legs), dt


def measure(tips: np.ndarray, legs: np.ndarray, dt: float, ground, frames=None) -> dict:
    """The contact figures of tips (F, 4, 3) over the terrain ``ground(x, z)``, on the frames
    ``frames`` (a boolean mask; all by default): the worst over the four feet."""
    f = len(tips)
    frames = np.ones(f, bool) if frames is None else frames
    out = {"slide": 0.0, "skating_frames": 0, "pop": 0.0, "penetration": 0.0}
    for j in range(4):
        p = tips[:, j] / legs[j]
        h = (tips[:, j, 1] - ground(tips[:, j, 0], tips[:, j, 2])) / legs[j]
        down = h <= CONTACT_LEGLEN
        out["penetration"] = max(out["penetration"], float(np.max(-h[frames], initial=0.0))) + 0.0
        start = 0
        for i in range(f):
            if down[i] and (i == 0 or not down[i - 1]):
                start = i
            if down[i] and frames[i]:
                d = np.hypot(*(p[i, [0, 2]] - p[start, [0, 2]]))
                out["slide"] = max(out["slide"], float(d))
            if i and down[i] and down[i - 1] and frames[i]:
                if np.hypot(*(p[i, [0, 2]] - p[i - 1, [0, 2]])) > SKATE_LEGLEN_PER_FRAME:
                    out["skating_frames"] += 1
            if 0 < i < f - 1 and frames[i]:
                jump = np.linalg.norm(p[i + 1] - 2 * p[i] + p[i - 1]) / dt
                out["pop"] = max(out["pop"], float(jump))
    return out
