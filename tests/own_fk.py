"""The tests' one BVH reader and forward kinematics, written apart from mkmquad_cli (no code of
it used): the written file measured by code that does not share the code under test
(`bvh_measure` builds the engine's foot figures on it; tests/data/truth/label.py, the labelling
tool, keeps a copy of its own so that it runs alone).

Position channels replace their joint's OFFSET components (the reading the project documents);
rotation channels compose in the order listed (intrinsic), as the BVH convention has it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation


def read(path: str | Path):
    """(names, parents, offsets (P, 3), channels per point, values (F, C), frame time, end-site
    flags (P,))."""
    tokens = Path(path).read_text().split()
    names, parents, offsets, channels, end = [], [], [], [], []
    stack: list[int] = []
    i = 1  # after HIERARCHY
    pending = None
    while tokens[i] != "MOTION":
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            pending, is_end = tokens[i + 1], False
            i += 2
        elif t == "End":
            pending, is_end = names[stack[-1]] + "_end", True
            i += 2
        elif t == "{":
            names.append(pending)
            end.append(is_end)
            parents.append(stack[-1] if stack else -1)
            offsets.append([0.0, 0.0, 0.0])
            channels.append(())
            stack.append(len(names) - 1)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            offsets[stack[-1]] = [float(v) for v in tokens[i + 1:i + 4]]
            i += 4
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            channels[stack[-1]] = tuple(tokens[i + 2:i + 2 + n])
            i += 2 + n
        else:
            raise ValueError(f"unexpected token {t!r}")
    frames = int(tokens[i + 2])
    frame_time = float(tokens[i + 5])
    values = np.array(tokens[i + 6:], float).reshape(frames, -1)
    return (names, np.array(parents), np.array(offsets, float), channels, values, frame_time,
            np.array(end, bool))


def forward(names, parents, offsets, channels, values) -> np.ndarray:
    """World positions (F, P, 3) of every joint and end site."""
    n, p = len(values), len(names)
    pos = np.zeros((n, p, 3))
    rot: list[Rotation | None] = [None] * p
    col = 0
    for j in range(p):
        local = np.broadcast_to(offsets[j], (n, 3)).copy()
        r = Rotation.identity(n)
        for c in channels[j]:
            axis = "XYZ".index(c[0].upper())
            if c.lower().endswith("position"):
                local[:, axis] = values[:, col]
            else:
                r = r * Rotation.from_euler(c[0].upper(), values[:, col:col + 1], degrees=True)
            col += 1
        if parents[j] < 0:
            pos[:, j], rot[j] = local, r
        else:
            q = parents[j]
            pos[:, j] = pos[:, q] + rot[q].apply(local)
            rot[j] = rot[q] * r
    return pos


def positions(path: str | Path):
    """World positions (frames, points, 3) of every joint and end site, their names, and the
    frame time."""
    names, parents, offsets, channels, values, ft, _ = read(path)
    return forward(names, parents, offsets, channels, values), names, ft
