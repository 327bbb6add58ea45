"""What an animator measures on a written BVH, with code of its own: a small BVH reader and
forward kinematics (numpy + scipy's Euler angles; none of mkmquad's readers or kinematics), the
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

import re
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

CONTACT_LEGLEN = 0.02
SKATE_LEGLEN_PER_FRAME = 0.001


def read_bvh(path: Path):
    """(names, parents, offsets (J, 3), channels per joint, end-site flags, frame time,
    values (F, K))."""
    text = Path(path).read_text()
    head, motion = text.split("MOTION", 1)
    tokens = head.split()
    names, parents, offsets, channels, end = [], [], [], [], []
    stack, i = [], 0
    while i < len(tokens):
        tok = tokens[i]
        if tok in ("ROOT", "JOINT") or tok == "End":
            name = tokens[i + 1] if tok != "End" else names[stack[-1]] + "_end"
            names.append(name)
            parents.append(stack[-1] if stack else -1)
            end.append(tok == "End")
            offsets.append(np.zeros(3))
            channels.append([])
            i += 2
        elif tok == "{":
            stack.append(len(names) - 1)
            i += 1
        elif tok == "}":
            stack.pop()
            i += 1
        elif tok == "OFFSET":
            offsets[stack[-1]] = np.array([float(v) for v in tokens[i + 1:i + 4]])
            i += 4
        elif tok == "CHANNELS":
            n = int(tokens[i + 1])
            channels[stack[-1]] = tokens[i + 2:i + 2 + n]
            i += 2 + n
        else:
            i += 1
    lines = motion.strip().splitlines()
    frame_time = float(re.search(r"Frame Time:\s*(\S+)", motion).group(1))
    values = np.array([[float(v) for v in ln.split()] for ln in lines[2:] if ln.strip()])
    return names, parents, np.array(offsets), channels, end, frame_time, values


def forward(names, parents, offsets, channels, values) -> np.ndarray:
    """World positions (F, J, 3): p_j = p_parent + R_parent (offset_j + translation_j),
    R_j = R_parent · Euler(the joint's rotation channels, in their order, intrinsic)."""
    f = len(values)
    pos = np.zeros((f, len(names), 3))
    rot = [None] * len(names)
    col = 0
    for j in range(len(names)):
        chans = channels[j]
        trans = np.zeros((f, 3))
        order, angles = "", []
        for k, ch in enumerate(chans):
            v = values[:, col + k]
            axis = ch[0].upper()
            if ch.endswith("position"):
                trans[:, "XYZ".index(axis)] = v
            else:
                order += axis
                angles.append(v)
        col += len(chans)
        local = (Rotation.from_euler(order, np.stack(angles, axis=1), degrees=True) if order
                 else Rotation.identity(f))
        p = parents[j]
        if p < 0:
            pos[:, j] = offsets[j] + trans
            rot[j] = local
        else:
            pos[:, j] = pos[:, p] + rot[p].apply(offsets[j] + trans)
            rot[j] = rot[p] * local
    return pos


def feet(path: Path):
    """The four feet of a BVH (LF, RF, LH, RH): their tips (F, 4, 3), leg lengths (4,) (the sum
    of the four segment offsets above the tip) and the frame time."""
    names, parents, offsets, channels, end, dt, values = read_bvh(path)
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
