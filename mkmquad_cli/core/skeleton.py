"""The joint hierarchy of a BVH file: names, parents, rest offsets and channel layout.

End sites are points of the skeleton like joints, with no channels; they are named after their
parent (``LeftHand_end``) so that every point has a unique name.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
CHANNEL_NAMES = POSITION_CHANNELS + ROTATION_CHANNELS
AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}


@dataclass(frozen=True, eq=False)
class Skeleton:
    """Points in depth-first file order (a parent always comes before its children).

    ``channels[i]`` lists the BVH channel names of point ``i`` in file order (empty for end
    sites); the columns of a motion's value table follow that order, point after point.
    """

    names: tuple[str, ...]
    parents: np.ndarray  # int64, -1 for the root
    offsets: np.ndarray  # (points, 3), rest offsets from the parent
    channels: tuple[tuple[str, ...], ...]
    is_end_site: np.ndarray  # bool

    def __post_init__(self) -> None:
        n = len(self.names)
        if not (len(self.parents) == len(self.channels) == len(self.is_end_site) == n):
            raise ValueError("skeleton arrays disagree in length")
        if self.offsets.shape != (n, 3):
            raise ValueError("offsets must be (points, 3)")
        if n and (self.parents[0] != -1 or np.any(self.parents[1:] >= np.arange(1, n))):
            raise ValueError("points must be in topological order with the root first")

    def __len__(self) -> int:
        return len(self.names)

    @cached_property
    def index(self) -> dict[str, int]:
        return {name: i for i, name in enumerate(self.names)}

    @cached_property
    def channel_start(self) -> np.ndarray:
        """Column of each point's first channel in the motion table."""
        counts = np.array([len(c) for c in self.channels], dtype=np.int64)
        return np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)

    @cached_property
    def n_channels(self) -> int:
        return int(sum(len(c) for c in self.channels))

    @cached_property
    def children(self) -> tuple[tuple[int, ...], ...]:
        kids: list[list[int]] = [[] for _ in self.names]
        for i, p in enumerate(self.parents):
            if p >= 0:
                kids[p].append(i)
        return tuple(tuple(k) for k in kids)

    @cached_property
    def depth(self) -> np.ndarray:
        d = np.zeros(len(self.names), dtype=np.int64)
        for i in range(1, len(self.names)):
            d[i] = d[self.parents[i]] + 1
        return d

    @cached_property
    def leaves(self) -> tuple[int, ...]:
        return tuple(i for i, k in enumerate(self.children) if not k)
